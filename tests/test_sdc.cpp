// Issue 20, item 3: NFOC's SDC family and Q(x) schedule as the scenario takes them, and the
// search over them against the recovery bound.
#include <cmath>

#include <gtest/gtest.h>

#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"
#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/scenario.hpp"
#include "nfoc/twr/sdc_search.hpp"

namespace nfoc {
namespace {

TEST(TwrQSchedule, ScalesTheBalanceAndWheelWeightsWithThePitch) {
  const TwrWeights w;
  const WeightSchedule schedule = TwrWeightSchedule({2.0, -0.1}, w);
  ASSERT_TRUE(schedule);
  Eigen::MatrixXd Q = w.Q.asDiagonal(), R = w.R.asDiagonal();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(5);
  x(2) = 0.5;
  schedule(x, Q, R);
  // Exact arithmetic on the stated formula: q (1 + g x3^2) with x3^2 = 0.25.
  EXPECT_DOUBLE_EQ(Q(2, 2), w.Q(2) * 1.5);
  EXPECT_DOUBLE_EQ(Q(3, 3), w.Q(3) * 1.5);
  for (int i : {0, 1, 4}) EXPECT_DOUBLE_EQ(Q(i, i), w.Q(i) * 0.975) << i;
  EXPECT_EQ(R, Eigen::MatrixXd(w.R.asDiagonal()));
  // Upright it is Q itself; far beyond the criterion a negative gain is held at zero, not below.
  x(2) = 0.0;
  schedule(x, Q, R);
  EXPECT_EQ(Q, Eigen::MatrixXd(w.Q.asDiagonal()));
  x(2) = 10.0;
  schedule(x, Q, R);
  EXPECT_EQ(Q(0, 0), 0.0);
  EXPECT_GT(Q(2, 2), 0.0);
  // The lowest gain allowed keeps every weight positive up to the criterion's 135 deg.
  const WeightSchedule lowest =
      TwrWeightSchedule({TwrQSchedule::kMinGain, TwrQSchedule::kMinGain}, w);
  x(2) = 0.999 * 3 * M_PI / 4;
  lowest(x, Q, R);
  EXPECT_GT(Q.diagonal().minCoeff(), 0.0);
}

TEST(TwrQSchedule, ComposesWithTheAugmentedSchedule) {
  // The augmented model's q66 must still be set when a Q(x) schedule runs first.
  const TwrWeights w;
  bool then_called = false;
  const WeightSchedule schedule =
      TwrWeightSchedule({1.0, 0.0}, w, [&](const ConstVecRef&, MatRef Q, MatRef) {
        then_called = true;
        Q(5, 5) = 7.0;
      });
  Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(6, 6), R = Eigen::MatrixXd::Identity(1, 1);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(6);
  x(2) = 1.0;
  schedule(x, Q, R);
  EXPECT_TRUE(then_called);
  EXPECT_EQ(Q(5, 5), 7.0);
  EXPECT_DOUBLE_EQ(Q(2, 2), 2.0 * w.Q(2));
  // A constant schedule adds nothing: the controller gets no schedule at all.
  EXPECT_FALSE(TwrWeightSchedule({}, w));
}

TEST(TwrQSchedule, ParsesAndRefusesWithTheField) {
  EXPECT_TRUE(ParseTwrQSchedule("none").IsConstant());
  const TwrQSchedule one = ParseTwrQSchedule("2.5");
  EXPECT_EQ(one.balance_gain, 2.5);
  EXPECT_EQ(one.wheel_gain, 0.0);
  const TwrQSchedule two = ParseTwrQSchedule(TwrQSchedule{0.1, -0.05}.ToString());
  EXPECT_EQ(two.balance_gain, 0.1);
  EXPECT_EQ(two.wheel_gain, -0.05);
  for (const char* bad : {"", "x", "1,", ",1", "1,2,3", "-0.2", "1e5", "nan", "inf,0"}) {
    try {
      ParseTwrQSchedule(bad, "--q-schedule");
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "--q-schedule") << bad;
    }
  }
}

TEST(TwrScenarioSdc, LocRefusesAnSdcOrScheduleAndNfocUsesThem) {
  TwrScenario s;
  s.controller = ControllerKind::kLoc;
  s.sdc = TwrSdc{0.0};
  try {
    s.Validate();
    ADD_FAILURE() << "LOC with an SDC accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "sdc");
  }
  s.sdc = {};
  s.q_schedule = {1.0, 0.0};
  EXPECT_THROW(s.Validate(), InputError);

  // NFOC: at the origin every SDC is the Jacobian (the same gain); at a tilted, rotating state
  // the pitch-column SDC gives another A(x) and so another gain.
  auto gain_at = [](const TwrSdc& sdc, const Eigen::VectorXd& x) {
    TwrScenario n;
    n.sdc = sdc;
    CareSummary why;
    auto e = TwrExperiment::Build(n, &why);
    EXPECT_TRUE(e) << why.BriefReport();
    auto& c = static_cast<NfocController&>(e->controller());
    EXPECT_TRUE(c.UpdateGain(x).IsUsable());
    return Eigen::MatrixXd(c.gain());
  };
  const Eigen::VectorXd origin = Eigen::VectorXd::Zero(5);
  Eigen::VectorXd tilted = origin;
  tilted(2) = 0.8;
  tilted(3) = 3.0;
  // The CARE's own rounding: a relative residual of 1e-12 moves K by about that much.
  EXPECT_LE((gain_at({}, origin) - gain_at({0.0}, origin)).norm(), 1e-9);
  EXPECT_GT((gain_at({}, tilted) - gain_at({0.0}, tilted)).norm(), 1e-3);
}

TEST(SdcSearch, FindsTheBetterFactorisationAndStaysBelowTheBound) {
  // Unlimited and at 48 V (the energy reading), two alphas, one schedule, 1 deg resolution.
  SdcSearchOptions o;
  o.limits_V = {std::nullopt, 48.0};
  o.alphas = {0.0};  // 1 (the paper's) is added
  o.q_schedules = {{0.0, -0.18}};
  o.range_resolution_deg = 1.0;
  o.range_scan_step_deg = 5.0;
  o.range_hi_deg = 130.0;
  o.basin_pitch_points = o.basin_rate_points = 0;
  const SdcSearch s = SearchSdcFamilies(o);
  ASSERT_EQ(s.rows.size(), 2u);
  for (const SdcSearchRow& r : s.rows) {
    const std::string where = r.lambda_V ? "48 V" : "unlimited";
    ASSERT_EQ(r.alphas.size(), 2u) << where;
    ASSERT_EQ(r.schedules.size(), 1u) << where;
    ASSERT_TRUE(r.paper.sdc.IsPaper()) << where;
    ASSERT_TRUE(r.paper.range.last_stable_deg && r.best.range.last_stable_deg) << where;
    // The best is at least every candidate.
    for (const auto* stage : {&r.alphas, &r.schedules})
      for (const SdcCandidate& c : *stage)
        EXPECT_GE(*r.best.range.last_stable_deg, c.range.last_stable_deg.value_or(-1.0)) << where;
    // No controller beats the physical bound by more than both searches' resolutions
    // (the bound's bisection is 0.05 deg).
    ASSERT_TRUE(r.bound_deg) << where;
    if (!r.bound_is_lower_estimate) {
      EXPECT_LE(*r.best.range.last_stable_deg, *r.bound_deg + 0.05 + o.range_resolution_deg)
          << where;
    }
    ASSERT_TRUE(r.gap_closed) << where;
    EXPECT_GE(*r.gap_closed, 0.0) << where;
    EXPECT_LE(*r.gap_closed, 1.0) << where;
  }
  // What the search found (measured at 0.1 deg: 86.9 -> 101.6 deg unlimited, 66.4 -> 68.3 deg
  // at 48 V): the pitch column beats the paper's SDC, by far more than the 1 deg resolution.
  EXPECT_GT(*s.rows[0].best.range.last_stable_deg, *s.rows[0].paper.range.last_stable_deg + 5.0);
  EXPECT_EQ(s.rows[0].best.sdc.alpha, 0.0);
  EXPECT_GT(*s.rows[1].best.range.last_stable_deg, *s.rows[1].paper.range.last_stable_deg);
}

TEST(SdcSearch, RefusesBadOptionsNamingTheField) {
  auto field = [](SdcSearchOptions o) {
    try {
      o.Validate();
    } catch (const InputError& e) {
      return e.field();
    }
    return std::string("accepted");
  };
  SdcSearchOptions o;
  o.alphas = {0.5, 1.5};
  EXPECT_EQ(field(o), "alphas");
  o = {};
  o.limits_V = {0.0};
  EXPECT_EQ(field(o), "limits_V");
  o = {};
  o.limits_V.clear();
  EXPECT_EQ(field(o), "limits_V");
  o = {};
  o.q_schedules = {{-1.0, 0.0}};
  EXPECT_EQ(field(o), "q_schedules");
  o = {};
  o.dt = 0.0;
  EXPECT_EQ(field(o), "dt");
  o = {};
  o.basin_pitch_points = 1;
  EXPECT_EQ(field(o), "basin_pitch_points");
  EXPECT_EQ(field(SdcSearchOptions{}), "accepted");
}

}  // namespace
}  // namespace nfoc
