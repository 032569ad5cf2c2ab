#pragma once
// One closed-loop run of the two-wheel robot from an initial pitch, with the paper's metrics and
// one stated stability criterion for every controller (reading-notes item 10).
#include <optional>
#include <string>

#include <Eigen/Core>

#include "nfoc/control/controller.hpp"
#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"
#include "nfoc/sim/run_numerics.hpp"
#include "nfoc/sim/simulate.hpp"
#include "nfoc/twr/fall_certificate.hpp"
#include "nfoc/units.hpp"

namespace nfoc {

/// "Stabilised" means: the run reached its end time with finite states, |psi| never exceeded
/// max_pitch_deg, and at the end |psi| < final_pitch_deg and |psi_dot| < final_pitch_rate_deg_s.
struct StabilityCriterion {
  double final_pitch_deg = 1.0;
  double final_pitch_rate_deg_s = 5.0;
  double max_pitch_deg = 135.0;

  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range; Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  void Validate() const;
  std::string Describe() const;
  /// An initial pitch the criterion can judge: finite and |pitch_deg| <= max_pitch_deg. A run
  /// from outside has failed before it starts (and from 1e308 deg the model's trigonometry means
  /// nothing), so such a start is bad input, not an unstable run.
  /// Empty when it is, else what RequireInitialPitch throws.
  FieldError CheckInitialPitch(double pitch_deg, const std::string& field = "pitch") const;
  /// @throws InputError(field, ...) otherwise.
  void RequireInitialPitch(double pitch_deg, const std::string& field = "pitch") const;
};

struct TwrRunOptions {
  double pitch_deg = 0.0;         ///< initial x3
  double pitch_rate_deg_s = 0.0;  ///< initial x4
  double reference_deg = 0.0;     ///< wheel-angle reference r (Figure 3: 360)
  /// Divergence bounds are added from the criterion. With sim.record == Record::kSummary the
  /// run keeps no trajectory and RunTwr sets the summary options: sim.summary.rows[0] follows
  /// theta - r, rows[1] psi, whose last_at_or_above is the last sample with |psi| >=
  /// criterion.final_pitch_deg. The metrics and verdict are the same, bit for bit, as with
  /// Record::kTrajectory.
  SimulationOptions sim;
  StabilityCriterion criterion;

  /// False, and "field: what was expected" in *why (when given), for a bad criterion, an initial
  /// pitch outside it ("pitch") or a non-finite pitch rate or reference; Validate() throws that
  /// as InputError(field, what). sim is Simulate's to check, once RunTwr has completed it.
  bool IsValid(std::string* why) const;
  void Validate() const;
};

/// Settling times use a 2 % band of each signal's peak excursion: the last time |psi| exceeds
/// 2 % of max|psi|, and likewise for |theta - r|. Absent when the signal never settles.
struct TwrMetrics {
  double peak_voltage_V = 0.0;         ///< max over the run of max(|v1|, |v2|)
  double peak_pitch_rate_deg_s = 0.0;  ///< max |psi_dot|
  double peak_pitch_deg = 0.0;         ///< max |psi|
  std::optional<double> pitch_settling_time_s;
  std::optional<double> theta_settling_time_s;
  /// Both settled: the later of the two.
  std::optional<double> settling_time_s;
  /// [theta, theta_dot, psi, psi_dot, integral of (theta - r)] at the last sample, SI.
  Eigen::VectorXd final_state;
  /// Saturation-augmented plants (a sixth state): max |x6| over the run [V], exact past
  /// double's range (Simulate's range extension).
  std::optional<ScaledValue> peak_abs_x6;
};

struct TwrRunResult {
  SimulationResult sim;  ///< trajectory or summary in error coordinates: x1 is theta - r
  TwrMetrics metrics;
  /// NFOC: the run's updates by the precision that certified them (empty for other controllers).
  std::optional<PrecisionCounts> precision;
  bool stable = false;
  std::string verdict;  ///< why stable or not, in words
  double reference_rad = 0.0;
  /// A run the controller stopped (RunStatus::kControlFailed) under a voltage limit: whether the
  /// robot falls from the state it stopped in whatever the motors do (TwrExperiment::Run).
  std::optional<FallCertificate> fall;
  RunNumerics numerics() const;
};

/// Runs @p controller on @p plant (a 5-state TwrModel or any plant whose states 1-4 are
/// theta, theta_dot, psi, psi_dot) from the initial condition in @p options. States beyond the
/// fifth (the saturated model's x6, which winds up past 1e70 in runs that recover) are not held
/// to sim.state_limit unless sim.state_limits says otherwise.
/// @throws InputError for invalid options, InputError("pitch") for a start the criterion refuses
/// (StabilityCriterion::RequireInitialPitch).
TwrRunResult RunTwr(const SdcPlant& plant, Controller& controller, const TwrRunOptions& options);

/// One row per step: t,theta,theta_dot,psi,psi_dot,theta_int,v1,v2 (SI: s, rad, rad/s, V).
/// theta is the wheel angle itself (the reference added back), theta_int the integral of the
/// tracking error.
std::string TwrTrajectoryCsv(const TwrRunResult& run);

}  // namespace nfoc
