// The recovery bound (issue 20): the method on systems with closed-form answers, the
// transcription's defects and derivatives, the replay in the simulator, and bad input.
#include <cmath>
#include <limits>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "nfoc/analysis/recovery_bound.hpp"
#include "nfoc/error.hpp"
#include "nfoc/twr/bound.hpp"
#include "nfoc/twr/bound_comparison.hpp"
#include "nfoc/twr/parameters.hpp"

namespace nfoc {
namespace {

RobotParameters Ev3() {
  return Ev3Spec().Resolve();
}

// The dual Jacobian of Eq. (3)'s rates against central differences. h = 1e-6 on O(1) states:
// truncation ~h^2 |f'''| and rounding ~1e-16 |f| / h, so 1e-6 relative to the entry's scale is
// far above both and far below any wrong derivative.
TEST(RecoveryBound, DualJacobianOfTheRobotMatchesFiniteDifferences) {
  const TwrModel model(Ev3());
  const TwrRecoveryDynamics f(model);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    const double z[3] = {20 * u(rng), 1.5 * u(rng), 10 * u(rng)};
    const double v = 8 * u(rng);
    RecoveryDual zd[3], vd = RecoveryDual::Variable(v, 3), out[3];
    for (int j = 0; j < 3; ++j) zd[j] = RecoveryDual::Variable(z[j], j);
    f.Rate(zd, vd, out);
    for (int j = 0; j < 4; ++j) {
      const double h = 1e-6;
      double zp[3] = {z[0], z[1], z[2]}, zm[3] = {z[0], z[1], z[2]}, fp[3], fm[3];
      double vp = v, vm = v;
      if (j < 3) {
        zp[j] += h;
        zm[j] -= h;
      } else {
        vp += h;
        vm -= h;
      }
      f.Rate(zp, vp, fp);
      f.Rate(zm, vm, fm);
      for (int i = 0; i < 3; ++i) {
        const double fd = (fp[i] - fm[i]) / (2 * h);
        EXPECT_NEAR(out[i].d[j], fd, 1e-6 * std::max(1.0, std::abs(fd)))
            << "d f" << i << " / d " << j << " at trial " << trial;
      }
    }
    double plain[3];
    f.Rate(z, v, plain);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(out[i].v, plain[i]);  // same formula, same bits
  }
}

// The nested duals' second derivatives against central differences of the first (exact) ones,
// with the same step and tolerance reasoning as above.
TEST(RecoveryBound, NestedDualHessianOfTheRobotMatchesFiniteDifferences) {
  const TwrModel model(Ev3());
  const TwrRecoveryDynamics f(model);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  auto jacobian = [&](const double* x, int i, int j) {  // d f_i / d x_j, x = (z, v)
    RecoveryDual zd[3], out[3];
    for (int k = 0; k < 3; ++k) zd[k] = RecoveryDual::Variable(x[k], k);
    f.Rate(zd, RecoveryDual::Variable(x[3], 3), out);
    return out[i].d[j];
  };
  for (int trial = 0; trial < 20; ++trial) {
    const double x[4] = {20 * u(rng), 1.5 * u(rng), 10 * u(rng), 8 * u(rng)};
    RecoveryDual2 zd[3], out[3];
    for (int k = 0; k < 3; ++k) zd[k] = RecoveryDual2::Variable(RecoveryDual::Variable(x[k], k), k);
    f.Rate(zd, RecoveryDual2::Variable(RecoveryDual::Variable(x[3], 3), 3), out);
    for (int i = 0; i < 3; ++i)
      for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b) {
          const double h = 1e-6;
          double xp[4] = {x[0], x[1], x[2], x[3]}, xm[4] = {x[0], x[1], x[2], x[3]};
          xp[b] += h;
          xm[b] -= h;
          const double fd = (jacobian(xp, i, a) - jacobian(xm, i, a)) / (2 * h);
          EXPECT_NEAR(out[i].d[a].d[b], fd, 1e-6 * std::max(1.0, std::abs(fd)))
              << "d2 f" << i << " / d" << a << " d" << b << " at trial " << trial;
        }
  }
}

// x' = a x + b u, |u| <= 1: null-controllable exactly for |x| < b / a. With the horizon T the
// finite-time set is |x0| <= b/a (1 - e^{-aT}) + box e^{-aT}: e^{-16} here, far below the
// resolution; RK4 on a = 2, h = 0.04 is exact to ~(ah)^5/120 ~ 3e-8 relative.
TEST(RecoveryBound, ScalarSystemMatchesTheClosedForm) {
  const double a = 2.0, b = 3.0;
  const ScalarRecoveryDynamics f(a, b);
  RecoveryBoundOptions o;
  o.lo = 0.0;
  o.hi = 3.0;
  o.resolution = 1e-3;
  o.recovery.input_limit = 1.0;
  o.recovery.box = Eigen::VectorXd::Constant(1, 0.01);
  o.recovery.horizon = 8.0;
  const RecoveryBoundResult r = FindRecoveryBound(
      f, [](double c) { return Eigen::VectorXd::Constant(1, c); }, o);
  ASSERT_EQ(r.status, RecoveryBoundStatus::kBracketed) << r.failure_reason;
  EXPECT_LE(*r.last_recoverable, b / a + 1e-6);
  EXPECT_GE(*r.first_unrecoverable, b / a - 1e-6);
  EXPECT_LE(*r.first_unrecoverable - *r.last_recoverable, o.resolution);
  ASSERT_TRUE(r.at_limit);
  EXPECT_LE(r.at_limit->max_defect, 1e-8);
}

TEST(RecoveryBound, LinearisedRobotMatchesHuAndLinsSlab) {
  for (double lambda : {8.3, 48.0}) {
    TwrBoundOptions o;
    o.saturation_V = lambda;
    o.linearised = true;
    o.hi_deg = 179.0;
    o.resolution_deg = 0.01;
    const TwrBoundResult r = ComputeTwrBound(Ev3(), TwrWeights{}, o);
    ASSERT_TRUE(r.ok()) << r.search.failure_reason;
    ASSERT_TRUE(r.slab_deg);
    // The slab's edge is bracketed to the resolution (plus 1e-6 deg for the horizon and RK4).
    EXPECT_LE(*r.bound_deg, *r.slab_deg + 1e-6) << lambda;
    ASSERT_TRUE(r.first_unrecoverable_deg);
    EXPECT_GE(*r.first_unrecoverable_deg, *r.slab_deg - 1e-6) << lambda;
  }
}

// At the nonlinear robot's bound: the solutions' defects, the minimum time inside the horizon,
// and the optimal history replayed in the simulator. At the NLP's own step (2 ms) the replay is
// the transcription itself: its end is in the box to the defects (1e-8, amplified by the
// unstable pole, e^{7 T} ~ 1e3 over the ~1 s recovery: 1e-4 of the box). At an 8 times finer
// step the same held voltages end within 1 % of the box's edge (measured: 2e-4): the
// transcription's RK4 error at 2 ms, which the minimum-time history, ending on the box's
// edge, has no margin to absorb.
TEST(RecoveryBound, NonlinearRobotAt8VoltsIsConsistent) {
  TwrBoundOptions o;
  o.saturation_V = 8.3;
  o.resolution_deg = 0.05;
  const TwrBoundResult r = ComputeTwrBound(Ev3(), TwrWeights{}, o);
  ASSERT_TRUE(r.ok()) << r.search.failure_reason;
  ASSERT_TRUE(r.search.at_limit && r.search.minimum_time);
  EXPECT_LE(r.search.at_limit->max_defect, 1e-8);
  ASSERT_EQ(r.search.minimum_time->status, RecoveryStatus::kRecoverable)
      << r.search.minimum_time->solver_status;
  EXPECT_LE(r.search.minimum_time->max_defect, 1e-8);
  EXPECT_LE(r.search.minimum_time->time, o.horizon_s);
  EXPECT_LE(r.search.minimum_time->v.cwiseAbs().maxCoeff(), 8.3 + 1e-9);
  ASSERT_TRUE(r.replay && r.replay_fine);
  EXPECT_LE(r.replay->end_ratio, 1.0 + 1e-4);
  EXPECT_LE(r.replay_fine->end_ratio, 1.01);
  EXPECT_TRUE(r.certificate.certified) << r.certificate.level_ratio;
  // The nonlinear bound is not the linear one (measured 21.2 against 22.1 deg: cos(psi) weakens
  // the motors' lever on the pitch as it grows), but within a few degrees of it at this angle.
  EXPECT_NEAR(*r.bound_deg, *r.slab_deg, 3.0);
}

// The bound against the controllers' ranges (what `nfoc reproduce` tabulates, coarser): a
// controller that beats the bound by more than the two bisections' resolutions together means
// a wrong bound (a local optimum the NLP took for the largest) or a controller exceeding the
// voltage limit. Either is a bug this test is here to catch. At the EV3's 8.3 V only: 48 V
// costs some 40 s more (the saturated NFOC's windup), and `nfoc reproduce --quick`, run by CI,
// checks it there as its claim 'bound-sound'.
TEST(RecoveryBound, NoControllerBeatsTheBound) {
  BoundComparisonOptions o;
  o.limits_V = {8.3};
  o.bound_resolution_deg = 0.1;
  o.range_resolution_deg = 1.0;
  o.range_scan_step_deg = 5.0;
  o.saturated_nfoc_dt = 1e-3;
  const BoundComparison c = CompareWithBound(o);
  EXPECT_TRUE(c.beats_bound.empty()) << c.beats_bound.front();
  ASSERT_EQ(c.rows.size(), 1u);
  for (const BoundComparisonRow& r : c.rows) {
    ASSERT_TRUE(r.bound_deg) << r.bound_status;
    ASSERT_EQ(r.entries.size(), 4u);
    for (const BoundComparisonEntry& e : r.entries) {
      // The scan ends range_margin_deg past the bound (8.3 V: some 21 deg), not at range_hi_deg.
      EXPECT_DOUBLE_EQ(e.hi_deg, *r.bound_deg + o.range_margin_deg) << e.controller;
      ASSERT_FALSE(e.range.probes.empty()) << e.controller;
      for (const RangeProbe& p : e.range.probes) EXPECT_LE(p.pitch_deg, e.hi_deg) << e.controller;
      ASSERT_TRUE(e.range.last_stable_deg) << e.controller;
      EXPECT_LE(*e.range.last_stable_deg,
                *r.bound_deg + o.bound_resolution_deg + o.range_resolution_deg)
          << e.controller << " at " << *r.lambda_V << " V";
    }
  }
}

TEST(RecoveryBound, BadInputNamesTheField) {
  TwrBoundOptions o;
  o.saturation_V = 0.0;
  EXPECT_THROW(ComputeTwrBound(Ev3(), TwrWeights{}, o), InputError);
  o.saturation_V = -1.0;
  EXPECT_THROW(ComputeTwrBound(Ev3(), TwrWeights{}, o), InputError);
  o.saturation_V = 8.3;
  o.box.pitch_deg = 0.0;
  try {
    ComputeTwrBound(Ev3(), TwrWeights{}, o);
    FAIL() << "a zero box was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "box");
  }
  RecoveryOptions ro;
  ro.box = Eigen::VectorXd::Constant(1, 1.0);
  ro.input_limit = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(ro.Validate(1), InputError);
}

}  // namespace
}  // namespace nfoc
