// Tests of NfocController's warm-started gain update (WarmStartOptions; for n <= 8 the
// fixed-size FixedCareSolver) against the reference path (the Hamiltonian Schur SolveCare on
// every update).
//
// Tolerances: the warm path takes at least one correction step and stops at a relative CARE
// residual of 1e-12; the reference reaches a few eps. Their P agree to the forward error,
// cond(CARE) * residual, and the tests ask for 1e-10 relative (Frobenius) for every update that
// did not fall back (issue 4's bound). A fallback is the reference solve, so its P is the
// reference P exactly; the number of fallbacks is bounded (a heuristic's count, not a contract).
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"
#include "nfoc/model/linear_plant.hpp"
#include "nfoc/riccati/care_fixed.hpp"
#include "nfoc/sim/simulate.hpp"
#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/model.hpp"
#include "nfoc/twr/parameters.hpp"
#include "nfoc/twr/run.hpp"
#include "nfoc/twr/scenario.hpp"

#include "alloc_counter.hpp"

namespace nfoc {
namespace {

constexpr double kPTolerance = 1e-10;  // relative Frobenius, warm P vs reference P
// Fallbacks are a heuristic's outcome (the predictor, the chord steps, the certificate's
// margins), so the tests bound them rather than pin the counts a build happened to give. The
// seeded pairs are far apart (up to 10 deg of pitch in one 1 ms step at 10000 deg/s, and an
// arbitrary jump between pairs), so most fall back: 280 of 400 seen; the bound asks that the warm
// path still take at least a fifth of them. Along real runs only the first update (from the
// x = 0 design's P) was seen to fall back: at most 1 % of the updates, plus that one, may. The run
// from 87.2 deg at dt = 1 ms diverges after 159 samples, where 59 fell back: at most half may.
constexpr long kSeededMaxFallbacks = 320;
constexpr double kRunMaxFallbackShare = 0.01;
constexpr double kRun87Dt3MaxFallbackShare = 0.5;

NfocController& AsNfoc(ControllerDesign& d) {
  auto* c = dynamic_cast<NfocController*>(d.controller.get());
  if (c == nullptr) throw std::runtime_error("not an NFOC controller");
  return *c;
}

double RelativeDifference(const Eigen::MatrixXd& P, const Eigen::MatrixXd& Pref) {
  return (P - Pref).norm() / Pref.norm();
}

struct Comparison {
  long updates = 0;
  long warm = 0;
  long fallbacks = 0;
  double worst = 0.0;  // largest relative P difference over the warm solves
};

// Feeds @p states in order to a warm-start controller and a reference one; compares P each time.
Comparison CompareAlong(const TwrModel& model, const std::vector<Eigen::VectorXd>& states) {
  ControllerDesign fast = DesignTwrController(ControllerKind::kNfoc, model, TwrWeights{});
  ControllerDesign ref = DesignTwrController(ControllerKind::kNfoc, model, TwrWeights{});
  NfocController& f = AsNfoc(fast);
  NfocController& r = AsNfoc(ref);
  f.set_warm_start(WarmStartOptions{});
  r.set_warm_start(WarmStartOptions{.enabled = false});
  Comparison c;
  for (const Eigen::VectorXd& x : states) {
    const long warm_before = f.stats().warm_solves;
    const bool fast_ok = f.UpdateGain(x).IsUsable();
    const bool ref_ok = r.UpdateGain(x).IsUsable();
    EXPECT_EQ(fast_ok, ref_ok) << "at x = " << x.transpose();
    if (!ref_ok) continue;
    ++c.updates;
    const double d = RelativeDifference(f.riccati_solution(), r.riccati_solution());
    if (f.stats().warm_solves > warm_before) {
      c.worst = std::max(c.worst, d);
      EXPECT_LE(d, kPTolerance) << "warm P at x = " << x.transpose();
    } else {
      EXPECT_EQ(d, 0.0) << "a fallback is the reference solve";
    }
  }
  c.warm = f.stats().warm_solves;
  c.fallbacks = f.stats().warm_fallbacks;
  EXPECT_EQ(r.stats().warm_solves + r.stats().warm_fallbacks, 0);
  return c;
}

TEST(FastCare, DefaultIsOnAndOptionsAreValidated) {
  const TwrModel model(Ev3Spec().Resolve());
  NfocController c(model, TwrWeights{}.Q.asDiagonal(), TwrWeights{}.R.asDiagonal());
  EXPECT_TRUE(c.warm_start().enabled);
  EXPECT_THROW(c.set_warm_start(WarmStartOptions{.residual_tolerance = 0.0}), InputError);
  EXPECT_THROW(c.set_warm_start(WarmStartOptions{.max_iterations = 0}), InputError);
}

// Random states over the hard corner of the state space: pitch up to 89 deg, pitch rates up to
// 10000 deg/s. Each is preceded by a state one 1 ms RK step-sized move away, so the warm start is
// realistic; the first update of each pair is the reference solve or a warm solve from the pair
// before (a far jump), and both are checked.
TEST(FastCare, SeededHardStatesMatchReference) {
  const TwrModel model(Ev3Spec().Resolve());
  std::mt19937_64 rng(20261214);
  std::uniform_real_distribution<double> pitch(-89.0, 89.0), rate(-10000.0, 10000.0),
      small(-1.0, 1.0);
  std::vector<Eigen::VectorXd> states;
  for (int k = 0; k < 200; ++k) {
    Eigen::VectorXd x(5);
    x << small(rng), 10 * small(rng), pitch(rng) * kDegToRad, rate(rng) * kDegToRad, small(rng);
    Eigen::VectorXd next = x;
    next(2) += 1e-3 * x(3);  // one 1 ms step of the pitch at that rate
    next(3) += 1e-3 * 100 * small(rng);
    states.push_back(x);
    states.push_back(next);
  }
  const Comparison c = CompareAlong(model, states);
  EXPECT_EQ(c.updates, 400);
  EXPECT_EQ(c.warm + c.fallbacks, 400);
  std::printf("seeded: %ld warm, %ld fallbacks, worst relative P difference %.3e\n", c.warm,
              c.fallbacks, c.worst);
  EXPECT_LE(c.fallbacks, kSeededMaxFallbacks);
}

// States along real reference NFOC runs: the workload the warm path is for.
void CheckAlongRun(double pitch_deg, double dt, double duration, double max_fallback_share) {
  const TwrModel model(Ev3Spec().Resolve());
  ControllerDesign ref = DesignTwrController(ControllerKind::kNfoc, model, TwrWeights{});
  AsNfoc(ref).set_warm_start(WarmStartOptions{.enabled = false});
  TwrRunOptions o;
  o.pitch_deg = pitch_deg;
  o.sim.dt = dt;
  o.sim.duration = duration;
  const TwrRunResult run = RunTwr(model, *ref.controller, o);
  const Eigen::MatrixXd& X = run.sim.trajectory.x;
  ASSERT_GT(X.cols(), 10);
  std::vector<Eigen::VectorXd> states;
  for (Eigen::Index k = 0; k < X.cols(); ++k) states.push_back(X.col(k));
  const Comparison c = CompareAlong(model, states);
  std::printf(
      "run from %.1f deg, dt %.0e, %.1f s: %ld updates, %ld warm, %ld fallbacks, worst "
      "relative P difference %.3e\n",
      pitch_deg, dt, duration, c.updates, c.warm, c.fallbacks, c.worst);
  EXPECT_LE(c.fallbacks, 1 + static_cast<long>(max_fallback_share * c.updates));
}

TEST(FastCare, AlongRunFrom60DegDt1ms) {
  CheckAlongRun(60.0, 1e-3, 10.0, kRunMaxFallbackShare);
}
TEST(FastCare, AlongRunFrom60DegDt01ms) {
  CheckAlongRun(60.0, 1e-4, 2.0, kRunMaxFallbackShare);
}
TEST(FastCare, AlongRunFrom87Deg2Dt1ms) {
  CheckAlongRun(87.2, 1e-3, 10.0, kRun87Dt3MaxFallbackShare);
}
TEST(FastCare, AlongRunFrom87Deg2Dt01ms) {
  CheckAlongRun(87.2, 1e-4, 2.0, kRunMaxFallbackShare);
}

// The closed loop with the fast path is the reference closed loop: pitch within 1e-9 rad at
// every sample of a 10 s run from 60 deg (the P difference of 1e-10 moves u by about that much,
// and the loop is stable, so it does not grow).
TEST(FastCare, ClosedLoopRunMatchesReference) {
  const TwrModel model(Ev3Spec().Resolve());
  ControllerDesign fast = DesignTwrController(ControllerKind::kNfoc, model, TwrWeights{});
  ControllerDesign ref = DesignTwrController(ControllerKind::kNfoc, model, TwrWeights{});
  AsNfoc(ref).set_warm_start(WarmStartOptions{.enabled = false});
  TwrRunOptions o;
  o.pitch_deg = 60.0;
  o.sim.dt = 1e-3;
  const TwrRunResult a = RunTwr(model, *fast.controller, o);
  const TwrRunResult b = RunTwr(model, *ref.controller, o);
  ASSERT_TRUE(b.stable) << b.verdict;
  EXPECT_EQ(a.stable, b.stable);
  ASSERT_EQ(a.sim.trajectory.x.cols(), b.sim.trajectory.x.cols());
  const double worst =
      (a.sim.trajectory.x.row(2) - b.sim.trajectory.x.row(2)).cwiseAbs().maxCoeff();
  EXPECT_LE(worst, 1e-9) << "largest pitch difference [rad]";
  std::printf("closed loop: largest pitch difference %.3e rad; %ld warm, %ld fallbacks\n", worst,
              AsNfoc(fast).stats().warm_solves, AsNfoc(fast).stats().warm_fallbacks);
  EXPECT_GT(AsNfoc(fast).stats().warm_solves, 9000);
}

// The multiprecision path sits behind the reference solve and still works with the warm
// path in front: a controller with both set solves the same run as one with neither.
TEST(FastCare, MultiprecisionPathStillComposes) {
  const TwrModel model(Ev3Spec().Resolve());
  NfocController c(model, TwrWeights{}.Q.asDiagonal(), TwrWeights{}.R.asDiagonal());
  c.set_precision(PrecisionOptions{});
  Eigen::VectorXd x(5), u(2);
  x << 0, 0, 60 * kDegToRad, 0, 0;
  for (int k = 0; k < 20; ++k) {
    x(2) -= 1e-3;
    ASSERT_TRUE(c.Compute(x, u));
  }
  // 19 of the 20 were warm (all but the first, cold, one); the bound asks for most of them.
  EXPECT_GE(c.stats().warm_solves, 15);
}

// Two 48 V saturation-augmented experiments (Section 4.3): the first on the default warm path,
// the second pinned to the reference path.
struct SaturatedPair {
  std::unique_ptr<TwrExperiment> fast, ref;
};
SaturatedPair BuildSaturatedPair() {
  TwrScenario s;
  s.saturation_V = kMaxonEc60Volts;
  CareSummary why;
  SaturatedPair p{TwrExperiment::Build(s, &why), TwrExperiment::Build(s, &why)};
  if (!p.fast || !p.ref) throw std::runtime_error(why.BriefReport());
  dynamic_cast<NfocController&>(p.ref->controller())
      .set_warm_start(WarmStartOptions{.enabled = false});
  return p;
}

// The saturation-augmented 6-state model at 48 V (Section 4.3), where the CARE is badly
// conditioned: x6 far past lambda makes B d phi(x6)/x6 tiny while Q_c's q66 = 2 phi^2 R11 stays.
// Pairs of nearby states with x6 up to 1e4 lambda, compared with the reference path.
TEST(FastCare, SaturatedStatesMatchReference) {
  const SaturatedPair pair = BuildSaturatedPair();
  auto& f = dynamic_cast<NfocController&>(pair.fast->controller());
  auto& r = dynamic_cast<NfocController&>(pair.ref->controller());
  std::mt19937_64 rng(4816);
  std::uniform_real_distribution<double> pitch(-80.0, 80.0), rate(-3000.0, 3000.0),
      small(-1.0, 1.0), decades(-1.0, 4.0);
  long checked = 0, warm_checked = 0;
  double worst = 0.0;
  for (int k = 0; k < 150; ++k) {
    Eigen::VectorXd x(6);
    const double x6 = (small(rng) < 0 ? -1 : 1) * kMaxonEc60Volts * std::pow(10.0, decades(rng));
    x << small(rng), 10 * small(rng), pitch(rng) * kDegToRad, rate(rng) * kDegToRad, small(rng), x6;
    for (int step = 0; step < 3; ++step) {  // three nearby updates: 1 ms moves of pitch and x6
      x(2) += 1e-3 * x(3);
      x(5) *= 1.0 + 1e-3 * small(rng);
      const long warm_before = f.stats().warm_solves;
      const bool fast_ok = f.UpdateGain(x).IsUsable();
      const bool ref_ok = r.UpdateGain(x).IsUsable();
      ASSERT_EQ(fast_ok, ref_ok) << "at x = " << x.transpose();
      if (!ref_ok) continue;
      ++checked;
      const double d = RelativeDifference(f.riccati_solution(), r.riccati_solution());
      if (f.stats().warm_solves > warm_before) {
        ++warm_checked;
        worst = std::max(worst, d);
        EXPECT_LE(d, kPTolerance) << "warm P at x = " << x.transpose();
      } else {
        EXPECT_EQ(d, 0.0) << "a fallback is the reference solve";
      }
    }
  }
  std::printf("saturated: %ld updates, %ld warm, %ld fallbacks, worst relative P difference %.3e\n",
              checked, warm_checked, f.stats().warm_fallbacks, worst);
  EXPECT_GT(checked, 400);
  EXPECT_GT(warm_checked, 100) << "the warm path should handle most nearby saturated updates";
}

// A saturated closed-loop run (48 V, from 20 deg, dt = 1 ms): the same as the reference run, and
// the fast path carries it.
TEST(FastCare, SaturatedRunMatchesReference) {
  const SaturatedPair pair = BuildSaturatedPair();
  const auto& fast = pair.fast;
  const auto& ref = pair.ref;
  TwrRunOptions o;
  o.pitch_deg = 20.0;
  o.sim.dt = 1e-3;
  const TwrRunResult a = fast->Run(o);
  const TwrRunResult b = ref->Run(o);
  ASSERT_TRUE(b.stable) << b.verdict;
  EXPECT_EQ(a.stable, b.stable);
  ASSERT_EQ(a.sim.trajectory.x.cols(), b.sim.trajectory.x.cols());
  const double worst =
      (a.sim.trajectory.x.row(2) - b.sim.trajectory.x.row(2)).cwiseAbs().maxCoeff();
  EXPECT_LE(worst, 1e-9) << "largest pitch difference [rad]";
  const auto& f = dynamic_cast<const NfocController&>(fast->controller());
  std::printf("saturated run: largest pitch difference %.3e rad; %ld warm, %ld fallbacks\n", worst,
              f.stats().warm_solves, f.stats().warm_fallbacks);
  EXPECT_GT(f.stats().warm_solves, 9000);
}

// FixedCareSolver directly, on the scalar CARE 2aP - gP^2 + q = 0 with a = g = q = 1: roots
// 1 + sqrt(2) (stabilising, a - gP = -sqrt(2)) and 1 - sqrt(2) (anti-stabilising). Newton from
// near either root converges to it; only the stabilising one may pass the certificate.
TEST(FixedCareSolver, CertificateRejectsTheAntiStabilisingRoot) {
  using Solver = FixedCareSolver<1>;
  const Solver::Matrix one = Solver::Matrix::Constant(1.0);
  const Solver::Factor F = Solver::Factor::Constant(1, 1, 1.0);  // G = F F' = 1
  FixedCareSummary s;
  Solver solver;
  Solver::Matrix P = Solver::Matrix::Constant(2.0);
  ASSERT_EQ(solver.Solve(one, F, one, P, FixedCareOptions{}, s), FixedCareStop::kConverged)
      << ToString(s.stop);
  EXPECT_NEAR(P(0, 0), 1.0 + std::sqrt(2.0), 1e-13);  // residual 1e-12 on a well-scaled root
  EXPECT_LE(s.relative_residual, 1e-12);
  EXPECT_GE(s.steps, 1);

  Solver fresh;
  P(0, 0) = -0.5;
  EXPECT_EQ(fresh.Solve(one, F, one, P, FixedCareOptions{}, s), FixedCareStop::kNotCertified);
  // It did converge, to the wrong root (P, refused, is left as it was).
  EXPECT_LE(s.relative_residual, 1e-12);
  EXPECT_EQ(P(0, 0), -0.5);

  P(0, 0) = std::nan("");
  EXPECT_EQ(fresh.Solve(one, F, one, P, FixedCareOptions{}, s), FixedCareStop::kNotFinite);

  // From its own solution a solve needs no step: the residual and the correction it would take
  // (P's first-order error) both pass. With a correction tolerance below rounding it must keep
  // stepping and give up, so the correction test is really applied.
  Solver::Matrix again = P;
  again(0, 0) = 1.0 + std::sqrt(2.0);
  ASSERT_EQ(solver.Solve(one, F, one, again, FixedCareOptions{}, s), FixedCareStop::kConverged);
  ASSERT_EQ(solver.Solve(one, F, one, again, FixedCareOptions{}, s), FixedCareStop::kConverged);
  EXPECT_EQ(s.steps, 0);
  Solver strict;
  again(0, 0) = 2.0;
  EXPECT_EQ(strict.Solve(one, F, one, again, FixedCareOptions{.correction_tolerance = 1e-30}, s),
            FixedCareStop::kNoConvergence);
  EXPECT_EQ(s.steps, FixedCareOptions{}.max_steps);

  // The solver that certified 1 + sqrt(2) keeps that P > 0 proof for nearby P (a Weyl radius of
  // at most half its lambda_min); the wrong root is far outside it and must still be refused.
  P(0, 0) = 1.0 + std::sqrt(2.0) + 1e-3;
  ASSERT_EQ(solver.Solve(one, F, one, P, FixedCareOptions{}, s), FixedCareStop::kConverged);
  solver.Reset();
  P(0, 0) = -0.5;
  EXPECT_EQ(solver.Solve(one, F, one, P, FixedCareOptions{}, s), FixedCareStop::kNotCertified);
}

// fuzz_care_solver found the warm path reporting success with K = NaN: R = 5e-324 has
// R^-1 = inf, and with B = 0 K = R^-1 B'P was inf * 0, though P is finite. K is now formed as
// L^-T (PF)' with R = L L' (L^-T = 4.5e161, finite), which gives the exact K = 0; a K that is
// still not finite falls back. Either way each update must end with the reference's answer.
TEST(FastCare, WarmUpdateWithTinyRAndZeroBGivesTheExactGain) {
  Eigen::MatrixXd A(1, 1), B = Eigen::MatrixXd::Zero(1, 1), Q(1, 1), R(1, 1);
  A << -7;
  Q << 9.9987792947649e-249;
  R << 4.94065645841247e-324;
  const LinearPlant plant(A, B);
  NfocController c(plant, Q, R);
  for (int k = 0; k < 3; ++k) {
    const CareSummary& s = c.UpdateGain(Eigen::VectorXd::Zero(1));
    ASSERT_TRUE(s.IsUsable()) << s.BriefReport();
    // B = 0: K = R^-1 B'P is exactly 0, and A'P + PA + Q = 0 gives P = Q / 14 (to rounding).
    EXPECT_EQ(c.gain()(0, 0), 0.0) << "update " << k << ": " << s.BriefReport();
    EXPECT_NEAR(c.riccati_solution()(0, 0) / (Q(0, 0) / 14.0), 1.0, 1e-14);
  }
  // Both later updates were warm; at least one must be for the warm path to be tested here.
  EXPECT_GE(c.stats().warm_solves, 1) << "after the first (reference) update the warm path serves";
}

// fuzz_care_solver found the old extended-precision fallback reporting success with the failed
// solve's eigenvalues (spectral abscissa 0). A multiprecision success reports no eigenvalues
// (NaN: its closed loop is certified by a Lyapunov function instead), and its gain must stabilise.
TEST(FastCare, MultiprecisionSuccessClaimsNoEigenvalues) {
  Eigen::MatrixXd A(2, 2), B(2, 1), Q = Eigen::MatrixXd::Zero(2, 2), R(1, 1);
  A << 0, 0, -1, -9.9997;
  B << 6, 0;
  Q(0, 0) = 25;
  Q(1, 1) = 5e-259;
  R(0, 0) = 2.9e-244;
  const LinearPlant plant(A, B);
  NfocController c(plant, Q, R);
  const CareSummary& s = c.UpdateGain(Eigen::VectorXd::Zero(2));
  if (!s.IsUsable()) {
    EXPECT_FALSE(s.message.empty());
    return;
  }
  std::printf("%s\n", s.BriefReport().c_str());
  if (s.origin == CareOrigin::kMultiprecision) {
    EXPECT_TRUE(std::isnan(s.spectral_abscissa)) << s.BriefReport();
    EXPECT_GT(s.precision_bits, 53);
  } else {
    ASSERT_TRUE(s.closed_loop_eigenvalues.allFinite()) << s.BriefReport();
    EXPECT_LT(s.spectral_abscissa, 0.0) << s.BriefReport();
  }
}

TEST(FastCare, NoAllocationInRepeatedWarmUpdates) {
  if (!kAllocationCounterWorks)
    GTEST_SKIP() << "malloc interposition is off under AddressSanitizer";
  ASSERT_TRUE(CounterSeesAnOrdinaryAllocation()) << "the malloc interposition does not work";

  const TwrModel model(Ev3Spec().Resolve());
  NfocController c(model, TwrWeights{}.Q.asDiagonal(), TwrWeights{}.R.asDiagonal());
  // A sequence of nearby states, built before counting.
  constexpr int kUpdates = 500;
  std::vector<Eigen::VectorXd> xs(kUpdates, Eigen::VectorXd(5));
  for (int k = 0; k < kUpdates; ++k) xs[k] << 0.1, 0.2, (60.0 - 0.02 * k) * kDegToRad, -0.3, 0.01;
  Eigen::VectorXd u(2);
  ASSERT_TRUE(c.Compute(xs[0], u));  // the cold solve sizes everything
  const long warm_before = c.stats().warm_solves;
  g_allocations = 0;
  g_count_allocations = true;
  int failures = 0;
  for (int k = 1; k < kUpdates; ++k) failures += c.Compute(xs[k], u) ? 0 : 1;
  g_count_allocations = false;
  EXPECT_EQ(failures, 0);
  EXPECT_EQ(g_allocations.load(), 0) << "heap allocations in " << kUpdates - 1 << " updates";
  // The premise of the count above, not a heuristic count: it measures the warm path.
  EXPECT_EQ(c.stats().warm_solves - warm_before, kUpdates - 1) << "every update should be warm";
}

// The whole control-loop iteration (the control update, the RK4 step, the divergence checks,
// the trajectory write) allocates nothing: a run of 2000 steps makes exactly as many heap
// allocations as a run of 1000 (the trajectory is sized once, up front). Each run gets a fresh
// controller built before counting starts.
long AllocationsOfRun(const TwrScenario& scenario, double pitch_deg, double duration) {
  CareSummary why;
  auto e = TwrExperiment::Build(scenario, &why);
  if (!e) throw std::runtime_error(why.BriefReport());
  Eigen::VectorXd x0 = Eigen::VectorXd::Zero(e->plant().state_dim());
  x0(2) = pitch_deg * kDegToRad;
  SimulationOptions o;
  o.dt = 1e-3;
  o.duration = duration;
  g_allocations = 0;
  g_count_allocations = true;
  const SimulationResult r = Simulate(e->plant(), e->controller(), x0, o);
  g_count_allocations = false;
  if (r.status != RunStatus::kCompleted) throw std::runtime_error(r.reason);
  return g_allocations.load();
}

TEST(FastCare, NoAllocationPerSimulationStep) {
  if (!kAllocationCounterWorks)
    GTEST_SKIP() << "malloc interposition is off under AddressSanitizer";
  ASSERT_TRUE(CounterSeesAnOrdinaryAllocation()) << "the malloc interposition does not work";
  TwrScenario loc, nfoc, saturated;
  loc.controller = ControllerKind::kLoc;
  saturated.saturation_V = kMaxonEc60Volts;
  for (const auto& [name, scenario, pitch] :
       {std::tuple{"loc", loc, 30.0}, {"nfoc", nfoc, 60.0}, {"nfoc 48 V", saturated, 20.0}}) {
    const long short_run = AllocationsOfRun(scenario, pitch, 1.0);
    const long long_run = AllocationsOfRun(scenario, pitch, 2.0);
    EXPECT_EQ(long_run, short_run)
        << name << ": 1000 more steps allocated " << long_run - short_run << " more times";
    EXPECT_GT(short_run, 0) << name << ": sizing the trajectory allocates, and the counter sees it";
    EXPECT_LT(short_run, 100) << name << ": the setup itself should be a handful of allocations";
  }
}

}  // namespace
}  // namespace nfoc
