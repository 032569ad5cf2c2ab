#include "nfoc/twr/run.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "nfoc/error.hpp"

namespace nfoc {

bool StabilityCriterion::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    if (FieldError e = internal::CheckPositive("criterion.final_pitch_deg", final_pitch_deg))
      return e;
    if (FieldError e =
            internal::CheckPositive("criterion.final_pitch_rate_deg_s", final_pitch_rate_deg_s))
      return e;
    if (FieldError e = internal::CheckPositive("criterion.max_pitch_deg", max_pitch_deg)) return e;
    return {};
  };
  return internal::ReportValid(check(), why);
}

void StabilityCriterion::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

std::string StabilityCriterion::Describe() const {
  return fmt::format(
      "run reaches its end time with finite states, |psi| never above {:g} deg, and at the end "
      "|psi| < {:g} deg and |psi_dot| < {:g} deg/s",
      max_pitch_deg, final_pitch_deg, final_pitch_rate_deg_s);
}

FieldError StabilityCriterion::CheckInitialPitch(double pitch_deg, const std::string& field) const {
  if (std::abs(pitch_deg) <= max_pitch_deg) return {};
  return {field, fmt::format("initial pitch must be finite and within the stability criterion's "
                             "+-{:g} deg, got {:g}",
                             max_pitch_deg, pitch_deg)};
}

void StabilityCriterion::RequireInitialPitch(double pitch_deg, const std::string& field) const {
  internal::ThrowIfInvalid(CheckInitialPitch(pitch_deg, field));
}

namespace {

constexpr double kSettlingBand = 0.02;  // of the peak; TwrMetrics says why

// Last time |signal| exceeds band, or nullopt when it is still outside at the end. t(k) is the
// time of sample k.
template <typename Time>
std::optional<double> SettlingTime(const Time& t, const Eigen::VectorXd& signal, bool completed) {
  const double peak = signal.cwiseAbs().maxCoeff();
  if (peak == 0.0) return 0.0;
  const double band = kSettlingBand * peak;
  for (Eigen::Index k = signal.size() - 1; k >= 0; --k) {
    if (std::abs(signal(k)) > band) {
      if (k == signal.size() - 1 || !completed) return std::nullopt;
      return t(k + 1);
    }
  }
  return 0.0;
}

// SettlingTime() of summary row @p j (state i) of a Record::kSummary run: the same answer
// from the row's last sample outside the band, or from its head when the run is that short.
template <typename Time>
std::optional<double> SettlingTime(const Time& t, const SimulationSummary& s, std::size_t j,
                                   Eigen::Index i, bool completed) {
  const SummaryRow& row = s.rows[j];
  if (s.samples <= kSummaryHead) return SettlingTime(t, row.head, completed);
  if (s.peak_abs_x(i) == 0.0) return 0.0;
  const Eigen::Index k = row.last_outside_band;
  if (k < 0) return 0.0;
  if (k == s.samples - 1 || !completed) return std::nullopt;
  return t(k + 1);
}

// The sixth state's peak: Simulate's exact one when the plant declares it extended, else the
// largest |x6| sampled.
ScaledValue PeakX6(const SdcPlant& plant, const SimulationResult& sim, double sampled) {
  if (plant.extended_state() == 5 && sim.peak_abs_extended) return *sim.peak_abs_extended;
  return {sampled, 0};
}

}  // namespace

bool TwrRunOptions::IsValid(std::string* why) const {
  FieldError e = internal::FirstError(criterion);
  if (!e) e = criterion.CheckInitialPitch(pitch_deg);
  if (!e) e = internal::CheckFinite("pitch_rate", pitch_rate_deg_s);
  if (!e) e = internal::CheckFinite("reference", reference_deg);
  return internal::ReportValid(e, why);
}

void TwrRunOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

RunNumerics TwrRunResult::numerics() const {
  RunNumerics n;
  n.precision = precision;
  n.peak_abs_x6 = metrics.peak_abs_x6;
  // A rate-held run moves x6 by its rate, not by the held step's a dt: the measure is the
  // paper's hold's alone.
  if (sim.peak_abs_extended && metrics.peak_abs_x6 && sim.rate_held_steps == 0) {
    n.max_x6_step = sim.max_relative_extended_step;
    n.x6_step_reversals = sim.extended_step_reversals;
  }
  n.control_failures = sim.status == RunStatus::kControlFailed ? 1 : 0;
  n.proved_falls = fall && fall->falls ? 1 : 0;
  return n;
}

TwrRunResult RunTwr(const SdcPlant& plant, Controller& controller, const TwrRunOptions& options) {
  options.Validate();
  if (plant.state_dim() < 4) throw InputError("plant", "needs at least the four TWR states");

  TwrRunResult result;
  result.reference_rad = options.reference_deg * kDegToRad;
  Eigen::VectorXd x0 = Eigen::VectorXd::Zero(plant.state_dim());
  x0(0) = -result.reference_rad;  // error coordinates: x1 = theta - r
  x0(2) = options.pitch_deg * kDegToRad;
  x0(3) = options.pitch_rate_deg_s * kDegToRad;

  SimulationOptions sim = options.sim;
  if (sim.record == Record::kSummary) {
    sim.summary_rows = {0, 2};  // theta - r, psi
    sim.summary_thresholds = {std::numeric_limits<double>::infinity(),
                              options.criterion.final_pitch_deg * kDegToRad};
    sim.settling_band_fraction = kSettlingBand;
  }
  if (sim.state_limits.empty() && plant.state_dim() > 5) {
    sim.state_limits.assign(static_cast<std::size_t>(plant.state_dim()),
                            std::numeric_limits<double>::max());
    std::fill_n(sim.state_limits.begin(), 5, sim.state_limit);
    // Past 1e300 the next step can overflow double: stop with that cause, not a bare NaN. A
    // controller that follows scaled coordinates never gets there (Simulate rescales x6 past
    // 2^960); LOC, clipped or sensed loops and the sampled or adaptive integrators do.
    sim.divergence_bounds.push_back(
        {5, 1e300,
         "|x6| passed 1e300, the end of what an unscaled double-precision state can follow"});
  }
  sim.divergence_bounds.push_back(
      {2, options.criterion.max_pitch_deg * kDegToRad,
       fmt::format("|psi| exceeded {:g} deg", options.criterion.max_pitch_deg)});
  result.sim = Simulate(plant, controller, x0, sim);

  const bool completed = result.sim.status == RunStatus::kCompleted;
  TwrMetrics& mt = result.metrics;
  if (sim.record == Record::kTrajectory) {
    const Trajectory& tr = result.sim.trajectory;
    mt.peak_voltage_V = tr.v.size() ? tr.v.cwiseAbs().maxCoeff() : 0.0;
    mt.peak_pitch_rate_deg_s = tr.x.row(3).cwiseAbs().maxCoeff() * kRadToDeg;
    mt.peak_pitch_deg = tr.x.row(2).cwiseAbs().maxCoeff() * kRadToDeg;
    const auto t = [&](Eigen::Index k) { return tr.t(k); };
    mt.pitch_settling_time_s = SettlingTime(t, tr.x.row(2).transpose(), completed);
    mt.theta_settling_time_s = SettlingTime(t, tr.x.row(0).transpose(), completed);
    mt.final_state = tr.x.col(tr.size() - 1);
    if (plant.state_dim() > 5)
      mt.peak_abs_x6 = PeakX6(plant, result.sim, tr.x.row(5).cwiseAbs().maxCoeff());
  } else {
    // The same quantities from the summary (simulate.hpp says why they are the same bits).
    const SimulationSummary& s = result.sim.summary;
    mt.peak_voltage_V = s.peak_abs_v;
    mt.peak_pitch_rate_deg_s = s.peak_abs_x(3) * kRadToDeg;
    mt.peak_pitch_deg = s.peak_abs_x(2) * kRadToDeg;
    const auto t = [&](Eigen::Index k) { return static_cast<double>(k) * sim.dt; };
    mt.pitch_settling_time_s = SettlingTime(t, s, 1, 2, completed);
    mt.theta_settling_time_s = SettlingTime(t, s, 0, 0, completed);
    mt.final_state = s.last_x;
    if (plant.state_dim() > 5) mt.peak_abs_x6 = PeakX6(plant, result.sim, s.peak_abs_x(5));
  }
  if (mt.pitch_settling_time_s && mt.theta_settling_time_s)
    mt.settling_time_s = std::max(*mt.pitch_settling_time_s, *mt.theta_settling_time_s);
  mt.final_state(0) += result.reference_rad;
  if (plant.extended_state() == 5 && mt.final_state.size() > 5) {
    const int e = sim.record == Record::kTrajectory
                      ? result.sim.trajectory.exponent(result.sim.trajectory.size() - 1)
                      : result.sim.summary.last_exponent;
    mt.final_state(5) = std::ldexp(mt.final_state(5), e);  // +-inf past double's range
  }

  const double psi_end = std::abs(mt.final_state(2)) * kRadToDeg;
  const double rate_end = std::abs(mt.final_state(3)) * kRadToDeg;
  if (!completed) {
    result.stable = false;
    result.verdict = fmt::format("unstable: stopped at t = {:.4f} s, {}", result.sim.stop_time,
                                 result.sim.reason);
  } else if (psi_end >= options.criterion.final_pitch_deg ||
             rate_end >= options.criterion.final_pitch_rate_deg_s) {
    result.stable = false;
    result.verdict = fmt::format(
        "unstable: at t = {:g} s |psi| = {:.4g} deg, |psi_dot| = {:.4g} deg/s (need < {:g}, < "
        "{:g})",
        result.sim.stop_time, psi_end, rate_end, options.criterion.final_pitch_deg,
        options.criterion.final_pitch_rate_deg_s);
  } else {
    result.stable = true;
    result.verdict =
        fmt::format("stable: at t = {:g} s |psi| = {:.3g} deg, |psi_dot| = {:.3g} deg/s",
                    result.sim.stop_time, psi_end, rate_end);
  }
  return result;
}

}  // namespace nfoc
