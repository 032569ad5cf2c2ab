#include "nfoc/sim/simulate.hpp"

#include <cmath>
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

void SimulationOptions::Validate() const {
  internal::RequirePositive("dt", dt);
  internal::RequirePositive("duration", duration);
  if (dt > duration)
    throw InputError("dt", fmt::format("must not exceed duration ({} > {})", dt, duration));
  if (duration / dt > 1e8)
    throw InputError("dt",
                     fmt::format("gives {:.0f} steps; at most 1e8 are allowed", duration / dt));
  internal::RequirePositive("relative_tolerance", relative_tolerance);
  internal::RequirePositive("absolute_tolerance", absolute_tolerance);
  internal::RequirePositive("state_limit", state_limit);
}

namespace {

// Stops a run: returns false and fills status/reason when x or u is unusable.
bool CheckState(const SimulationOptions& options, const Eigen::VectorXd& x, SimulationResult& r) {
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
  if (x.cwiseAbs().maxCoeff() > options.state_limit) {
    r.status = RunStatus::kDiverged;
    r.reason = fmt::format("a state exceeded {:.0e} in magnitude", options.state_limit);
    return false;
  }
  return true;
}

void ControlFailed(const Controller& c, SimulationResult& r) {
  r.status = RunStatus::kControlFailed;
  r.reason =
      fmt::format("{} could not form a control: {}", c.name(), c.last_summary().BriefReport());
}

struct StopRun {};  // thrown inside the odeint callbacks only, caught below

}  // namespace

SimulationResult Simulate(const SdcPlant& plant, Controller& controller, const ConstVecRef& x0,
                          const SimulationOptions& options) {
  options.Validate();
  const Eigen::Index n = plant.state_dim(), m = plant.input_dim();
  internal::RequireSize("x0", x0, n, 1);
  internal::RequireAllFinite("x0", x0);
  if (controller.state_dim() != n || controller.input_dim() != m)
    throw InputError("controller", "dimensions do not match the plant");

  controller.Reset();  // a run depends on its own inputs, not on what this controller ran before
  const auto steps = static_cast<Eigen::Index>(std::llround(options.duration / options.dt));
  SimulationResult r;
  Trajectory& tr = r.trajectory;
  tr.t.resize(steps + 1);
  tr.x.resize(n, steps + 1);
  tr.u.setZero(m, steps + 1);
  const Eigen::Index mv = plant.physical_input_dim();
  tr.v.setZero(mv, steps + 1);

  Eigen::VectorXd x = x0, u(m);
  Eigen::Index k = 0;
  tr.t(0) = 0.0;
  tr.x.col(0) = x;
  // Trims the trajectory to the samples recorded. Callers then `return r;`, which moves the
  // (possibly 1e8-sample) trajectory; a lambda returning r would copy it.
  auto finish = [&](Eigen::Index last) {
    tr.t.conservativeResize(last + 1);
    tr.x.conservativeResize(n, last + 1);
    tr.u.conservativeResize(m, last + 1);
    for (Eigen::Index k = 0; k <= last; ++k)
      plant.PhysicalInput(tr.x.col(k), tr.u.col(k), tr.v.col(k));
    tr.v.conservativeResize(mv, last + 1);
    r.stop_time = tr.t(last);
  };
  if (!CheckState(options, x, r)) {
    finish(0);
    return r;
  }

  if (options.integrator == Integrator::kRk4) {
    const double h = options.dt;
    Eigen::VectorXd k1(n), k2(n), k3(n), k4(n), xs(n);
    for (k = 0; k < steps; ++k) {
      if (!controller.Compute(x, u)) {
        ControlFailed(controller, r);
        finish(k);
        return r;
      }
      ++r.control_updates;
      if (!u.allFinite()) {
        r.status = RunStatus::kNonFinite;
        r.reason = "the control became non-finite";
        finish(k);
        return r;
      }
      tr.u.col(k) = u;
      plant.Dynamics(x, u, k1);
      xs = x + 0.5 * h * k1;
      plant.Dynamics(xs, u, k2);
      xs = x + 0.5 * h * k2;
      plant.Dynamics(xs, u, k3);
      xs = x + h * k3;
      plant.Dynamics(xs, u, k4);
      x += (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
      tr.t(k + 1) = static_cast<double>(k + 1) * h;
      tr.x.col(k + 1) = x;
      if (!CheckState(options, x, r)) {
        finish(k + 1);
        return r;
      }
    }
    tr.u.col(steps) = tr.u.col(steps > 0 ? steps - 1 : 0);
    if (controller.Compute(x, u) && u.allFinite()) tr.u.col(steps) = u;
    finish(steps);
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
    tr.t(idx) = static_cast<double>(idx) * options.dt;
    tr.x.col(idx) = xs;
    if (!CheckState(options, xs, r)) throw StopRun{};
    if (controller.Compute(xs, u)) tr.u.col(idx) = u;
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
    finish(std::max<Eigen::Index>(recorded, 0));
    return r;
  } catch (const odeint::step_adjustment_error& e) {
    r.status = RunStatus::kDiverged;
    r.reason = fmt::format("adaptive integrator could not meet its tolerance: {}", e.what());
    finish(std::max<Eigen::Index>(recorded, 0));
    return r;
  }
  finish(std::max<Eigen::Index>(recorded, 0));
  return r;
}

}  // namespace nfoc
