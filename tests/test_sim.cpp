// Closed-loop simulation: the integrators on a problem with a known answer, then the paper's
// Figure 11 and the 60 deg run of Section 4.2.
#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/Eigenvalues>
#include <unsupported/Eigen/MatrixFunctions>

#include "nfoc/control/lqr.hpp"
#include "nfoc/error.hpp"
#include "nfoc/model/linear_plant.hpp"
#include "nfoc/sim/simulate.hpp"
#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/run.hpp"

namespace nfoc {
namespace {

// LinearPlant: the closed loop under u = -Kx is exp((A - BK) t) x0.

TEST(LinearPlant, RejectsInconsistentMatrices) {
  EXPECT_THROW(LinearPlant(Eigen::MatrixXd::Zero(2, 3), Eigen::MatrixXd::Zero(2, 1)), InputError);
  EXPECT_THROW(LinearPlant(Eigen::MatrixXd::Zero(2, 2), Eigen::MatrixXd::Zero(3, 1)), InputError);
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2, 2);
  A(0, 1) = std::nan("");
  EXPECT_THROW(LinearPlant(A, Eigen::MatrixXd::Zero(2, 1)), InputError);
  const LinearPlant ok(Eigen::MatrixXd::Identity(2, 2), Eigen::MatrixXd::Ones(2, 1));
  EXPECT_EQ(ok.StateName(1), "x2");
}

// Fails after a given number of updates, to check that failures stop the run with a reason.
class FailingController final : public Controller {
 public:
  explicit FailingController(int ok_updates) : left_(ok_updates), K_(Eigen::MatrixXd::Zero(1, 2)) {
    summary_.status = CareStatus::kNotStabilisable;
    summary_.message = "provoked";
  }
  Eigen::Index state_dim() const override { return 2; }
  Eigen::Index input_dim() const override { return 1; }
  std::string name() const override { return "failing"; }
  bool Compute(const ConstVecRef&, VecRef u) override {
    u.setZero();
    return left_-- > 0;
  }
  const Eigen::MatrixXd& gain() const override { return K_; }
  const CareSummary& last_summary() const override { return summary_; }

 private:
  int left_;
  Eigen::MatrixXd K_;
  CareSummary summary_;
};

struct DoubleIntegrator {
  Eigen::MatrixXd A = (Eigen::MatrixXd(2, 2) << 0, 1, 0, 0).finished();
  Eigen::MatrixXd B = (Eigen::MatrixXd(2, 1) << 0, 1).finished();
  Eigen::MatrixXd K = (Eigen::MatrixXd(1, 2) << 1, std::sqrt(3.0)).finished();
  Eigen::Vector2d x0{1.0, 0.0};
  Eigen::Vector2d Exact(double t) const { return ((A - B * K) * t).exp() * x0; }
};

double Rk4Error(double dt, ControlHold hold = ControlHold::kControl) {
  DoubleIntegrator d;
  LinearPlant plant(d.A, d.B);
  LinearController c(d.K, CareSummary{});
  SimulationOptions o;
  o.dt = dt;
  o.duration = 2.0;
  o.hold = hold;
  const SimulationResult r = Simulate(plant, c, d.x0, o);
  EXPECT_EQ(r.status, RunStatus::kCompleted);
  EXPECT_EQ(r.control_updates, (hold == ControlHold::kStage ? 4 : 1) * std::lround(2.0 / dt));
  return (r.trajectory.x.col(r.trajectory.size() - 1) - d.Exact(2.0)).norm();
}

TEST(Rk4, HeldControlMakesTheClosedLoopFirstOrderInDt) {
  // Against the continuous loop exp((A - BK) t) x0, holding u = -Kx over each step (the
  // paper's procedure) costs O(dt), whatever RK4's own order: halving dt halves the error.
  const double e1 = Rk4Error(0.02), e2 = Rk4Error(0.01), e3 = Rk4Error(0.005);
  const double order1 = std::log2(e1 / e2), order2 = std::log2(e2 / e3);
  EXPECT_NEAR(order1, 1.0, 0.15);
  EXPECT_NEAR(order2, 1.0, 0.15);
}

TEST(Rk4, TheLawAtEveryStageMakesTheClosedLoopFourthOrderInDt) {
  // ControlHold::kStage: RK4 on x' = (A - BK) x itself, so RK4's own order, a ratio of 16 per
  // halving (4.01 and 4.006 here; 0.1 either way leaves room for the dt^5 term and rounding,
  // which is near 1e-13 of these 1e-9 to 1e-12 errors), and at the coarsest step already some
  // 3e-7 of the held control's error (asserted below 1e-5).
  const double e1 = Rk4Error(0.02, ControlHold::kStage), e2 = Rk4Error(0.01, ControlHold::kStage),
               e3 = Rk4Error(0.005, ControlHold::kStage);
  EXPECT_NEAR(std::log2(e1 / e2), 4.0, 0.1);
  EXPECT_NEAR(std::log2(e2 / e3), 4.0, 0.1);
  EXPECT_LT(e1, 1e-5 * Rk4Error(0.02));
}

TEST(Rk4, ExactForAnOpenLoopLinearSystemToFourthOrder) {
  // With K = 0 nothing is held, and RK4's own order shows: error ratio 16 per halving.
  DoubleIntegrator d;
  d.A << 0, 1, -4, -0.4;  // damped oscillator
  d.K.setZero();
  auto err = [&](double dt) {
    LinearPlant plant(d.A, d.B);
    LinearController c(d.K, CareSummary{});
    SimulationOptions o;
    o.dt = dt;
    o.duration = 3.0;
    const SimulationResult r = Simulate(plant, c, d.x0, o);
    return (r.trajectory.x.col(r.trajectory.size() - 1) - d.Exact(3.0)).norm();
  };
  const double order = std::log2(err(0.02) / err(0.01));
  EXPECT_NEAR(order, 4.0, 0.2);
}

TEST(Adaptive, ContinuousClosedLoopMatchesTheMatrixExponential) {
  // The adaptive integrator evaluates u = -Kx at every stage: it is the true continuous loop.
  DoubleIntegrator d;
  LinearPlant plant(d.A, d.B);
  LinearController c(d.K, CareSummary{});
  SimulationOptions o;
  o.dt = 0.01;
  o.duration = 2.0;
  o.integrator = Integrator::kAdaptive;
  const SimulationResult r = Simulate(plant, c, d.x0, o);
  ASSERT_EQ(r.status, RunStatus::kCompleted) << r.reason;
  ASSERT_EQ(r.trajectory.size(), 201);
  for (Eigen::Index k = 0; k < r.trajectory.size(); k += 20) {
    // Tolerances 1e-8 relative / 1e-10 absolute per step: 1e-7 over the run.
    EXPECT_LE((r.trajectory.x.col(k) - d.Exact(r.trajectory.t(k))).norm(), 1e-7);
  }
}

TEST(Simulate, ControllerFailureStopsTheRunWithItsCause) {
  // Five good updates. Held control: steps 0-4 run, the sixth update fails at t_5. The law at
  // every stage: the first step's four updates and the second step's first, then its second
  // stage fails, so the run stops at t_1, the state there kept and nothing after it.
  for (const auto& [hold, samples] :
       {std::pair{ControlHold::kControl, 6}, std::pair{ControlHold::kStage, 2}}) {
    DoubleIntegrator d;
    LinearPlant plant(d.A, d.B);
    FailingController c(5);
    SimulationOptions o;
    o.dt = 0.01;
    o.duration = 1.0;
    o.hold = hold;
    const SimulationResult r = Simulate(plant, c, d.x0, o);
    EXPECT_EQ(r.status, RunStatus::kControlFailed) << ToString(hold);
    EXPECT_NE(r.reason.find("provoked"), std::string::npos) << r.reason;
    EXPECT_EQ(r.trajectory.size(), samples) << ToString(hold);
    EXPECT_NEAR(r.stop_time, 0.01 * (samples - 1), 1e-12) << ToString(hold);
    EXPECT_TRUE(r.trajectory.x.allFinite()) << ToString(hold);
    EXPECT_EQ(r.control_updates, 5) << ToString(hold) << ": the updates that formed a control";
  }
}

TEST(Simulate, DivergenceStopsTheRun) {
  DoubleIntegrator d;
  d.A << 0, 1, 4, 0;  // unstable
  d.K.setZero();
  LinearPlant plant(d.A, d.B);
  LinearController c(d.K, CareSummary{});
  SimulationOptions o;
  o.divergence_bounds.push_back({0, 10.0, "x1 out"});
  const SimulationResult r = Simulate(plant, c, d.x0, o);
  EXPECT_EQ(r.status, RunStatus::kDiverged);
  EXPECT_EQ(r.reason, "x1 out");
  EXPECT_GT(std::abs(r.trajectory.x(0, r.trajectory.size() - 1)), 10.0);
  EXPECT_LT(r.stop_time, 2.0);  // cosh(2t) = 10 at t ~ 1.5
}

TEST(Simulate, RejectsBadOptionsByField) {
  DoubleIntegrator d;
  LinearPlant plant(d.A, d.B);
  LinearController c(d.K, CareSummary{});
  SimulationOptions o;
  o.dt = 0.0;
  try {
    Simulate(plant, c, d.x0, o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "dt");
  }
  o.dt = -1e-3;
  EXPECT_THROW(Simulate(plant, c, d.x0, o), InputError);
  o = SimulationOptions{};
  o.duration = std::nan("");
  EXPECT_THROW(Simulate(plant, c, d.x0, o), InputError);
  for (ControlHold hold : {ControlHold::kExtendedRate, ControlHold::kStage}) {
    o = SimulationOptions{};
    o.hold = hold;
    o.integrator = Integrator::kAdaptive;  // it evaluates the law at every stage already
    std::string why;
    EXPECT_FALSE(o.IsValid(&why));
    EXPECT_EQ(why.rfind(std::string("hold: ") + ToString(hold) + " needs the rk4", 0), 0u) << why;
  }
  EXPECT_EQ(ParseControlHold("stage"), ControlHold::kStage);
  EXPECT_THROW(ParseControlHold("stages"), InputError);
}

class TwrRuns : public ::testing::Test {
 protected:
  TwrModel model{Ev3Spec().Resolve()};
  TwrRunResult Run(ControllerKind kind, double pitch_deg, double dt = 1e-3, double ref = 0.0) {
    ControllerDesign d = DesignTwrController(kind, model, TwrWeights{});
    EXPECT_TRUE(d.controller);
    TwrRunOptions o;
    o.pitch_deg = pitch_deg;
    o.reference_deg = ref;
    o.sim.dt = dt;
    return RunTwr(model, *d.controller, o);
  }
};

TEST_F(TwrRuns, Figure11LocAndNfocNearlyIdenticalFrom5Deg) {
  const TwrRunResult loc = Run(ControllerKind::kLoc, 5.0);
  const TwrRunResult nfoc = Run(ControllerKind::kNfoc, 5.0);
  ASSERT_TRUE(loc.stable) << loc.verdict;
  ASSERT_TRUE(nfoc.stable) << nfoc.verdict;
  // "Nearly identical": the pitch histories differ by under 1 % of the initial 5 deg and the
  // voltages by under 1 % of their peak.
  const double dpsi =
      (loc.sim.trajectory.x.row(2) - nfoc.sim.trajectory.x.row(2)).cwiseAbs().maxCoeff();
  EXPECT_LT(dpsi * kRadToDeg, 0.05);
  const double du = (loc.sim.trajectory.u - nfoc.sim.trajectory.u).cwiseAbs().maxCoeff();
  EXPECT_LT(du, 0.01 * loc.metrics.peak_voltage_V);
}

TEST_F(TwrRuns, Nfoc60DegMatchesThePaperPeaks) {
  // Section 4.2: from 60 deg NFOC peaks at ~110 V and ~1500 deg/s. At dt = 1 ms (RK4, control
  // held per step) we accept +-15 %: the paper gives "~" values and no step.
  const TwrRunResult r = Run(ControllerKind::kNfoc, 60.0);
  ASSERT_TRUE(r.stable) << r.verdict;
  EXPECT_GT(r.metrics.peak_voltage_V, 110 * 0.85);
  EXPECT_LT(r.metrics.peak_voltage_V, 110 * 1.15);
  EXPECT_GT(r.metrics.peak_pitch_rate_deg_s, 1500 * 0.85);
  EXPECT_LT(r.metrics.peak_pitch_rate_deg_s, 1500 * 1.15);
  ASSERT_TRUE(r.metrics.settling_time_s.has_value());
  EXPECT_LT(*r.metrics.settling_time_s, 10.0);
}

TEST_F(TwrRuns, LocFailsFarOutsideItsRange) {
  const TwrRunResult r = Run(ControllerKind::kLoc, 80.0);
  EXPECT_FALSE(r.stable);
  EXPECT_EQ(r.sim.status, RunStatus::kDiverged);
  EXPECT_NE(r.verdict.find("psi"), std::string::npos) << r.verdict;
}

TEST_F(TwrRuns, Figure3TracksOneWheelTurn) {
  // Figure 3: x1 follows r = 2 pi, settling in ~8 s. Ours must end within 2 % of r.
  const TwrRunResult r = Run(ControllerKind::kNfoc, 0.0, 1e-3, 360.0);
  ASSERT_TRUE(r.stable) << r.verdict;
  EXPECT_NEAR(r.metrics.final_state(0), 2 * M_PI, 0.02 * 2 * M_PI);
  ASSERT_TRUE(r.metrics.theta_settling_time_s.has_value());
  EXPECT_LT(*r.metrics.theta_settling_time_s, 10.0);
}

TEST_F(TwrRuns, AdaptiveAndRk4AgreeOnASmoothRun) {
  // From 30 deg the loop is smooth: the held-control RK4 at 1 ms and the continuous loop
  // differ by O(dt) in pitch, well under 0.5 deg at every sample.
  ControllerDesign d = DesignTwrController(ControllerKind::kNfoc, model, TwrWeights{});
  TwrRunOptions o;
  o.pitch_deg = 30.0;
  o.sim.duration = 3.0;
  const TwrRunResult rk4 = RunTwr(model, *d.controller, o);
  o.sim.integrator = Integrator::kAdaptive;
  const TwrRunResult ad = RunTwr(model, *d.controller, o);
  ASSERT_EQ(rk4.sim.trajectory.size(), ad.sim.trajectory.size());
  const double diff =
      (rk4.sim.trajectory.x.row(2) - ad.sim.trajectory.x.row(2)).cwiseAbs().maxCoeff();
  EXPECT_LT(diff * kRadToDeg, 0.5);
  EXPECT_GT(diff, 0.0);  // they are different schemes
}

// Record::kSummary keeps no trajectory but must give a RunTwr the same metrics and verdict, to
// the bit, as the trajectory does: sweeps run on the summary, `nfoc simulate --csv` on the
// trajectory, and a sweep's cell must mean what a single run says.
void ExpectSameRun(const TwrRunResult& full, const TwrRunResult& light) {
  EXPECT_EQ(light.sim.trajectory.size(), 0);
  EXPECT_EQ(light.sim.summary.samples, full.sim.trajectory.size());
  EXPECT_EQ(light.sim.status, full.sim.status);
  EXPECT_EQ(light.sim.reason, full.sim.reason);
  EXPECT_EQ(light.sim.stop_time, full.sim.stop_time);
  EXPECT_EQ(light.sim.control_updates, full.sim.control_updates);
  EXPECT_EQ(light.stable, full.stable);
  EXPECT_EQ(light.verdict, full.verdict);
  const TwrMetrics &a = full.metrics, &b = light.metrics;
  EXPECT_EQ(b.peak_voltage_V, a.peak_voltage_V);
  EXPECT_EQ(b.peak_pitch_rate_deg_s, a.peak_pitch_rate_deg_s);
  EXPECT_EQ(b.peak_pitch_deg, a.peak_pitch_deg);
  EXPECT_EQ(b.pitch_settling_time_s, a.pitch_settling_time_s);
  EXPECT_EQ(b.theta_settling_time_s, a.theta_settling_time_s);
  EXPECT_EQ(b.settling_time_s, a.settling_time_s);
  ASSERT_EQ(b.final_state.size(), a.final_state.size());
  for (Eigen::Index i = 0; i < a.final_state.size(); ++i)
    EXPECT_EQ(b.final_state(i), a.final_state(i)) << i;
  // The last sample, and the basin's "last time |psi| >= 1 deg", from the trajectory.
  const Trajectory& tr = full.sim.trajectory;
  const Eigen::Index last = tr.size() - 1;
  for (Eigen::Index i = 0; i < tr.u.rows(); ++i)
    EXPECT_EQ(light.sim.summary.last_u(i), tr.u(i, last));
  for (Eigen::Index i = 0; i < tr.v.rows(); ++i)
    EXPECT_EQ(light.sim.summary.last_v(i), tr.v(i, last));
  Eigen::Index above = -1;
  for (Eigen::Index k = last; k >= 0 && above < 0; --k)
    if (std::abs(tr.x(2, k)) >= StabilityCriterion{}.final_pitch_deg * kDegToRad) above = k;
  ASSERT_EQ(light.sim.summary.rows.size(), 2u);
  EXPECT_EQ(light.sim.summary.rows[1].last_at_or_above, above);
}

TEST_F(TwrRuns, SummaryRecordGivesTheTrajectorysMetricsExactly) {
  struct Case {
    ControllerKind kind;
    double pitch_deg, dt, duration;
    Integrator integrator;
  };
  const Case cases[] = {
      {ControllerKind::kLoc, 60.0, 1e-4, 10.0, Integrator::kRk4},   // `nfoc simulate` target
      {ControllerKind::kNfoc, 60.0, 1e-3, 10.0, Integrator::kRk4},  // the paper's run
      {ControllerKind::kLoc, 80.0, 1e-3, 10.0, Integrator::kRk4},   // diverges at 0.07 s
      {ControllerKind::kNfoc, 100.0, 1e-3, 10.0, Integrator::kRk4},
      {ControllerKind::kLoc, 30.0, 1e-3, 0.02, Integrator::kRk4},  // 21 samples: the head
      {ControllerKind::kNfoc, 30.0, 1e-3, 1.0, Integrator::kAdaptive},
  };
  bool diverged = false;
  for (const Case& c : cases) {
    SCOPED_TRACE(::testing::Message()
                 << (c.kind == ControllerKind::kLoc ? "loc " : "nfoc ") << c.pitch_deg
                 << " deg, dt " << c.dt << ", " << ToString(c.integrator));
    ControllerDesign d = DesignTwrController(c.kind, model, TwrWeights{});
    ASSERT_TRUE(d.controller);
    TwrRunOptions o;
    o.pitch_deg = c.pitch_deg;
    o.sim.dt = c.dt;
    o.sim.duration = c.duration;
    o.sim.integrator = c.integrator;
    const TwrRunResult full = RunTwr(model, *d.controller, o);
    o.sim.record = Record::kSummary;
    const TwrRunResult light = RunTwr(model, *d.controller, o);
    ExpectSameRun(full, light);
    diverged |= full.sim.status == RunStatus::kDiverged;
  }
  EXPECT_TRUE(diverged) << "the cases must include a diverging run";
}

TEST(Simulate, SummaryOptionsAreValidated) {
  DoubleIntegrator d;
  LinearPlant plant(d.A, d.B);
  LinearController c(d.K, CareSummary{});
  SimulationOptions o;
  o.record = Record::kSummary;
  o.summary_rows = {0, 2};  // the plant has two states
  EXPECT_THROW(Simulate(plant, c, d.x0, o), InputError);
  o.summary_rows = {0};
  o.summary_thresholds = {1.0, 2.0};
  EXPECT_THROW(Simulate(plant, c, d.x0, o), InputError);
  o.summary_thresholds = {};
  o.settling_band_fraction = 0.0;
  EXPECT_THROW(Simulate(plant, c, d.x0, o), InputError);
  o.settling_band_fraction = 1.5;
  EXPECT_THROW(Simulate(plant, c, d.x0, o), InputError);
}

TEST(Simulate, DivergenceBoundsAreValidated) {
  DoubleIntegrator d;
  LinearPlant plant(d.A, d.B);
  LinearController c(d.K, CareSummary{});
  SimulationOptions o;
  o.duration = 0.01;
  o.divergence_bounds = {{.index = 2, .limit = 1.0, .label = ""}};  // two states: 0 and 1
  EXPECT_THROW(Simulate(plant, c, d.x0, o), InputError);
  o.divergence_bounds = {{.index = -1, .limit = 1.0, .label = ""}};
  EXPECT_THROW(Simulate(plant, c, d.x0, o), InputError);
  o.divergence_bounds = {{.index = 1, .limit = std::nan(""), .label = ""}};
  EXPECT_THROW(Simulate(plant, c, d.x0, o), InputError);
  o.divergence_bounds = {{.index = 1, .limit = 1e9, .label = ""}};  // in range: the run goes on
  EXPECT_EQ(Simulate(plant, c, d.x0, o).status, RunStatus::kCompleted);
}

TEST(Simulate, SummaryOfAFailedRunIsItsTrajectorysPeaksAndLastSample) {
  DoubleIntegrator d;
  LinearPlant plant(d.A, d.B);
  SimulationOptions o;
  o.dt = 0.01;
  o.duration = 1.0;
  FailingController c1(5);
  const SimulationResult full = Simulate(plant, c1, d.x0, o);
  o.record = Record::kSummary;
  o.summary_rows = {1};
  o.summary_thresholds = {0.0};
  FailingController c2(5);
  const SimulationResult light = Simulate(plant, c2, d.x0, o);
  EXPECT_EQ(light.status, RunStatus::kControlFailed);
  EXPECT_EQ(light.stop_time, full.stop_time);
  const Trajectory& tr = full.trajectory;
  const SimulationSummary& s = light.summary;
  ASSERT_EQ(s.samples, tr.size());
  for (Eigen::Index i = 0; i < 2; ++i)
    EXPECT_EQ(s.peak_abs_x(i), tr.x.row(i).cwiseAbs().maxCoeff()) << i;
  EXPECT_EQ(s.peak_abs_v, tr.v.cwiseAbs().maxCoeff());
  EXPECT_EQ(s.last_x, tr.x.col(tr.size() - 1));
  EXPECT_EQ(s.last_u(0), 0.0);  // the failed step's control was never applied
  EXPECT_EQ(s.rows[0].head, tr.x.row(1).transpose());
  EXPECT_EQ(s.rows[0].last_at_or_above, tr.size() - 1);
}

}  // namespace
}  // namespace nfoc
