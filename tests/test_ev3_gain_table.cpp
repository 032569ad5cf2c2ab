// The EV3's NFOC gain table (nfoc/ev3/gain_table.hpp) against direct NFOC updates: exact at the
// nodes, close between them, and the same closed loop. Bounds are about 2.5x what the default
// 31 x 41 table measures (BENCHMARKS.md, "On the EV3": max relative gain error 4.0e-4 over 4000
// random states, pitch trajectories within 0.0013 deg from 10 deg), so a table that interpolated
// wrongly (a swapped axis, an off-by-one cell: errors of 1e-2 and more) fails.
#include <cmath>
#include <string>

#include <gtest/gtest.h>

#include "nfoc/error.hpp"
#include "nfoc/ev3/gain_table.hpp"
#include "nfoc/twr/run.hpp"
#include "nfoc/twr/scenario.hpp"

namespace {

using nfoc::ev3::GainTableController;
using nfoc::ev3::GainTableOptions;

struct Pair {
  std::unique_ptr<nfoc::TwrExperiment> direct, for_table;
  std::unique_ptr<GainTableController> table;
};

Pair Make(const GainTableOptions& o = {}) {
  nfoc::TwrScenario s;
  s.control_period = 0.004;
  nfoc::CareSummary why;
  Pair p{nfoc::TwrExperiment::Build(s, &why), nfoc::TwrExperiment::Build(s, &why), nullptr};
  std::string w;
  p.table = GainTableController::Build(p.for_table->controller(), o, &w);
  EXPECT_TRUE(p.table) << w;
  return p;
}

double RelativeError(Pair& p, double pitch, double rate) {
  Eigen::VectorXd x = Eigen::VectorXd::Zero(5), u(2);
  x(2) = pitch;
  x(3) = rate;
  p.direct->controller().Reset();
  EXPECT_TRUE(p.direct->controller().Compute(x, u));
  EXPECT_TRUE(p.table->Compute(x, u));
  return (p.table->gain() - p.direct->controller().gain()).norm() /
         p.direct->controller().gain().norm();
}

TEST(Ev3GainTable, ExactAtTheNodesAndCloseBetween) {
  Pair p = Make();
  const GainTableOptions& o = p.table->options();
  // Nodes: the interpolation returns the stored gain, which is NFOC's there (warm path accepted
  // at a residual of 1e-12: 1e-8 relative is ample).
  for (int i : {0, 7, 15, 30})
    for (int j : {0, 20, 33, 40})
      EXPECT_LT(RelativeError(p, -o.pitch_max_rad + 2 * o.pitch_max_rad * i / 30,
                              -o.rate_max_rad_s + 2 * o.rate_max_rad_s * j / 40),
                1e-8)
          << i << ", " << j;
  // Cell centres, where bilinear interpolation is worst.
  double worst = 0;
  for (int i = 0; i < 30; i += 3)
    for (int j = 0; j < 40; j += 3)
      worst =
          std::max(worst, RelativeError(p, -o.pitch_max_rad + o.pitch_max_rad * (2 * i + 1) / 30,
                                        -o.rate_max_rad_s + o.rate_max_rad_s * (2 * j + 1) / 40));
  EXPECT_LT(worst, 1e-3);
  EXPECT_GT(worst, 0.0);  // between nodes it is an approximation, not the gain itself
}

TEST(Ev3GainTable, SameClosedLoopFromTenDegrees) {
  Pair p = Make();
  nfoc::TwrRunOptions run;
  run.pitch_deg = 10.0;
  run.sim.control_period = 0.004;
  run.sim.record = nfoc::Record::kTrajectory;
  const nfoc::TwrRunResult a = RunTwr(p.direct->plant(), p.direct->controller(), run);
  const nfoc::TwrRunResult b = RunTwr(p.direct->plant(), *p.table, run);
  ASSERT_TRUE(a.stable) << a.verdict;
  ASSERT_TRUE(b.stable) << b.verdict;
  ASSERT_EQ(a.sim.trajectory.x.cols(), b.sim.trajectory.x.cols());
  const double dpsi = (a.sim.trajectory.x.row(2) - b.sim.trajectory.x.row(2)).cwiseAbs().maxCoeff();
  EXPECT_LT(dpsi, 0.003 * nfoc::kDegToRad);
}

TEST(Ev3GainTable, ClampsOutsideAndRefusesBadGrids) {
  Pair p = Make();
  Eigen::VectorXd x = Eigen::VectorXd::Zero(5), u(2);
  x(2) = 1.0;  // 57 deg, beyond the table's 45: the edge's gain
  x(3) = 20.0;
  ASSERT_TRUE(p.table->Compute(x, u));
  const Eigen::MatrixXd beyond = p.table->gain();
  x(2) = p.table->options().pitch_max_rad;
  x(3) = p.table->options().rate_max_rad_s;
  ASSERT_TRUE(p.table->Compute(x, u));
  EXPECT_EQ(beyond, p.table->gain());
  x(2) = std::nan("");
  EXPECT_FALSE(p.table->Compute(x, u));
  x(2) = 0.1;  // a NaN rate alone is refused too (before the cast to a cell index)
  x(3) = std::nan("");
  EXPECT_FALSE(p.table->Compute(x, u));
  GainTableOptions bad;
  bad.pitch_nodes = 1;
  EXPECT_THROW(Make(bad), nfoc::InputError);
  bad = {};
  bad.rate_max_rad_s = 0;
  EXPECT_THROW(Make(bad), nfoc::InputError);
}

}  // namespace
