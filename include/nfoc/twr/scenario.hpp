#pragma once
// One experiment of the paper's Section 4 as data: which controller, designed on which robot,
// run on which robot, with or without a voltage limit and under which reading. Build() turns it
// into the models, the plant and a controller; one Experiment per thread.
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "nfoc/control/controller.hpp"
#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/model/saturation.hpp"
#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/model.hpp"
#include "nfoc/twr/parameters.hpp"
#include "nfoc/twr/run.hpp"
#include "nfoc/twr/sensed_controller.hpp"

namespace nfoc {

/// Reading-notes item 8: how LOC meets the voltage limit.
enum class SaturationModel {
  kAugmented,  ///< (a) LQR on the augmented model (16) linearised at the origin, driving w
  kClip,       ///< (b) u = -K_l x clipped to +-lambda on the nonlinear plant
};
SaturationModel ParseSaturationModel(std::string_view name);  ///< "augmented" or "clip"
const char* ToString(SaturationModel model);

/// How LOC's gain is designed.
enum class LocDesign {
  kContinuous,  ///< the paper's: the CARE of the linearised model, whatever the sampling
  kDiscrete,    ///< the DARE of its ZOH discretisation at TwrScenario::control_period
};
LocDesign ParseLocDesign(std::string_view name);  ///< "continuous" or "discrete"
const char* ToString(LocDesign design);

/// How NFOC's gain is designed at each sample.
enum class NfocDesign {
  kContinuous,  ///< the paper's: the CARE of the frozen A(x), B(x)
  kDiscrete,    ///< the DARE of their ZOH discretisation at TwrScenario::control_period
};
NfocDesign ParseNfocDesign(std::string_view name);  ///< "continuous" or "discrete"
const char* ToString(NfocDesign design);

struct TwrScenario {
  ControllerKind controller = ControllerKind::kNfoc;
  RobotSpec design = Ev3Spec();    ///< the robot the controller is designed on
  std::optional<RobotSpec> plant;  ///< the robot it runs on; the design robot when empty
  TwrWeights weights;
  /// NFOC only: the SDC factorisation of the design model (the paper's by default) and a
  /// state-dependent Q(x) (constant by default). The plant's dynamics do not depend on either.
  TwrSdc sdc;
  TwrQSchedule q_schedule;
  std::optional<double> saturation_V;  ///< motor voltage limit lambda; none = unlimited
  SaturationModel saturation_model = SaturationModel::kAugmented;  ///< NFOC is always augmented
  QcReading qc = QcReading::kPrinted;
  double Ra = 0.001;  ///< weight on the artificial input w (Section 4.3)
  CareOptions care;
  /// NFOC only: what an update does where double precision cannot certify a solution.
  PrecisionOptions precision;
  /// LOC only; kDiscrete needs control_period > 0.
  LocDesign loc_design = LocDesign::kContinuous;
  /// NFOC only; kDiscrete needs control_period > 0. The discrete SDRE solves a DARE per sample
  /// in double precision: it has no warm start and no multiprecision path.
  NfocDesign nfoc_design = NfocDesign::kContinuous;
  /// The period the controller is designed for [s] (kDiscrete); 0 when it is not sampled. The
  /// run's own period is SimulationOptions::control_period.
  double control_period = 0.0;
  /// What the controller sees and drives (issue 17): absent, the exact state and its command as
  /// is. Present, the controller runs inside a SensedController; sensing->period_s must be the
  /// run's control period (or dt for the every-step loop).
  std::optional<SensorLoopOptions> sensing;
  /// The sensor noise of a run from (psi0, psi_dot0) is seeded by StreamSeed of this and the
  /// initial condition: a run's noise depends on its own start only, not on the order or the
  /// thread it runs in, and `simulate --pitch p` repeats the range probe at p.
  std::uint64_t sensor_seed = 1;

  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range; Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  /// @throws InputError naming the field.
  void Validate() const;
  /// One line: "nfoc, 48 V (augmented, Q_c printed), SDC alpha:0.5, design ev3 / plant uncertain".
  std::string Describe() const;
};

class TwrExperiment {
 public:
  /// Builds models, plant and controller. A design with no stabilising solution returns null and
  /// fills @p why (the CARE summary's report). @throws InputError for an invalid scenario.
  static std::unique_ptr<TwrExperiment> Build(const TwrScenario& scenario, CareSummary* why);

  /// One run with the loop controller, its sensor noise seeded from the initial condition
  /// (TwrScenario::sensor_seed).
  TwrRunResult Run(const TwrRunOptions& options);
  const SdcPlant& plant() const { return *sim_plant_; }
  const SdcPlant& design_plant() const { return *design_plant_; }
  /// The designed controller (its gain, precision counts and warm-start statistics).
  Controller& controller() { return *controller_; }
  /// What runs in the loop: the SensedController around controller() when the scenario has
  /// sensing, else controller() itself.
  Controller& loop_controller() { return sensed_ ? *sensed_ : *controller_; }
  /// The SensedController, or null without sensing.
  const SensedController* sensed() const { return sensed_.get(); }
  /// Seeds the sensor noise of the next run through loop_controller() (no-op without sensing);
  /// Run() does this itself.
  void SeedSensors(std::uint64_t seed);
  /// The seed Run() uses for @p options' initial condition.
  std::uint64_t RunSeed(const TwrRunOptions& options) const;
  const TwrScenario& scenario() const { return scenario_; }

 private:
  TwrExperiment() = default;
  static std::unique_ptr<TwrExperiment> BuildDesign(const TwrScenario& scenario, CareSummary* why);
  TwrScenario scenario_;
  std::unique_ptr<TwrModel> design_model_, plant_model_;
  std::unique_ptr<SdcPlant> design_aug_, plant_aug_;
  const SdcPlant* design_plant_ = nullptr;
  const SdcPlant* sim_plant_ = nullptr;
  std::unique_ptr<Controller> controller_;
  std::unique_ptr<SensedController> sensed_;
};

}  // namespace nfoc
