// The sampled-data closed loop (SimulationOptions::control_period): zero-order hold and compute
// delay against the exact discrete recursion of a linear plant, the period -> 0 limit on the
// robot, and the options' validation.
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>
#include <unsupported/Eigen/MatrixFunctions>

#include "nfoc/control/lqr.hpp"
#include "nfoc/error.hpp"
#include "nfoc/model/linear_plant.hpp"
#include "nfoc/sim/simulate.hpp"
#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/run.hpp"

namespace nfoc {
namespace {

// x' = A x + B u, u = -K x: a damped, open-loop unstable pair so a late control shows.
struct Linear {
  Eigen::MatrixXd A = (Eigen::MatrixXd(2, 2) << 0, 1, 2, -0.5).finished();
  Eigen::MatrixXd B = (Eigen::MatrixXd(2, 1) << 0, 1).finished();
  Eigen::MatrixXd K = (Eigen::MatrixXd(1, 2) << 6, 3).finished();
  Eigen::Vector2d x0{1.0, -0.5};
  // ZOH over T: exp([[A, B], [0, 0]] T) = [[Ad, Bd], [0, I]].
  void Zoh(double T, Eigen::MatrixXd& Ad, Eigen::MatrixXd& Bd) const {
    Eigen::MatrixXd M = Eigen::MatrixXd::Zero(3, 3);
    M.topLeftCorner(2, 2) = A;
    M.topRightCorner(2, 1) = B;
    const Eigen::MatrixXd E = (M * T).exp();
    Ad = E.topLeftCorner(2, 2);
    Bd = E.topRightCorner(2, 1);
  }
};

SimulationOptions Sampled(double T, double dt, bool delay, Integrator integrator) {
  SimulationOptions o;
  o.dt = dt;
  o.duration = 2.0;
  o.control_period = T;
  o.compute_delay = delay;
  o.integrator = integrator;
  return o;
}

class ZohRecursion : public ::testing::TestWithParam<Integrator> {};

TEST_P(ZohRecursion, SamplesFollowTheDiscreteClosedLoop) {
  // At the sample instants a ZOH loop on a linear plant is exactly x_{j+1} = (Ad - Bd K) x_j.
  // RK4 over 50 steps of 1 ms of the (linear, held-input) plant errs by ~dt^4 ||A||^4 per step,
  // and the adaptive integrator's tolerances are 1e-8 relative: 1e-7 over 40 periods covers both
  // with room, while a control held one step off would be off by 1e-2.
  Linear s;
  const double T = 0.05;
  Eigen::MatrixXd Ad, Bd;
  s.Zoh(T, Ad, Bd);
  LinearPlant plant(s.A, s.B);
  LinearController c(s.K, CareSummary{});
  const SimulationResult r = Simulate(plant, c, s.x0, Sampled(T, 1e-3, false, GetParam()));
  ASSERT_EQ(r.status, RunStatus::kCompleted) << r.reason;
  ASSERT_EQ(r.trajectory.size(), 2001);
  EXPECT_EQ(r.control_updates, 40);
  Eigen::VectorXd x = s.x0;
  for (Eigen::Index j = 0; j <= 40; ++j) {
    const Eigen::Index k = 50 * j;
    EXPECT_LE((r.trajectory.x.col(k) - x).norm(), 1e-7) << "sample " << j;
    if (j < 40) {
      // The recorded input is held over the whole period.
      for (Eigen::Index i = k; i < k + 50; ++i)
        EXPECT_EQ(r.trajectory.u(0, i), r.trajectory.u(0, k));
      EXPECT_NEAR(r.trajectory.u(0, k), (-s.K * r.trajectory.x.col(k))(0), 1e-15);
    }
    x = (Ad - Bd * s.K) * x;
  }
}

TEST_P(ZohRecursion, ComputeDelayAppliesEachControlOnePeriodLate) {
  // With the delay: u = 0 over the first period, then u_j = -K x_{j-1}, so
  // x_{j+1} = Ad x_j - Bd K x_{j-1}. Same tolerance as above.
  Linear s;
  const double T = 0.05;
  Eigen::MatrixXd Ad, Bd;
  s.Zoh(T, Ad, Bd);
  LinearPlant plant(s.A, s.B);
  LinearController c(s.K, CareSummary{});
  const SimulationResult late = Simulate(plant, c, s.x0, Sampled(T, 1e-3, true, GetParam()));
  const SimulationResult now = Simulate(plant, c, s.x0, Sampled(T, 1e-3, false, GetParam()));
  ASSERT_EQ(late.status, RunStatus::kCompleted) << late.reason;
  for (Eigen::Index i = 0; i < 50; ++i) EXPECT_EQ(late.trajectory.u(0, i), 0.0);
  EXPECT_NE(now.trajectory.u(0, 0), 0.0);
  Eigen::VectorXd x = s.x0, prev = Eigen::VectorXd::Zero(2);
  for (Eigen::Index j = 0; j <= 40; ++j) {
    const Eigen::Index k = 50 * j;
    EXPECT_LE((late.trajectory.x.col(k) - x).norm(), 1e-7) << "sample " << j;
    if (j >= 1 && j < 40) {
      EXPECT_NEAR(late.trajectory.u(0, k), (-s.K * late.trajectory.x.col(k - 50))(0), 1e-15);
    }
    const Eigen::VectorXd next = Ad * x - Bd * s.K * prev;
    prev = x;
    x = next;
  }
  // The delay changes the run: well above the 1e-7 of the recursion.
  const Eigen::Index last = late.trajectory.size() - 1;
  EXPECT_GT((late.trajectory.x.col(50) - now.trajectory.x.col(50)).norm(), 1e-3);
  EXPECT_GT((late.trajectory.x.col(last) - now.trajectory.x.col(last)).norm(), 1e-6);
}

INSTANTIATE_TEST_SUITE_P(Integrators, ZohRecursion,
                         ::testing::Values(Integrator::kRk4, Integrator::kAdaptive),
                         [](const auto& info) { return std::string(ToString(info.param)); });

class SampledTwr : public ::testing::Test {
 protected:
  TwrModel model{Ev3Spec().Resolve()};
  TwrRunResult Run(ControllerKind kind, double pitch_deg, const SimulationOptions& sim) {
    ControllerDesign d = DesignTwrController(kind, model, TwrWeights{});
    EXPECT_TRUE(d.controller);
    TwrRunOptions o;
    o.pitch_deg = pitch_deg;
    o.sim = sim;
    return RunTwr(model, *d.controller, o);
  }
};

TEST_F(SampledTwr, APeriodOfOneStepIsTheUnsampledLoopBitForBit) {
  // Sampling every RK4 step is what the unsampled loop does: the same arithmetic, the same bits.
  SimulationOptions plain;
  plain.duration = 3.0;
  SimulationOptions every = plain;
  every.control_period = plain.dt;
  for (ControllerKind kind : {ControllerKind::kLoc, ControllerKind::kNfoc}) {
    const TwrRunResult a = Run(kind, 40.0, plain), b = Run(kind, 40.0, every);
    ASSERT_EQ(a.sim.trajectory.size(), b.sim.trajectory.size());
    EXPECT_TRUE(a.sim.trajectory.x == b.sim.trajectory.x) << ToString(kind);
    EXPECT_TRUE(a.sim.trajectory.u == b.sim.trajectory.u) << ToString(kind);
    EXPECT_EQ(a.sim.control_updates, b.sim.control_updates);
  }
}

// max over the run of |psi_sampled - psi_continuous| [deg], the sampled loop integrated
// adaptively under the held control so that only the sampling differs from the continuous loop.
double PitchDeviationDeg(const TwrModel& model, ControllerKind kind, double pitch_deg, double T) {
  ControllerDesign d = DesignTwrController(kind, model, TwrWeights{});
  TwrRunOptions o;
  o.pitch_deg = pitch_deg;
  o.sim.dt = std::min(T, 1e-3);
  o.sim.duration = 2.0;
  o.sim.integrator = Integrator::kAdaptive;
  const TwrRunResult continuous = RunTwr(model, *d.controller, o);
  o.sim.control_period = T;
  const TwrRunResult sampled = RunTwr(model, *d.controller, o);
  EXPECT_EQ(continuous.sim.status, RunStatus::kCompleted);
  EXPECT_EQ(sampled.sim.status, RunStatus::kCompleted);
  EXPECT_EQ(continuous.sim.trajectory.size(), sampled.sim.trajectory.size());
  return (sampled.sim.trajectory.x.row(2) - continuous.sim.trajectory.x.row(2))
             .cwiseAbs()
             .maxCoeff() *
         kRadToDeg;
}

TEST_F(SampledTwr, SampledLoopTendsToTheContinuousOneAsThePeriodShrinks) {
  // A ZOH of period T lags the continuous law by T/2 on average: the deviation is O(T). From
  // 40 deg it measured (LOC / NFOC) 0.47 / 0.54 deg at 4 ms, 0.126 / 0.135 deg at 1 ms and
  // 0.0128 / 0.0134 deg at 0.1 ms. The deviation is the hold's own effect, not rounding (the
  // adaptive tolerances are 1e-8 relative), so the bound of 0.025 deg at 0.1 ms, twice the
  // measurement, is for a changed model or weights rather than for noise; it is 20 times below
  // the 4 ms deviation, and the ratio test below fails a hold that does not tend to the
  // continuous law at first order.
  for (ControllerKind kind : {ControllerKind::kLoc, ControllerKind::kNfoc}) {
    const double e4 = PitchDeviationDeg(model, kind, 40.0, 4e-3);
    const double e1 = PitchDeviationDeg(model, kind, 40.0, 1e-3);
    const double e01 = PitchDeviationDeg(model, kind, 40.0, 1e-4);
    EXPECT_LT(e01, 0.025) << ToString(kind);
    // First order: a tenth of the period, about a tenth of the deviation (0.05 to 0.2).
    EXPECT_GT(e1 / e01, 5.0) << ToString(kind);
    EXPECT_LT(e1 / e01, 20.0) << ToString(kind);
    EXPECT_GT(e4, e1) << ToString(kind);
  }
}

TEST(SampledOptions, RejectBadPeriodsByField) {
  auto field = [](const SimulationOptions& o) {
    try {
      o.Validate();
    } catch (const InputError& e) {
      return std::string(e.field());
    }
    return std::string("valid");
  };
  SimulationOptions o;
  o.control_period = 0.004;
  EXPECT_EQ(field(o), "valid");
  o.dt = 1e-4;  // 0.004 / 1e-4 rounds to 40.000000000000007
  EXPECT_EQ(field(o), "valid");
  o.dt = 1e-3;
  o.control_period = -0.004;
  EXPECT_EQ(field(o), "control_period");
  o.control_period = std::nan("");
  EXPECT_EQ(field(o), "control_period");
  o.control_period = INFINITY;
  EXPECT_EQ(field(o), "control_period");
  o.control_period = 0.0045;  // 4.5 steps
  EXPECT_EQ(field(o), "control_period");
  o.control_period = 0.0005;  // half a step
  EXPECT_EQ(field(o), "control_period");
  o.control_period = 20.0;  // beyond the duration
  EXPECT_EQ(field(o), "control_period");
  o.control_period = 0.004;
  o.dt = 2e-3;  // a whole divisor, but too coarse for the plant between samples
  EXPECT_EQ(field(o), "dt");
  o = SimulationOptions{};
  o.compute_delay = true;  // a delay of what period?
  EXPECT_EQ(field(o), "compute_delay");
  // Without a period, dt above 1 ms stays allowed, as before.
  o = SimulationOptions{};
  o.dt = 2e-3;
  EXPECT_EQ(field(o), "valid");
}

}  // namespace
}  // namespace nfoc
