#pragma once
// Closed-loop simulation of any SdcPlant under any Controller.
//  - kRk4: the paper's procedure (Section 3.2 steps 1-4; reading-notes item 11): the control is
//    computed from the state at the start of each step and held over a classical RK4 step.
//  - kAdaptive: Dormand-Prince 5(4) with error control (Boost.Odeint), the control law evaluated
//    at every stage: the continuous-time closed loop, i.e. the dt -> 0 limit of kRk4, used to
//    check how much an answer owes to the step.
// With SimulationOptions::control_period = T > 0 the loop is sampled-data instead: the law is
// evaluated at t_j = j T only and its output held (zero-order hold), optionally one period late;
// between samples the plant is integrated by RK4 steps of dt or by Dormand-Prince under the held
// control. This is how a digital controller (the EV3's 4 ms loop) acts on the robot.
#include <cmath>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "nfoc/control/controller.hpp"
#include "nfoc/model/plant.hpp"
#include "nfoc/model/scaled_value.hpp"

namespace nfoc {

enum class Integrator { kRk4, kAdaptive };
const char* ToString(Integrator integrator);
/// Inverts ToString. @throws InputError(field) for any other name, listing the accepted ones.
Integrator ParseIntegrator(std::string_view name, std::string_view field = "integrator");

/// What kRk4 holds over a step (no control period).
enum class ControlHold {
  kControl,  ///< u(t_k), the paper's procedure (Section 3.2 steps 1-4)
  /// Past SdcPlant::extended_state_scale(), the input u_j that drives the extended state
  /// (x_i' = u_j, SdcPlant::extended_state_input()) is held as a rate of it: u_j(t) = u_j(t_k)
  /// x_i(t) / x_i(t_k) at every RK4 stage, the other inputs as kControl. The saturated robot's
  /// law gives w = -a x6 + ... there (K's x6 row grows like x6), so this follows x6 ~
  /// exp(-a t) where the held w moves it by a dt a step: the same dt -> 0 limit, reached at a
  /// step some 16 times coarser (BENCHMARKS.md section 4). Not a digital controller's hold.
  kExtendedRate,
  /// The law evaluated again at every RK4 stage, from that stage's state: classical RK4 on the
  /// continuous closed loop x' = f(x, u(x)), the dt -> 0 limit of the other two, reached at
  /// fourth order where they reach it at first, for four control updates a step instead of one.
  /// kAdaptive's closed loop at a fixed step, which the range extension's scaled coordinates
  /// can follow. Not a digital controller's hold either.
  kStage,
};
const char* ToString(ControlHold hold);
/// Inverts ToString ("control", "rate", "stage"). @throws InputError(field) for any other name.
ControlHold ParseControlHold(std::string_view name, std::string_view field = "hold");

enum class RunStatus {
  kCompleted,      ///< reached the end time
  kDiverged,       ///< a divergence bound was crossed (see SimulationResult::reason)
  kNonFinite,      ///< the state or the control became NaN/Inf
  kControlFailed,  ///< the controller could not form a control (its CARE summary says why)
};
const char* ToString(RunStatus status);
/// Inverts ToString. @throws InputError(field) for any other name, listing the accepted ones.
RunStatus ParseRunStatus(std::string_view name, std::string_view field = "status");

/// What a run keeps of its samples.
enum class Record {
  kTrajectory,  ///< every sample of t, x, u, v in SimulationResult::trajectory
  /// No trajectory: SimulationResult::summary only (peaks, the last sample, and for the states
  /// in SimulationOptions::summary_rows what settling times need), O(1) memory a run. For
  /// sweeps and metrics: a 5-state, 2-input trajectory is 80 bytes a sample, and on this VM
  /// its page faults were a third of a 1e5-step run.
  kSummary,
};
const char* ToString(Record record);
/// Inverts ToString. @throws InputError(field) for any other name, listing the accepted ones.
Record ParseRecord(std::string_view name, std::string_view field = "record");

/// |x(index)| > limit stops the run as diverged.
struct DivergenceBound {
  Eigen::Index index = 0;
  double limit = 0.0;
  std::string label;  ///< for the message, e.g. "|psi| > 135 deg"
};

struct SimulationOptions {
  /// RK4 step [s] (and the control update period when control_period = 0); output spacing for
  /// adaptive. At most kMaxSampledDt with a control period.
  double dt = 1e-3;
  double duration = 10.0;  ///< [s]
  Integrator integrator = Integrator::kRk4;
  /// kExtendedRate and kStage need kRk4 without a control period (Validate()); on a plant
  /// without an extended-state input kExtendedRate is kControl.
  ControlHold hold = ControlHold::kControl;
  double relative_tolerance = 1e-8;   ///< adaptive only
  double absolute_tolerance = 1e-10;  ///< adaptive only
  std::vector<DivergenceBound> divergence_bounds;
  /// Any |x_i| above this is divergence whatever the bounds say (keeps runs finite).
  double state_limit = 1e12;
  /// Per state, in place of state_limit (empty: state_limit for every state). Each > 0 and not
  /// NaN; a state that may legitimately grow huge (the saturated model's x6) can take DBL_MAX,
  /// which still stops the run when it overflows.
  std::vector<double> state_limits;
  Record record = Record::kTrajectory;
  /// kSummary only: the state indices followed (SimulationSummary::rows), each in
  /// [0, state_dim); Simulate() rejects others.
  std::vector<Eigen::Index> summary_rows;
  /// kSummary only: empty, or one threshold per summary row (SummaryRow::last_at_or_above).
  std::vector<double> summary_thresholds;
  /// kSummary only: the settling band as a fraction of a row's peak (SummaryRow), in (0, 1].
  double settling_band_fraction = 0.02;
  /// Controller sample period T [s]. 0: the control is updated every step dt (kRk4) or
  /// continuously (kAdaptive), the paper's procedure. > 0: the sampled-data loop described at
  /// the top of this file; T must be a whole multiple of dt (to 1e-9 relative) and dt at most
  /// kMaxSampledDt, so the plant between samples is resolved whatever T is.
  double control_period = 0.0;
  /// control_period > 0 only: the control computed from the sample at t_j is applied over
  /// [t_{j+1}, t_{j+2}) (one period of computation), and the input over [0, T) is zero.
  bool compute_delay = false;

  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range; Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  /// @throws InputError naming the field (dt, duration, tolerances, settling_band_fraction,
  /// summary_thresholds, control_period, compute_delay) when out of range.
  void Validate() const;
};

/// One classical RK4 step h [s] of x' = f(x, u) with u held over it, in place on @p x;
/// k1..k4 and xs are scratch of x's size (no allocation once sized).
void Rk4Step(const SdcPlant& plant, const Eigen::VectorXd& u, double h, Eigen::VectorXd& x,
             Eigen::VectorXd& k1, Eigen::VectorXd& k2, Eigen::VectorXd& k3, Eigen::VectorXd& k4,
             Eigen::VectorXd& xs);

/// The largest RK4 step allowed with a control period [s].
inline constexpr double kMaxSampledDt = 1e-3;

/// Samples at t_k = k dt: x.col(k), u.col(k) = the control applied from t_k on, v.col(k) the
/// physical input it amounts to (SdcPlant::PhysicalInput; equal to u for most plants).
/// For a plant with an extended state i (SdcPlant::extended_state) whose controller follows it,
/// x.col(k) and u.col(k) are in the scaled coordinates at exponent(k): the state is x(i, k)
/// 2^exponent(k) and the input u.col(k) 2^exponent(k); StateAt and InputAt give them exactly.
struct Trajectory {
  Eigen::VectorXd t;
  Eigen::MatrixXd x;
  Eigen::MatrixXd u;
  Eigen::MatrixXd v;
  Eigen::Index extended_state = -1;  ///< i, or -1 when the plant has none
  Eigen::VectorXi exponent;          ///< one per sample when extended_state >= 0, else empty
  Eigen::Index size() const { return t.size(); }
  ScaledValue StateAt(Eigen::Index i, Eigen::Index k) const {
    return {x(i, k), i == extended_state ? exponent(k) : 0};
  }
  ScaledValue InputAt(Eigen::Index j, Eigen::Index k) const {
    return {u(j, k), extended_state >= 0 ? exponent(k) : 0};
  }
};

/// What a Record::kSummary run keeps of state x_i, i = summary_rows[j]: what a settling time
/// needs, without the series. Sample k is at t_k = k dt exactly (as Trajectory::t).
struct SummaryRow {
  /// The last k with |x_i(t_k)| > settling_band_fraction * peak_abs_x(i), the band set by the
  /// peak of the whole run (tracked exactly: after the last new peak the band no longer moves,
  /// and the peak sample itself is outside it); -1 when there is none.
  Eigen::Index last_outside_band = -1;
  /// The last k with |x_i(t_k)| >= summary_thresholds[j]; -1 when none or no threshold.
  Eigen::Index last_at_or_above = -1;
  /// x_i(t_k) for the first min(samples, kSummaryHead) samples. A run that short can be
  /// evaluated from it exactly as from a trajectory, whatever Eigen's maxCoeff() does with a
  /// non-finite value in its first packets.
  Eigen::VectorXd head;
};
inline constexpr Eigen::Index kSummaryHead = 64;

/// What a Record::kSummary run keeps. Peaks fold the samples in time order as
/// std::max(peak, |value|), as Eigen's maxCoeff() over a trajectory row does, so they are its
/// bits; a non-finite last sample (a run stopped as kNonFinite) is ignored by both.
struct SimulationSummary {
  Eigen::Index samples = 0;      ///< samples reached (the trajectory's size)
  std::vector<SummaryRow> rows;  ///< rows[j] follows x_i, i = summary_rows[j]
  Eigen::VectorXd peak_abs_x;    ///< peak_abs_x(i) = max over k of |x_i(t_k)|
  /// max over k and i of |v_i(t_k)|; 0 without v. Equal to maxCoeff() over Trajectory::v when
  /// v(t_0) is finite (it is for finite x0 unless PhysicalInput() makes NaN of finite input).
  double peak_abs_v = 0.0;
  Eigen::VectorXd last_x, last_u, last_v;  ///< the last sample, as Trajectory's last column
  int last_exponent = 0;                   ///< and its exponent (Trajectory::exponent)
};

struct SimulationResult {
  RunStatus status = RunStatus::kCompleted;
  std::string reason;         ///< empty when completed
  double stop_time = 0.0;     ///< last recorded time
  long control_updates = 0;   ///< evaluations of the control law (one a sample when sampled)
  Trajectory trajectory;      ///< only the samples reached; empty unless Record::kTrajectory
  SimulationSummary summary;  ///< empty unless Record::kSummary
  /// A plant with an extended state: its peak |x_i| over the samples, exact past double's
  /// range (either record), and the largest exponent the run reached (0: never scaled).
  std::optional<ScaledValue> peak_abs_extended;
  int max_exponent = 0;
  /// A plant with an extended state: the largest relative change |x_i(t_k+1) - x_i(t_k)| /
  /// |x_i(t_k)| over one step from |x_i(t_k)| > SdcPlant::extended_state_scale(), and how many
  /// such steps changed its sign. They say whether the step resolves x_i's motion: the
  /// saturated robot's x6' = w with w = -a x6 + ... held over a step multiplies x6 by 1 - a dt
  /// where the continuous loop multiplies it by exp(-a dt), so the wound-up path owes a
  /// relative error of about a dt / 2 per step to dt, and a reversal (a dt > 1) is the step's
  /// alone: x6 = s exp(-a t) never changes sign.
  double max_relative_extended_step = 0.0;
  long extended_step_reversals = 0;
  /// Steps taken with the extended state's input held as a rate (ControlHold::kExtendedRate).
  long rate_held_steps = 0;
};

/// Range extension: when the plant has an extended state i, its controller
/// follows_scaled_state(), the integrator is kRk4 and there is no control period, a run whose
/// |x_i| passes kScaleUpAbove continues in the scaled coordinates (SdcPlant): x_i is divided by
/// 2^kScaleStep and E raised by kScaleStep, and lowered again below kScaleDownBelow. The steps
/// are then those of the unscaled RK4 (the same products, times a power of two). Otherwise x_i
/// stays as it is and meets the state limits as any other state.
inline constexpr int kScaleStep = 512;
inline const double kScaleUpAbove = std::ldexp(1.0, 960);
inline const double kScaleDownBelow = std::ldexp(1.0, 384);
inline constexpr int kMaxScaleExponent = 1 << 22;

/// @throws InputError when options are invalid, x0 has the wrong size, state_limits is neither
/// empty nor one per state, or a summary row or a divergence bound's index is out of range (or
/// the bound's limit is NaN).
SimulationResult Simulate(const SdcPlant& plant, Controller& controller, const ConstVecRef& x0,
                          const SimulationOptions& options);

}  // namespace nfoc
