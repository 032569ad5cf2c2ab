// The discrete SDRE controller: on a linear plant it is the discrete LQR, at the robot's
// upright state it is the discrete LOC, and it balances the robot in the EV3's 4 ms loop.
#include <cmath>

#include <gtest/gtest.h>

#include "nfoc/control/discrete_lqr.hpp"
#include "nfoc/control/discrete_sdre_controller.hpp"
#include "nfoc/error.hpp"
#include "nfoc/model/linear_plant.hpp"
#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/run.hpp"

namespace nfoc {
namespace {

TEST(DiscreteSdre, OnALinearPlantItIsTheDiscreteLqr) {
  // A(x) = A: every update solves the same DARE, so the gain is DiscreteLqr's, bit for bit.
  const Eigen::MatrixXd A = (Eigen::MatrixXd(2, 2) << 0, 1, 2, -0.5).finished();
  const Eigen::MatrixXd B = (Eigen::MatrixXd(2, 1) << 0, 1).finished();
  const Eigen::MatrixXd Q = Eigen::MatrixXd::Identity(2, 2), R = Eigen::MatrixXd::Ones(1, 1);
  const LinearPlant plant(A, B);
  DiscreteSdreController c(plant, Q, R, 0.02);
  Eigen::VectorXd u(1);
  ASSERT_TRUE(c.Compute(Eigen::Vector2d(0.3, -1.0), u)) << c.last_summary().BriefReport();
  const DiscreteLqrResult d = DiscreteLqr(A, B, Q, R, 0.02);
  EXPECT_TRUE(c.gain() == d.K);
  EXPECT_EQ(u(0), (-d.K * Eigen::Vector2d(0.3, -1.0))(0));
  EXPECT_TRUE(c.last_summary().IsUsable());
  EXPECT_THROW(DiscreteSdreController(plant, Q, R, 0.0), InputError);
  EXPECT_THROW(DiscreteSdreController(plant, Eigen::MatrixXd::Identity(3, 3), R, 0.02), InputError);
}

class DiscreteSdreTwr : public ::testing::Test {
 protected:
  TwrModel model{Ev3Spec().Resolve()};
  TwrWeights w;
  Eigen::MatrixXd Q = w.Q.asDiagonal(), R = w.R.asDiagonal();
};

TEST_F(DiscreteSdreTwr, UprightGainIsTheDiscreteLoc) {
  // At x = 0 the SDC pair is the linearisation, so the gain is discrete LOC's. The two pairs
  // are formed by different code and differ in rounding, which the DARE's conditioning (~1/T)
  // amplifies: measured 4e-11 relative; the bound 1e-9 leaves a factor 25.
  Eigen::MatrixXd A, B;
  model.Linearised(A, B);
  const DiscreteLqrResult loc = DiscreteLqr(A, B, Q, R, 4e-3);
  ASSERT_TRUE(loc.summary.IsUsable());
  DiscreteSdreController c(model, Q, R, 4e-3);
  Eigen::VectorXd u(2);
  ASSERT_TRUE(c.Compute(Eigen::VectorXd::Zero(5), u));
  EXPECT_LT((c.gain() - loc.K).norm() / loc.K.norm(), 1e-9);
}

TEST_F(DiscreteSdreTwr, BalancesFrom60DegInA4MsLoop) {
  // NFOC's frozen CARE balances from 60 deg at 4 ms (its range there is ~84 deg); so does the
  // discrete SDRE, and its trajectory is its own.
  DiscreteSdreController c(model, Q, R, 4e-3);
  TwrRunOptions o;
  o.pitch_deg = 60.0;
  o.sim.control_period = 4e-3;
  o.sim.record = Record::kSummary;
  const TwrRunResult r = RunTwr(model, c, o);
  EXPECT_TRUE(r.stable) << r.verdict;
  EXPECT_EQ(r.sim.control_updates, 2500);
  ControllerDesign nfoc = DesignTwrController(ControllerKind::kNfoc, model, w);
  const TwrRunResult rn = RunTwr(model, *nfoc.controller, o);
  EXPECT_TRUE(rn.stable) << rn.verdict;
  EXPECT_NE(r.metrics.peak_pitch_rate_deg_s, rn.metrics.peak_pitch_rate_deg_s);
}

}  // namespace
}  // namespace nfoc
