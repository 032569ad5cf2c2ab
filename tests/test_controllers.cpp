// The paper's printed gains (Section 4.2 K_l, Table 4.1) from the ev3 parameter set.
#include <cmath>

#include <gtest/gtest.h>

#include "nfoc/control/lqr.hpp"
#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"
#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/run.hpp"

namespace nfoc {
namespace {

// The paper prints three decimals: a gain matches when it rounds to the printed value.
constexpr double kPrinted = 5e-4 + 1e-12;

void ExpectRowsMatch(const Eigen::MatrixXd& K, const std::array<double, 5>& printed) {
  ASSERT_EQ(K.rows(), 2);
  ASSERT_EQ(K.cols(), 5);
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 5; ++c)
      EXPECT_NEAR(K(r, c), printed[static_cast<size_t>(c)], kPrinted)
          << "row " << r << " col " << c;
}

TEST(PaperGains, LocMatchesKl) {
  const TwrModel model(Ev3Spec().Resolve());
  ControllerDesign d = DesignTwrController(ControllerKind::kLoc, model, TwrWeights{});
  ASSERT_TRUE(d.controller) << d.summary.BriefReport();
  ExpectRowsMatch(d.controller->gain(), {-1.391, -1.449, -59.848, -7.168, -0.5});
  // Identical motors: both rows equal (reading-notes item 4).
  EXPECT_LE((d.controller->gain().row(0) - d.controller->gain().row(1)).norm(), 1e-12);
}

struct TableRow {
  double pitch_deg;
  std::array<double, 5> K;
};

class Table41 : public ::testing::TestWithParam<TableRow> {};

TEST_P(Table41, NfocGainAtPlusAndMinusPitch) {
  const TwrModel model(Ev3Spec().Resolve());
  NfocController nfoc(model, TwrWeights{}.Q.asDiagonal(), TwrWeights{}.R.asDiagonal());
  for (double sign : {1.0, -1.0}) {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(5);
    x(2) = sign * GetParam().pitch_deg * kDegToRad;
    const CareSummary& s = nfoc.UpdateGain(x);
    ASSERT_TRUE(s.IsUsable()) << s.BriefReport();
    ExpectRowsMatch(nfoc.gain(), GetParam().K);
  }
}

INSTANTIATE_TEST_SUITE_P(Paper, Table41,
                         ::testing::Values(TableRow{0, {-1.391, -1.449, -59.848, -7.168, -0.5}},
                                           TableRow{1, {-1.391, -1.449, -59.852, -7.169, -0.5}},
                                           TableRow{2, {-1.391, -1.449, -59.867, -7.171, -0.5}},
                                           TableRow{3, {-1.391, -1.449, -59.891, -7.175, -0.5}},
                                           TableRow{4, {-1.391, -1.449, -59.925, -7.180, -0.5}},
                                           TableRow{5, {-1.391, -1.449, -59.968, -7.187, -0.5}}),
                         [](const auto& info) {
                           return "pitch" + std::to_string(static_cast<int>(info.param.pitch_deg));
                         });

TEST(Nfoc, AtTheOriginEqualsLoc) {
  // A(0), B(0) is the linearisation, so the two designs solve the same CARE.
  const TwrModel model(Ev3Spec().Resolve());
  ControllerDesign loc = DesignTwrController(ControllerKind::kLoc, model, TwrWeights{});
  ControllerDesign nfoc = DesignTwrController(ControllerKind::kNfoc, model, TwrWeights{});
  ASSERT_TRUE(loc.controller && nfoc.controller);
  EXPECT_LE((loc.controller->gain() - nfoc.controller->gain()).norm(),
            1e-9 * loc.controller->gain().norm());
}

TEST(Nfoc, ControlIsMinusKx) {
  const TwrModel model(Ev3Spec().Resolve());
  NfocController nfoc(model, TwrWeights{}.Q.asDiagonal(), TwrWeights{}.R.asDiagonal());
  Eigen::VectorXd x(5), u(2);
  x << 0.1, -0.2, 0.5, 1.0, 0.05;
  ASSERT_TRUE(nfoc.Compute(x, u));
  EXPECT_LE((u + nfoc.gain() * x).norm(), 1e-12 * u.norm());
  // Section 4.2: more pitch needs more gain on pitch.
  EXPECT_LT(nfoc.gain()(0, 2), -59.968);
}

TEST(Nfoc, NoActuationIsReportedNotThrown) {
  RobotSpec s = Ev3Spec();
  s.Kt = 0.0;
  const TwrModel model(s.Resolve());
  for (ControllerKind kind : {ControllerKind::kLoc, ControllerKind::kNfoc}) {
    ControllerDesign d = DesignTwrController(kind, model, TwrWeights{});
    EXPECT_FALSE(d.controller);
    EXPECT_EQ(d.summary.status, CareStatus::kNotStabilisable) << d.summary.BriefReport();
  }
}

// Weights spanning 616 decades (a fuzzer's find): the Hamiltonian has eigenvalues on the
// imaginary axis in double, and the multiprecision sign iteration never converges. Raising the
// precision cannot change that, so the design stops after two precisions that say so instead of
// climbing to the 4096-bit cap (over 30 s here before; the message names where it stopped).
TEST(Nfoc, ANonConvergingSignIterationStopsTheEscalation) {
  const TwrModel model(Ev3Spec().Resolve());
  TwrWeights w;
  w.Q << 1e308, 0, 0, 0, 1e-308;
  w.R << 5e-30, 14;
  const ControllerDesign d = DesignTwrController(ControllerKind::kNfoc, model, w);
  EXPECT_FALSE(d.controller);
  EXPECT_FALSE(d.summary.IsUsable());
  EXPECT_NE(d.summary.message.find("agrees"), std::string::npos) << d.summary.message;
  EXPECT_EQ(d.summary.message.find("the cap"), std::string::npos) << d.summary.message;
}

TEST(TwrWeights, RejectsBadWeightsByField) {
  TwrWeights w;
  w.Q(2) = -1;
  try {
    w.Validate();
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "weights.Q[2]");
  }
  w = TwrWeights{};
  w.R = Eigen::VectorXd::Constant(3, 10.0);
  EXPECT_THROW(w.Validate(), InputError);
  w = TwrWeights{};
  w.R(1) = 0.0;
  EXPECT_THROW(w.Validate(), InputError);
}

}  // namespace
}  // namespace nfoc
