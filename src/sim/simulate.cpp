#include "nfoc/sim/simulate.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <fmt/format.h>
#include <boost/numeric/odeint.hpp>

#include "nfoc/error.hpp"

namespace nfoc {

const char* ToString(Integrator integrator) {
  switch (integrator) {
    case Integrator::kRk4:
      return "rk4";
    case Integrator::kAdaptive:
      return "adaptive";
  }
  return "unknown";
}

Integrator ParseIntegrator(std::string_view name, std::string_view field) {
  return internal::ParseName(name, field, {Integrator::kRk4, Integrator::kAdaptive});
}

const char* ToString(ControlHold hold) {
  switch (hold) {
    case ControlHold::kControl:
      return "control";
    case ControlHold::kExtendedRate:
      return "rate";
    case ControlHold::kStage:
      return "stage";
  }
  return "unknown";
}

ControlHold ParseControlHold(std::string_view name, std::string_view field) {
  return internal::ParseName(
      name, field, {ControlHold::kControl, ControlHold::kExtendedRate, ControlHold::kStage});
}

const char* ToString(Record record) {
  switch (record) {
    case Record::kTrajectory:
      return "trajectory";
    case Record::kSummary:
      return "summary";
  }
  return "unknown";
}

Record ParseRecord(std::string_view name, std::string_view field) {
  return internal::ParseName(name, field, {Record::kTrajectory, Record::kSummary});
}

const char* ToString(RunStatus status) {
  switch (status) {
    case RunStatus::kCompleted:
      return "completed";
    case RunStatus::kDiverged:
      return "diverged";
    case RunStatus::kNonFinite:
      return "non_finite";
    case RunStatus::kControlFailed:
      return "control_failed";
  }
  return "unknown";
}

RunStatus ParseRunStatus(std::string_view name, std::string_view field) {
  return internal::ParseName(name, field,
                             {RunStatus::kCompleted, RunStatus::kDiverged, RunStatus::kNonFinite,
                              RunStatus::kControlFailed});
}

bool SimulationOptions::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    if (FieldError e = internal::CheckPositive("dt", dt)) return e;
    if (FieldError e = internal::CheckPositive("duration", duration)) return e;
    if (dt > duration)
      return FieldError{"dt", fmt::format("must not exceed duration ({} > {})", dt, duration)};
    if (duration / dt > 1e8)
      return FieldError{"dt",
                        fmt::format("gives {:.0f} steps; at most 1e8 are allowed", duration / dt)};
    if (FieldError e = internal::CheckPositive("relative_tolerance", relative_tolerance)) return e;
    if (FieldError e = internal::CheckPositive("absolute_tolerance", absolute_tolerance)) return e;
    if (FieldError e = internal::CheckPositive("state_limit", state_limit)) return e;
    if (FieldError e = internal::CheckPositive("settling_band_fraction", settling_band_fraction))
      return e;
    if (settling_band_fraction > 1.0)
      return FieldError{"settling_band_fraction",
                        fmt::format("must be at most 1, got {}", settling_band_fraction)};
    if (!summary_thresholds.empty() && summary_thresholds.size() != summary_rows.size())
      return FieldError{"summary_thresholds",
                        fmt::format("has {} entries for {} summary rows", summary_thresholds.size(),
                                    summary_rows.size())};
    for (double v : summary_thresholds)
      if (std::isnan(v)) return FieldError{"summary_thresholds", "must not be NaN"};
    for (double v : state_limits)
      if (!(v > 0.0) || std::isinf(v))
        return FieldError{"state_limits", fmt::format("each must be finite and > 0, got {}", v)};
    if (!(control_period >= 0.0) || std::isinf(control_period))
      return FieldError{"control_period",
                        fmt::format("must be finite and >= 0 (0: none), got {}", control_period)};
    if (hold != ControlHold::kControl && (integrator != Integrator::kRk4 || control_period != 0.0))
      return FieldError{"hold", fmt::format("{} needs the rk4 integrator without a control period",
                                            ToString(hold))};
    if (control_period == 0.0) {
      if (compute_delay) return FieldError{"compute_delay", "needs a control_period > 0"};
      return {};
    }
    if (dt > kMaxSampledDt)
      return FieldError{"dt", fmt::format("must be at most {} s with a control period, got {}",
                                          kMaxSampledDt, dt)};
    if (control_period > duration)
      return FieldError{"control_period", fmt::format("must not exceed duration ({} > {})",
                                                      control_period, duration)};
    // A relative tolerance far above the rounding of T/dt (0.004 / 1e-4 is 40.000000000000007)
    // and far below any step a user could mean.
    const double ratio = control_period / dt;
    if (std::abs(ratio - std::round(ratio)) > 1e-9 * ratio)
      return FieldError{
          "control_period",
          fmt::format("must be a whole multiple of dt = {} s, got {} s ({:.6g} steps)", dt,
                      control_period, ratio)};
    return {};
  };
  return internal::ReportValid(check(), why);
}

void SimulationOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

namespace {

// One classical RK4 step of x' = f(x) for f(x, k) writing k = f(x).
template <typename F>
void Rk4StepWith(const F& f, double h, Eigen::VectorXd& x, Eigen::VectorXd& k1, Eigen::VectorXd& k2,
                 Eigen::VectorXd& k3, Eigen::VectorXd& k4, Eigen::VectorXd& xs) {
  f(x, k1);
  xs = x + 0.5 * h * k1;
  f(xs, k2);
  xs = x + 0.5 * h * k2;
  f(xs, k3);
  xs = x + h * k3;
  f(xs, k4);
  x += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

// Rk4Step in the scaled coordinates at exponent E (SdcPlant::DynamicsScaled).
void Rk4StepScaled(const SdcPlant& plant, int exponent, const Eigen::VectorXd& u, double h,
                   Eigen::VectorXd& x, Eigen::VectorXd& k1, Eigen::VectorXd& k2,
                   Eigen::VectorXd& k3, Eigen::VectorXd& k4, Eigen::VectorXd& xs) {
  Rk4StepWith([&](const Eigen::VectorXd& y,
                  Eigen::VectorXd& k) { plant.DynamicsScaled(y, exponent, u, k); },
              h, x, k1, k2, k3, k4, xs);
}

}  // namespace

void Rk4Step(const SdcPlant& plant, const Eigen::VectorXd& u, double h, Eigen::VectorXd& x,
             Eigen::VectorXd& k1, Eigen::VectorXd& k2, Eigen::VectorXd& k3, Eigen::VectorXd& k4,
             Eigen::VectorXd& xs) {
  Rk4StepWith([&](const Eigen::VectorXd& y, Eigen::VectorXd& k) { plant.Dynamics(y, u, k); }, h, x,
              k1, k2, k3, k4, xs);
}

namespace {

// x_i = s 2^E is past the plant's extended_state_scale(): where the step measures count and
// ControlHold::kExtendedRate holds a rate (E > 0 is always past it).
bool PastExtendedScale(double s, int exponent, double scale) {
  return s != 0.0 && (exponent > 0 || std::abs(s) > scale);
}

// Moves x_i and E by kScaleStep when |x_i| leaves [kScaleDownBelow, kScaleUpAbove] (E > 0 for
// the lower end): exact, as the scale is a power of two. False when E would pass its maximum.
bool Rescale(Eigen::VectorXd& x, Eigen::Index i, int& exponent) {
  const double a = std::abs(x(i));
  if (a > kScaleUpAbove && std::isfinite(a)) {
    if (exponent + kScaleStep > kMaxScaleExponent) return false;
    x(i) = std::ldexp(x(i), -kScaleStep);
    exponent += kScaleStep;
  } else if (exponent > 0 && a < kScaleDownBelow) {
    x(i) = std::ldexp(x(i), kScaleStep);
    exponent -= kScaleStep;
  }
  return true;
}

// Stops a run: returns false and fills status/reason when x or u is unusable. limits has one
// entry per state (SimulationOptions::state_limits, or state_limit throughout).
bool CheckState(const SimulationOptions& options, const Eigen::VectorXd& limits,
                const Eigen::VectorXd& x, SimulationResult& r) {
  // Every step passes: one pass says x is finite and within its limits (a NaN fails the
  // comparison, and the limits are finite), leaving only the bounds; failures take the full path
  // below, which names the first test failed.
  bool within = true;
  for (Eigen::Index i = 0; i < x.size(); ++i) within &= std::abs(x(i)) <= limits(i);
  if (within) {
    for (const auto& b : options.divergence_bounds)
      if (std::abs(x(b.index)) > b.limit) within = false;
    if (within) return true;
  }
  if (!x.allFinite()) {
    r.status = RunStatus::kNonFinite;
    r.reason = "the state became non-finite";
    return false;
  }
  for (const auto& b : options.divergence_bounds) {
    if (std::abs(x(b.index)) > b.limit) {
      r.status = RunStatus::kDiverged;
      r.reason = b.label.empty() ? fmt::format("|x{}| exceeded {}", b.index + 1, b.limit) : b.label;
      return false;
    }
  }
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    if (std::abs(x(i)) > limits(i)) {
      r.status = RunStatus::kDiverged;
      r.reason = fmt::format("|x{}| exceeded {:.0e}", i + 1, limits(i));
      return false;
    }
  }
  return true;
}

void ControlFailed(const Controller& c, SimulationResult& r) {
  r.status = RunStatus::kControlFailed;
  r.reason =
      fmt::format("{} could not form a control: {}", c.name(), c.last_summary().BriefReport());
}

struct StopRun {};  // thrown inside the odeint callbacks only, caught below

// Keeps the samples options.record asks for, in buffers sized once (no allocation per step).
// Sample(k, x, u) records x_k, the control applied from t_k and its physical input; each sample
// is recorded once, in time order (the summary's peaks fold them as they come).
class Recorder {
 public:
  Recorder(const SdcPlant& plant, const SimulationOptions& options, Eigen::Index steps,
           SimulationResult& r)
      : plant_(plant),
        dt_(options.dt),
        full_(options.record == Record::kTrajectory),
        ext_(plant.extended_state()),
        ext_scale_(plant.extended_state_scale()),
        r_(r) {
    const Eigen::Index n = plant.state_dim(), m = plant.input_dim();
    const Eigen::Index mv = plant.physical_input_dim();
    // Written sample by sample, never zeroed first: a zero fill would touch 8 MB twice.
    if (full_) {
      Trajectory& tr = r.trajectory;
      tr.t.resize(steps + 1);
      tr.x.resize(n, steps + 1);
      tr.u.resize(m, steps + 1);
      tr.v.resize(mv, steps + 1);
      tr.extended_state = ext_;
      if (ext_ >= 0) tr.exponent.resize(steps + 1);
      return;
    }
    SimulationSummary& s = r.summary;
    rows_ = options.summary_rows;
    thresholds_ = options.summary_thresholds;
    thresholds_.resize(rows_.size(), std::numeric_limits<double>::infinity());
    fraction_ = options.settling_band_fraction;
    s.rows.resize(rows_.size());
    for (SummaryRow& row : s.rows) row.head.resize(std::min(steps + 1, kSummaryHead));
    s.peak_abs_x.resize(n);
    s.last_x.resize(n);
    s.last_u.resize(m);
    s.last_v.resize(mv);
  }

  void Sample(Eigen::Index k, const Eigen::VectorXd& x, const Eigen::VectorXd& u,
              int exponent = 0) {
    if (ext_ >= 0) {
      const ScaledValue a{std::abs(x(ext_)), exponent};
      if (!r_.peak_abs_extended || ScaledValue::AbsLess(*r_.peak_abs_extended, a) ||
          std::isnan(a.mantissa))
        r_.peak_abs_extended = a;
      r_.max_exponent = std::max(r_.max_exponent, exponent);
      ExtendedStep(x(ext_), exponent);
    }
    if (full_) {
      Trajectory& tr = r_.trajectory;
      tr.t(k) = static_cast<double>(k) * dt_;
      tr.x.col(k) = x;
      tr.u.col(k) = u;
      if (ext_ >= 0) tr.exponent(k) = exponent;
      PhysicalInput(x, u, exponent, tr.v.col(k));
      return;
    }
    SimulationSummary& s = r_.summary;
    s.last_x = x;
    s.last_u = u;
    s.last_exponent = exponent;
    PhysicalInput(x, u, exponent, s.last_v);
    for (std::size_t j = 0; j < rows_.size(); ++j) {
      const Eigen::Index i = rows_[j];
      const double a = std::abs(x(i));
      SummaryRow& row = s.rows[j];
      if (k < row.head.size()) row.head(k) = x(i);
      // A new peak moves the band: only this sample and later ones can still be the last
      // outside it (an infinite peak has nothing outside).
      if (first_ || s.peak_abs_x(i) < a)
        row.last_outside_band = a > fraction_ * a ? k : -1;
      else if (a > fraction_ * s.peak_abs_x(i))
        row.last_outside_band = k;
      if (a >= thresholds_[j]) row.last_at_or_above = k;
    }
    // Eigen's maxCoeff() fold over the trajectory: res = max(res, next) from the first sample
    // on, so the peaks are the same bits.
    for (Eigen::Index i = 0; i < x.size(); ++i) {
      const double a = std::abs(x(i));
      s.peak_abs_x(i) = first_ ? a : std::max(s.peak_abs_x(i), a);
    }
    for (Eigen::Index i = 0; i < s.last_v.size(); ++i) {
      const double a = std::abs(s.last_v(i));
      s.peak_abs_v = first_ && i == 0 ? a : std::max(s.peak_abs_v, a);
    }
    first_ = false;
  }

  // Trims the record to samples 0..last. Callers then `return r;`, which moves the (possibly
  // 1e8-sample) trajectory; a lambda returning r would copy it.
  void Finish(Eigen::Index last) {
    if (full_) {
      Trajectory& tr = r_.trajectory;
      tr.t.conservativeResize(last + 1);
      tr.x.conservativeResize(Eigen::NoChange, last + 1);
      tr.u.conservativeResize(Eigen::NoChange, last + 1);
      tr.v.conservativeResize(Eigen::NoChange, last + 1);
      if (ext_ >= 0) tr.exponent.conservativeResize(last + 1);
      r_.stop_time = tr.t(last);
      return;
    }
    SimulationSummary& s = r_.summary;
    s.samples = last + 1;
    // The fold above saw the scaled values; the true peak is the exact one.
    if (ext_ >= 0 && r_.peak_abs_extended) s.peak_abs_x(ext_) = r_.peak_abs_extended->ToDouble();
    for (SummaryRow& row : s.rows) row.head.conservativeResize(std::min(last + 1, row.head.size()));
    r_.stop_time = static_cast<double>(last) * dt_;  // = Trajectory::t(last)
  }

 private:
  // The step from the last sample to x_i = s 2^E: the exponents differ by a multiple of
  // kScaleStep at most once a step, so s 2^(E - E_last) stays in double's range.
  void ExtendedStep(double s, int exponent) {
    if (has_last_ && PastExtendedScale(last_ext_, last_ext_exponent_, ext_scale_)) {
      const double now = std::ldexp(s, exponent - last_ext_exponent_);
      const double change = std::abs(now - last_ext_) / std::abs(last_ext_);
      if (change > r_.max_relative_extended_step) r_.max_relative_extended_step = change;
      if (now != 0.0 && std::signbit(now) != std::signbit(last_ext_)) ++r_.extended_step_reversals;
    }
    has_last_ = true;
    last_ext_ = s;
    last_ext_exponent_ = exponent;
  }

  void PhysicalInput(const Eigen::VectorXd& x, const Eigen::VectorXd& u, int exponent,
                     VecRef v) const {
    if (exponent == 0)
      plant_.PhysicalInput(x, u, v);
    else
      plant_.PhysicalInputScaled(x, exponent, u, v);
  }

  const SdcPlant& plant_;
  const double dt_;
  const bool full_;
  const Eigen::Index ext_;
  const double ext_scale_;
  SimulationResult& r_;
  std::vector<Eigen::Index> rows_;
  std::vector<double> thresholds_;
  double fraction_ = 0.0;
  bool first_ = true;
  bool has_last_ = false;
  double last_ext_ = 0.0;  // the extended state's last sample, s 2^E
  int last_ext_exponent_ = 0;
};

// The sampled-data loop (SimulationOptions::control_period > 0) after x0 passed CheckState: the
// law evaluated at every p-th step only, its output held over the p steps between.
void RunSampled(const SdcPlant& plant, Controller& controller, Eigen::VectorXd& x,
                const SimulationOptions& options, const Eigen::VectorXd& limits, Eigen::Index steps,
                SimulationResult& r, Recorder& rec) {
  const Eigen::Index n = x.size(), m = controller.input_dim();
  const auto p = static_cast<Eigen::Index>(std::llround(options.control_period / options.dt));
  const Eigen::VectorXd no_u = Eigen::VectorXd::Zero(m);
  // held: the input over the current period; pending (compute delay only): the control computed
  // at this sample, applied from the next.
  Eigen::VectorXd held = no_u, pending = no_u, u(m);
  auto sample = [&](const Eigen::VectorXd& xs) {
    if (!controller.Compute(xs, u)) {
      ControlFailed(controller, r);
      return false;
    }
    ++r.control_updates;
    if (!u.allFinite()) {
      r.status = RunStatus::kNonFinite;
      r.reason = "the control became non-finite";
      return false;
    }
    if (options.compute_delay) {
      held = pending;
      pending = u;
    } else {
      held = u;
    }
    return true;
  };
  // As the continuous-update loop: the last sample records the control applied from t_steps on
  // (a new sample's only when t_steps is a sample instant).
  auto finish = [&] {
    Eigen::VectorXd u_last = held;
    if (steps % p == 0) {
      if (options.compute_delay)
        u_last = pending;
      else if (controller.Compute(x, u) && u.allFinite())
        u_last = u;
    }
    rec.Sample(steps, x, u_last);
    rec.Finish(steps);
  };

  if (options.integrator == Integrator::kRk4) {
    const double h = options.dt;
    Eigen::VectorXd k1(n), k2(n), k3(n), k4(n), xs(n);
    for (Eigen::Index k = 0; k < steps; ++k) {
      if (k % p == 0 && !sample(x)) {
        rec.Sample(k, x, no_u);
        rec.Finish(k);
        return;
      }
      rec.Sample(k, x, held);
      Rk4Step(plant, held, h, x, k1, k2, k3, k4, xs);
      if (!CheckState(options, limits, x, r)) {
        rec.Sample(k + 1, x, no_u);
        rec.Finish(k + 1);
        return;
      }
    }
    finish();
    return;
  }

  // Adaptive: Dormand-Prince over each period under the held control, restarted at every sample
  // (the right-hand side jumps there).
  namespace odeint = boost::numeric::odeint;
  using State = std::vector<double>;
  State s(x.data(), x.data() + n);
  Eigen::VectorXd xs(n), dx(n);
  auto rhs = [&](const State& y, State& dydt, double /*t*/) {
    xs = Eigen::Map<const Eigen::VectorXd>(y.data(), n);
    if (!xs.allFinite()) throw StopRun{};
    plant.Dynamics(xs, held, dx);
    Eigen::Map<Eigen::VectorXd>(dydt.data(), n) = dx;
  };
  Eigen::Index last = 0;  // the last sample recorded
  try {
    for (Eigen::Index k0 = 0; k0 < steps; k0 += p) {
      const Eigen::Index k1 = std::min(k0 + p, steps);
      x = Eigen::Map<const Eigen::VectorXd>(s.data(), n);
      if (!sample(x)) {
        rec.Sample(k0, x, no_u);
        rec.Finish(k0);
        return;
      }
      rec.Sample(k0, x, held);
      last = k0;
      // Samples strictly inside the period; k1 is the next period's first (or the last sample).
      auto observer = [&](const State& y, double t) {
        const Eigen::Index idx = k0 + static_cast<Eigen::Index>(std::llround(t / options.dt));
        if (idx <= last || idx >= k1) return;
        last = idx;
        xs = Eigen::Map<const Eigen::VectorXd>(y.data(), n);
        if (!CheckState(options, limits, xs, r)) {
          rec.Sample(idx, xs, no_u);
          throw StopRun{};
        }
        rec.Sample(idx, xs, held);
      };
      auto stepper = odeint::make_controlled(options.absolute_tolerance, options.relative_tolerance,
                                             odeint::runge_kutta_dopri5<State>());
      // Local time from 0: the observer's times are then whole multiples of dt to rounding.
      odeint::integrate_const(stepper, rhs, s, 0.0, static_cast<double>(k1 - k0) * options.dt,
                              options.dt, observer);
      x = Eigen::Map<const Eigen::VectorXd>(s.data(), n);
      if (!CheckState(options, limits, x, r)) {
        rec.Sample(k1, x, no_u);
        rec.Finish(k1);
        return;
      }
    }
  } catch (const StopRun&) {
    if (r.status == RunStatus::kCompleted) {
      r.status = RunStatus::kNonFinite;
      r.reason = "the state became non-finite";
    }
    rec.Finish(last);
    return;
  } catch (const odeint::step_adjustment_error& e) {
    r.status = RunStatus::kDiverged;
    r.reason = fmt::format("adaptive integrator could not meet its tolerance: {}", e.what());
    rec.Finish(last);
    return;
  }
  finish();
}

}  // namespace

SimulationResult Simulate(const SdcPlant& plant, Controller& controller, const ConstVecRef& x0,
                          const SimulationOptions& options) {
  options.Validate();
  const Eigen::Index n = plant.state_dim(), m = plant.input_dim();
  internal::RequireSize("x0", x0, n, 1);
  internal::RequireAllFinite("x0", x0);
  if (controller.state_dim() != n || controller.input_dim() != m)
    throw InputError("controller", "dimensions do not match the plant");

  // CheckState reads x(index) at every step: an index past the state would read past x.
  for (const DivergenceBound& b : options.divergence_bounds) {
    if (b.index < 0 || b.index >= n)
      throw InputError("divergence_bounds",
                       fmt::format("index {} is not a state index (0 to {})", b.index, n - 1));
    if (std::isnan(b.limit))
      throw InputError("divergence_bounds", fmt::format("the limit on x{} is NaN", b.index + 1));
  }
  if (!options.state_limits.empty() && static_cast<Eigen::Index>(options.state_limits.size()) != n)
    throw InputError("state_limits",
                     fmt::format("has {} entries for {} states", options.state_limits.size(), n));
  const Eigen::VectorXd limits =
      options.state_limits.empty()
          ? Eigen::VectorXd::Constant(n, options.state_limit)
          : Eigen::Map<const Eigen::VectorXd>(options.state_limits.data(), n).eval();
  for (Eigen::Index i : options.summary_rows)
    if (options.record == Record::kSummary && (i < 0 || i >= n))
      throw InputError("summary_rows",
                       fmt::format("index {} is not a state index (0 to {})", i, n - 1));

  controller.Reset();  // a run depends on its own inputs, not on what this controller ran before
  const auto steps = static_cast<Eigen::Index>(std::llround(options.duration / options.dt));
  SimulationResult r;
  Recorder rec(plant, options, steps, r);
  // A sample whose control was never applied (the run stopped there) records u = 0.
  const Eigen::VectorXd no_u = Eigen::VectorXd::Zero(m);

  Eigen::VectorXd x = x0, u(m);
  Eigen::Index k = 0;
  if (!CheckState(options, limits, x, r)) {
    rec.Sample(0, x, no_u);
    rec.Finish(0);
    return r;
  }
  if (options.control_period > 0.0) {
    RunSampled(plant, controller, x, options, limits, steps, r, rec);
    return r;
  }

  if (options.integrator == Integrator::kRk4) {
    const double h = options.dt;
    Eigen::VectorXd k1(n), k2(n), k3(n), k4(n), xs(n), u_before(m);
    const Eigen::Index ext = plant.extended_state();
    const bool rescale = ext >= 0 && controller.follows_scaled_state();
    const Eigen::Index rate_input =
        options.hold == ControlHold::kExtendedRate && ext >= 0 ? plant.extended_state_input() : -1;
    const double ext_scale = plant.extended_state_scale();
    Eigen::VectorXd u_stage(m);
    const bool every_stage = options.hold == ControlHold::kStage;
    int e = 0;  // the scaled coordinates' exponent (0: unscaled)
    // The law and the plant in the coordinates of the current exponent.
    auto compute_at = [&](const Eigen::VectorXd& y, Eigen::VectorXd& out) {
      return e == 0 ? controller.Compute(y, out) : controller.ComputeScaled(y, e, out);
    };
    auto compute = [&] { return compute_at(x, u); };
    auto dynamics = [&](const Eigen::VectorXd& y, const Eigen::VectorXd& uy, Eigen::VectorXd& dy) {
      if (e == 0)
        plant.Dynamics(y, uy, dy);
      else
        plant.DynamicsScaled(y, e, uy, dy);
    };
    for (k = 0; k < steps; ++k) {
      if (!compute()) {
        ControlFailed(controller, r);
        rec.Sample(k, x, no_u, e);
        rec.Finish(k);
        return r;
      }
      ++r.control_updates;
      if (!u.allFinite()) {
        r.status = RunStatus::kNonFinite;
        r.reason = "the control became non-finite";
        rec.Sample(k, x, no_u, e);
        rec.Finish(k);
        return r;
      }
      rec.Sample(k, x, u, e);
      if (every_stage) {
        // ControlHold::kStage: stage 1 is x itself (u above); stages 2-4 compute their own.
        bool formed = true, finite = true;
        Rk4StepWith(
            [&](const Eigen::VectorXd& y, Eigen::VectorXd& dy) {
              const Eigen::VectorXd* uy = &u;
              if (&y != &x) {
                if (formed && finite) {
                  formed = compute_at(y, u_stage);
                  finite = u_stage.allFinite();
                  if (formed) ++r.control_updates;
                }
                uy = &u_stage;
              }
              dynamics(y, *uy, dy);
            },
            h, x, k1, k2, k3, k4, xs);
        // A stage without a usable control ends the run at the step's start (sample k), as a
        // failed update there would.
        if (!formed || !finite) {
          if (!formed) {
            ControlFailed(controller, r);
          } else {
            r.status = RunStatus::kNonFinite;
            r.reason = "the control became non-finite";
          }
          rec.Finish(k);
          return r;
        }
      } else if (rate_input >= 0 && PastExtendedScale(x(ext), e, ext_scale)) {
        const double from = x(ext);
        // ControlHold::kExtendedRate: u_j(t) = u_j(t_k) x_i(t) / x_i(t_k) at each stage (the
        // ratio is the same in scaled coordinates, where the exponent is fixed over the step).
        ++r.rate_held_steps;
        Rk4StepWith(
            [&](const Eigen::VectorXd& y, Eigen::VectorXd& dy) {
              u_stage = u;
              u_stage(rate_input) = u(rate_input) * (y(ext) / from);
              dynamics(y, u_stage, dy);
            },
            h, x, k1, k2, k3, k4, xs);
      } else if (e == 0) {
        Rk4Step(plant, u, h, x, k1, k2, k3, k4, xs);
      } else {
        Rk4StepScaled(plant, e, u, h, x, k1, k2, k3, k4, xs);
      }
      if (rescale && !Rescale(x, ext, e)) {
        r.status = RunStatus::kDiverged;
        r.reason = fmt::format("|{}| passed 2^{}, the end of the range extension",
                               plant.StateName(ext), kMaxScaleExponent + 960);
        rec.Sample(k + 1, x, no_u, e);
        rec.Finish(k + 1);
        return r;
      }
      if (!CheckState(options, limits, x, r)) {
        rec.Sample(k + 1, x, no_u, e);
        rec.Finish(k + 1);
        return r;
      }
    }
    // The last sample repeats the last control unless the law gives a usable one there
    // (Compute may write u before failing, hence the copy).
    u_before = u;
    if (compute() && u.allFinite())
      rec.Sample(steps, x, u, e);
    else
      rec.Sample(steps, x, u_before, e);
    rec.Finish(steps);
    return r;
  }

  // Adaptive: continuous feedback, the law evaluated at every stage.
  namespace odeint = boost::numeric::odeint;
  using State = std::vector<double>;
  State s(x.data(), x.data() + n);
  Eigen::VectorXd xs(n), dx(n);
  auto rhs = [&](const State& y, State& dydt, double /*t*/) {
    xs = Eigen::Map<const Eigen::VectorXd>(y.data(), n);
    if (!xs.allFinite()) throw StopRun{};
    if (!controller.Compute(xs, u)) {
      ControlFailed(controller, r);
      throw StopRun{};
    }
    ++r.control_updates;
    plant.Dynamics(xs, u, dx);
    Eigen::Map<Eigen::VectorXd>(dydt.data(), n) = dx;
  };
  Eigen::Index recorded = -1;
  auto observer = [&](const State& y, double t) {
    const auto idx = static_cast<Eigen::Index>(std::llround(t / options.dt));
    if (idx > steps || idx <= recorded) return;
    recorded = idx;
    xs = Eigen::Map<const Eigen::VectorXd>(y.data(), n);
    if (!CheckState(options, limits, xs, r)) {
      rec.Sample(idx, xs, no_u);
      throw StopRun{};
    }
    rec.Sample(idx, xs, controller.Compute(xs, u) ? u : no_u);
  };
  // Sample 0 is the observer's first; a run stopped before that records x0 alone.
  auto finish = [&] {
    if (recorded < 0) rec.Sample(0, x, no_u);
    rec.Finish(std::max<Eigen::Index>(recorded, 0));
  };
  try {
    auto stepper = odeint::make_controlled(options.absolute_tolerance, options.relative_tolerance,
                                           odeint::runge_kutta_dopri5<State>());
    odeint::integrate_const(stepper, rhs, s, 0.0, static_cast<double>(steps) * options.dt,
                            options.dt, observer);
  } catch (const StopRun&) {
    if (r.status == RunStatus::kCompleted) {
      r.status = RunStatus::kNonFinite;
      r.reason = "the state became non-finite";
    }
    finish();
    return r;
  } catch (const odeint::step_adjustment_error& e) {
    r.status = RunStatus::kDiverged;
    r.reason = fmt::format("adaptive integrator could not meet its tolerance: {}", e.what());
    finish();
    return r;
  }
  finish();
  return r;
}

}  // namespace nfoc
