#include "nfoc/twr/scenario.hpp"

#include <bit>
#include <cmath>
#include <utility>

#include <fmt/format.h>

#include "nfoc/control/clipped_controller.hpp"
#include "nfoc/control/discrete_lqr.hpp"
#include "nfoc/control/discrete_sdre_controller.hpp"
#include "nfoc/control/lqr.hpp"
#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"

namespace nfoc {

SaturationModel ParseSaturationModel(std::string_view name) {
  if (name == "augmented") return SaturationModel::kAugmented;
  if (name == "clip") return SaturationModel::kClip;
  throw InputError("saturation-model",
                   fmt::format("unknown '{}', expected augmented or clip", name));
}

const char* ToString(SaturationModel model) {
  return model == SaturationModel::kAugmented ? "augmented" : "clip";
}

LocDesign ParseLocDesign(std::string_view name) {
  if (name == "continuous") return LocDesign::kContinuous;
  if (name == "discrete") return LocDesign::kDiscrete;
  throw InputError("loc_design",
                   fmt::format("unknown '{}', expected continuous or discrete", name));
}

const char* ToString(LocDesign design) {
  return design == LocDesign::kContinuous ? "continuous" : "discrete";
}

NfocDesign ParseNfocDesign(std::string_view name) {
  if (name == "continuous") return NfocDesign::kContinuous;
  if (name == "discrete") return NfocDesign::kDiscrete;
  throw InputError("nfoc_design",
                   fmt::format("unknown '{}', expected continuous or discrete", name));
}

const char* ToString(NfocDesign design) {
  return design == NfocDesign::kContinuous ? "continuous" : "discrete";
}

bool TwrScenario::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    // A robot spec is checked by resolving it (RobotSpec::Resolve derives and checks the
    // parameters), which throws.
    if (FieldError e = internal::Caught([&] { design.Resolve(); })) return e;
    if (plant)
      if (FieldError e = internal::Caught([&] { plant->Resolve(); })) return e;
    if (FieldError e = internal::FirstError(weights)) return e;
    if (std::string w; !sdc.IsValid(&w)) return {"sdc", w};
    if (std::string w; !q_schedule.IsValid(&w)) return {"q-schedule", w};
    if (controller != ControllerKind::kNfoc && !sdc.IsPaper())
      return {"sdc",
              "applies to the NFOC controller only (LOC is designed at the origin, where every "
              "SDC is the Jacobian)"};
    if (controller != ControllerKind::kNfoc && !q_schedule.IsConstant())
      return {"q-schedule", "applies to the NFOC controller only"};
    if (saturation_V)
      if (FieldError e = internal::CheckPositive("saturation", *saturation_V)) return e;
    if (FieldError e = internal::CheckPositive("Ra", Ra)) return e;
    if (std::string w; !care.IsValid(&w)) return {"CareOptions", w};
    if (std::string w; !precision.IsValid(&w)) return {"precision", w};
    if (!(control_period >= 0.0) || std::isinf(control_period))
      return {"control_period",
              fmt::format("must be finite and >= 0 (0: none), got {}", control_period)};
    if (loc_design == LocDesign::kDiscrete) {
      if (controller != ControllerKind::kLoc)
        return {"loc_design", "discrete applies to the LOC controller only"};
      if (control_period == 0.0) return {"loc_design", "discrete needs a control period"};
    }
    if (nfoc_design == NfocDesign::kDiscrete) {
      if (controller != ControllerKind::kNfoc)
        return {"nfoc_design", "discrete applies to the NFOC controller only"};
      if (control_period == 0.0) return {"nfoc_design", "discrete needs a control period"};
    }
    if (sensing) {
      if (FieldError e = internal::FirstError(*sensing)) return e;
      // The augmented design's phi(x6) reaches the motors unmodelled by the drive: it must stay
      // within what the battery gives (SensedController's header).
      const bool augmented = saturation_V && (controller == ControllerKind::kNfoc ||
                                              saturation_model == SaturationModel::kAugmented);
      const double battery = sensing->params.drive.battery_V;
      if (augmented && sensing->sensors == SensorSet::kEv3 && *saturation_V > battery * (1 + 1e-12))
        return {"saturation",
                fmt::format("the augmented design's limit {:g} V exceeds the battery's {:g} V, "
                            "which the drive model does not clip on this path",
                            *saturation_V, battery)};
    }
    return {};
  };
  return internal::ReportValid(check(), why);
}

void TwrScenario::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

std::string TwrScenario::Describe() const {
  std::string sat = "no voltage limit";
  if (saturation_V) {
    const bool augmented =
        controller == ControllerKind::kNfoc || saturation_model == SaturationModel::kAugmented;
    sat = augmented ? fmt::format("{:g} V (augmented, Q_c {})", *saturation_V, ToString(qc))
                    : fmt::format("{:g} V (clipped)", *saturation_V);
  }
  std::string discrete;
  if (loc_design == LocDesign::kDiscrete)
    discrete = fmt::format(", discrete LQR at {:g} ms", control_period * 1e3);
  if (nfoc_design == NfocDesign::kDiscrete)
    discrete = fmt::format(", discrete SDRE at {:g} ms", control_period * 1e3);
  const std::string sensed =
      sensing ? fmt::format(", {} sensors, {} estimator", ToString(sensing->sensors),
                            ToString(sensing->estimator))
              : std::string();
  std::string sdc_text;
  if (!sdc.IsPaper()) sdc_text += fmt::format(", SDC {}", sdc.ToString());
  if (!q_schedule.IsConstant()) sdc_text += fmt::format(", Q(x) {}", q_schedule.ToString());
  return fmt::format("{}, {}{}{}{}{}", ToString(controller), sat, sdc_text, discrete, sensed,
                     plant ? ", run on a different robot than designed on" : "");
}

namespace {

// LOC's gain for (A, B) under the scenario's design: continuous (the paper's) or discrete.
LqrResult DesignLoc(const TwrScenario& s, const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                    const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R) {
  if (s.loc_design == LocDesign::kContinuous) return Lqr(A, B, Q, R, s.care);
  DiscreteLqrResult d = DiscreteLqr(A, B, Q, R, s.control_period);
  return {std::move(d.K), std::move(d.P), AsCareSummary(d.summary, s.control_period)};
}

// The discrete SDRE's design at the origin, the check every other design makes before a run.
const CareSummary& DiscreteDesignAtOrigin(DiscreteSdreController& c, Eigen::Index n) {
  Eigen::VectorXd u(c.input_dim());
  c.Compute(Eigen::VectorXd::Zero(n), u);
  return c.last_summary();
}

}  // namespace

std::unique_ptr<TwrExperiment> TwrExperiment::Build(const TwrScenario& s, CareSummary* why) {
  std::unique_ptr<TwrExperiment> e = BuildDesign(s, why);
  if (e && s.sensing)
    e->sensed_ = std::make_unique<SensedController>(*e->controller_, *s.sensing, s.sensor_seed,
                                                    e->design_plant_);
  return e;
}

void TwrExperiment::SeedSensors(std::uint64_t seed) {
  if (sensed_) sensed_->Reset(seed);
}

std::uint64_t TwrExperiment::RunSeed(const TwrRunOptions& options) const {
  // The stream index is the initial condition's bits: the same start, the same noise.
  const auto bits = [](double v) { return std::bit_cast<std::uint64_t>(v); };
  return StreamSeed(scenario_.sensor_seed, bits(options.pitch_deg),
                    bits(options.pitch_rate_deg_s) ^ 0x5e45ed5e45ed5e45ULL);
}

std::unique_ptr<TwrExperiment> TwrExperiment::BuildDesign(const TwrScenario& s, CareSummary* why) {
  s.Validate();
  std::unique_ptr<TwrExperiment> e(new TwrExperiment());
  e->scenario_ = s;
  e->design_model_ = std::make_unique<TwrModel>(s.design.Resolve(), s.sdc);
  e->plant_model_ = std::make_unique<TwrModel>(s.plant ? s.plant->Resolve() : s.design.Resolve());
  e->design_plant_ = e->design_model_.get();
  e->sim_plant_ = e->plant_model_.get();

  auto fail = [&](const CareSummary& summary) -> std::unique_ptr<TwrExperiment> {
    if (why) *why = summary;
    return nullptr;
  };

  const bool augmented = s.saturation_V && (s.controller == ControllerKind::kNfoc ||
                                            s.saturation_model == SaturationModel::kAugmented);
  if (!augmented && s.loc_design == LocDesign::kDiscrete) {  // LOC (Validate)
    const Eigen::MatrixXd Q = s.weights.Q.asDiagonal();
    const Eigen::MatrixXd R = s.weights.R.asDiagonal();
    Eigen::MatrixXd A, B;
    e->design_model_->Linearised(A, B);
    LqrResult lqr = DesignLoc(s, A, B, Q, R);
    if (!lqr.summary.IsUsable()) return fail(lqr.summary);
    if (why) *why = lqr.summary;
    std::unique_ptr<Controller> loc = std::make_unique<LinearController>(lqr.K, lqr.summary, "loc");
    e->controller_ = s.saturation_V
                         ? std::make_unique<ClippedController>(std::move(loc), *s.saturation_V)
                         : std::move(loc);
    return e;
  }
  if (!augmented && s.nfoc_design == NfocDesign::kDiscrete) {  // NFOC (Validate)
    auto nfoc = std::make_unique<DiscreteSdreController>(
        *e->design_model_, Eigen::MatrixXd(s.weights.Q.asDiagonal()),
        Eigen::MatrixXd(s.weights.R.asDiagonal()), s.control_period, DareOptions{},
        TwrWeightSchedule(s.q_schedule, s.weights));
    const CareSummary& at_origin = DiscreteDesignAtOrigin(*nfoc, TwrModel::kStates);
    if (!at_origin.IsUsable()) return fail(at_origin);
    if (why) *why = at_origin;
    e->controller_ = std::move(nfoc);
    if (s.saturation_V)
      e->controller_ =
          std::make_unique<ClippedController>(std::move(e->controller_), *s.saturation_V);
    return e;
  }
  if (!augmented) {
    ControllerDesign d =
        DesignTwrController(s.controller, *e->design_model_, s.weights, s.care, s.q_schedule);
    if (!d.controller) return fail(d.summary);
    if (why) *why = d.summary;
    e->controller_ = s.saturation_V ? std::make_unique<ClippedController>(std::move(d.controller),
                                                                          *s.saturation_V)
                                    : std::move(d.controller);
    return e;
  }

  // Eq. (16)-(17): both motors driven by phi(x6).
  const Eigen::Vector2d both(1.0, 1.0);
  e->design_aug_ =
      std::make_unique<SaturationAugmentedPlant>(*e->design_model_, *s.saturation_V, both);
  e->plant_aug_ =
      std::make_unique<SaturationAugmentedPlant>(*e->plant_model_, *s.saturation_V, both);
  e->design_plant_ = e->design_aug_.get();
  e->sim_plant_ = e->plant_aug_.get();
  const auto& sat = static_cast<const SaturationAugmentedPlant&>(*e->design_aug_).saturation();
  const double R11 = s.weights.R(0);
  Eigen::MatrixXd Qc = Eigen::MatrixXd::Zero(6, 6);
  Qc.topLeftCorner(5, 5) = s.weights.Q.asDiagonal();
  Qc(5, 5) = AugmentedQ66(sat, 0.0, R11, s.qc);
  const Eigen::MatrixXd Ra = Eigen::MatrixXd::Constant(1, 1, s.Ra);
  const Eigen::VectorXd origin = Eigen::VectorXd::Zero(6);

  if (s.controller == ControllerKind::kLoc) {
    Eigen::MatrixXd A(6, 6), B(6, 1);
    e->design_aug_->Factorise(origin, A, B);  // at the origin the SDC is the Jacobian
    LqrResult lqr = DesignLoc(s, A, B, Qc, Ra);
    if (!lqr.summary.IsUsable()) return fail(lqr.summary);
    if (why) *why = lqr.summary;
    e->controller_ = std::make_unique<LinearController>(lqr.K, lqr.summary, "loc");
    return e;
  }
  if (s.nfoc_design == NfocDesign::kDiscrete) {
    auto nfoc = std::make_unique<DiscreteSdreController>(
        *e->design_aug_, Qc, Ra, s.control_period, DareOptions{},
        TwrWeightSchedule(s.q_schedule, s.weights, AugmentedWeightSchedule(sat, R11, s.qc)));
    const CareSummary& at_origin = DiscreteDesignAtOrigin(*nfoc, 6);
    if (!at_origin.IsUsable()) return fail(at_origin);
    if (why) *why = at_origin;
    e->controller_ = std::move(nfoc);
    return e;
  }
  auto nfoc = std::make_unique<NfocController>(
      *e->design_aug_, Qc, Ra, s.care,
      TwrWeightSchedule(s.q_schedule, s.weights, AugmentedWeightSchedule(sat, R11, s.qc)));
  nfoc->set_precision(s.precision);
  const CareSummary& at_origin = nfoc->UpdateGain(origin);
  if (!at_origin.IsUsable()) return fail(at_origin);
  if (why) *why = at_origin;
  e->controller_ = std::move(nfoc);
  return e;
}

TwrRunResult TwrExperiment::Run(const TwrRunOptions& options) {
  SeedSensors(RunSeed(options));
  TwrRunResult r = RunTwr(*sim_plant_, loop_controller(), options);
  if (const auto* nfoc = dynamic_cast<const NfocController*>(controller_.get()))
    r.precision = nfoc->precision_counts();
  // Where the controller stopped the run under a voltage limit, the voltages from then on are
  // unknown but bounded: if no history within the limit saves the robot, it falls.
  if (r.sim.status == RunStatus::kControlFailed && scenario_.saturation_V &&
      r.metrics.final_state.size() >= 4 && r.metrics.final_state.head(4).allFinite()) {
    FallCertificateOptions fo;
    fo.max_pitch_deg = options.criterion.max_pitch_deg;
    const Eigen::Vector3d z0 = r.metrics.final_state.segment<3>(1);
    r.fall = CertifyFall(*plant_model_, *scenario_.saturation_V, z0, fo);
    const std::string clause = r.fall->Describe(*scenario_.saturation_V, fo.max_pitch_deg);
    r.verdict = r.fall->falls ? fmt::format(
                                    "unstable: falls: from the state at t = {:.4f} s, where "
                                    "the run stopped, {}; it stopped because {}",
                                    r.sim.stop_time, clause, r.sim.reason)
                              : fmt::format("{}; {}", r.verdict, clause);
  }
  return r;
}

}  // namespace nfoc
