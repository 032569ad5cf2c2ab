// The robot model: the SDC factorisation is exact, the linearisation is the Jacobian, the
// parameter sets resolve as parameters.md says.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "nfoc/error.hpp"
#include "nfoc/twr/model.hpp"
#include "nfoc/twr/parameters.hpp"

namespace nfoc {
namespace {

TEST(Sinc, AccurateThroughZero) {
  // Reference in long double; 4 ulp is "to rounding" for one sin and one division.
  for (double x : {0.0, 1e-300, 1e-12, 1e-8, 9.99e-5, 1e-4, 1e-3, 0.1, 1.0, 3.0, -2e-5}) {
    const long double ref = x == 0.0 ? 1.0L : std::sin(static_cast<long double>(x)) / x;
    EXPECT_NEAR(Sinc(x), static_cast<double>(ref), 4 * std::numeric_limits<double>::epsilon())
        << "x = " << x;
  }
}

TEST(RobotSpec, Ev3DerivesLJwJpsiFromYamamotoRules) {
  const RobotParameters p = Ev3Spec().Resolve();
  EXPECT_DOUBLE_EQ(p.L, 0.21 / 2);
  EXPECT_DOUBLE_EQ(p.Jw, 0.05 * 0.027 * 0.027 / 2);
  EXPECT_DOUBLE_EQ(p.Jpsi, 0.64 * p.L * p.L / 3);
  EXPECT_DOUBLE_EQ(p.c(), 0.317 / 6.69);
  EXPECT_DOUBLE_EQ(p.d(), 0.317 * 0.468 / 6.69 + 0.0022);
}

TEST(RobotSpec, UncertainAddsMassAndHeightAndRederives) {
  const RobotParameters p = UncertainSpec(Ev3Spec()).Resolve();
  EXPECT_DOUBLE_EQ(p.M, 0.76);
  EXPECT_NEAR(p.L, 0.13, 1e-15);
  EXPECT_NEAR(p.Jpsi, 0.76 * 0.13 * 0.13 / 3, 1e-15);
  // Section 4.3's percentages come from this base: 0.12/0.64 and 0.05/0.21.
  EXPECT_NEAR(0.12 / Ev3Spec().M * 100, 18.75, 1e-12);
  EXPECT_NEAR(0.05 / Ev3Spec().H * 100, 23.81, 5e-3);
}

TEST(RobotSpec, ExplicitLIsKept) {
  RobotSpec s = Ev3Spec();
  s.L = 0.2;
  EXPECT_DOUBLE_EQ(s.Resolve().L, 0.2);
}

TEST(RobotSpec, UnphysicalValuesNameTheField) {
  RobotSpec s = Ev3Spec();
  s.M = -0.1;
  try {
    s.Resolve();
    FAIL() << "negative mass accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "robot.M");
  }
  s = Ev3Spec();
  s.R = std::nan("");
  EXPECT_THROW(s.Resolve(), InputError);
  s = Ev3Spec();
  s.Kt = 0.0;  // physical (no actuation): left for the Riccati solver to report
  EXPECT_NO_THROW(s.Resolve());
}

TEST(RobotSpec, PresetsByName) {
  EXPECT_DOUBLE_EQ(PresetSpec("nxtway-gs").R, 0.04);
  EXPECT_THROW(PresetSpec("segway"), InputError);
}

class TwrModelTest : public ::testing::Test {
 protected:
  TwrModel model{Ev3Spec().Resolve()};
  std::mt19937 rng{12345};
  Eigen::VectorXd RandomState() {
    std::uniform_real_distribution<double> angle(-1.55, 1.55), rate(-150.0, 150.0),
        wheel(-50.0, 50.0);
    Eigen::VectorXd x(5);
    x << wheel(rng), rate(rng), angle(rng), rate(rng), wheel(rng);
    return x;
  }
};

TEST_F(TwrModelTest, SdcFactorisationReproducesTheDynamics) {
  // A(x) x + B(x) u and f(x, u) are computed by different formulas (the paper's e/f functions
  // against a direct 2x2 mass-matrix solve); they agree to rounding: 1e-12 of the largest term.
  Eigen::MatrixXd A(5, 5), B(5, 2);
  Eigen::VectorXd f(5);
  std::uniform_real_distribution<double> volt(-100.0, 100.0);
  for (int trial = 0; trial < 2000; ++trial) {
    const Eigen::VectorXd x = RandomState();
    const Eigen::Vector2d u(volt(rng), volt(rng));
    model.Factorise(x, A, B);
    model.Dynamics(x, u, f);
    const Eigen::VectorXd sdc = A * x + B * u;
    const double scale = (A.cwiseAbs() * x.cwiseAbs() + B.cwiseAbs() * u.cwiseAbs()).maxCoeff();
    EXPECT_LE((sdc - f).cwiseAbs().maxCoeff(), 1e-12 * scale) << "x = " << x.transpose();
  }
}

// Every SDC offered (issue 20) factorises the same f: the test above for each, over the
// criterion's whole pitch range (+-135 deg), at the same 1e-12 of the largest term.
class TwrSdcFamilyTest : public ::testing::TestWithParam<const char*> {};

TEST_P(TwrSdcFamilyTest, ReproducesTheDynamics) {
  const TwrModel model(Ev3Spec().Resolve(), ParseTwrSdc(GetParam()));
  std::mt19937 rng(777);
  std::uniform_real_distribution<double> angle(-2.35, 2.35), rate(-150.0, 150.0),
      wheel(-50.0, 50.0), volt(-100.0, 100.0);
  Eigen::MatrixXd A(5, 5), B(5, 2);
  Eigen::VectorXd f(5), x(5);
  for (int trial = 0; trial < 2000; ++trial) {
    x << wheel(rng), rate(rng), angle(rng), rate(rng), wheel(rng);
    const Eigen::Vector2d u(volt(rng), volt(rng));
    model.Factorise(x, A, B);
    model.Dynamics(x, u, f);
    const Eigen::VectorXd sdc = A * x + B * u;
    const double scale = (A.cwiseAbs() * x.cwiseAbs() + B.cwiseAbs() * u.cwiseAbs()).maxCoeff();
    ASSERT_LE((sdc - f).cwiseAbs().maxCoeff(), 1e-12 * scale) << "x = " << x.transpose();
  }
}

INSTANTIATE_TEST_SUITE_P(Offered, TwrSdcFamilyTest,
                         ::testing::Values("paper", "pitch", "alpha:0.25", "alpha:0.5",
                                           "alpha:0.9"));

TEST(TwrSdc, FamilyIsAffineInAlphaAndItsEndsDiffer) {
  // A(alpha) = alpha A(paper) + (1 - alpha) A(pitch) to rounding (1e-14 of the entry), and the
  // two ends differ exactly where the centripetal terms sit: columns 3 and 4 of rows 2 and 4.
  const RobotParameters p = Ev3Spec().Resolve();
  const TwrModel paper(p), pitch(p, ParseTwrSdc("pitch")), mid(p, ParseTwrSdc("alpha:0.3"));
  Eigen::MatrixXd A1(5, 5), A0(5, 5), Am(5, 5), B1(5, 2), B0(5, 2), Bm(5, 2);
  Eigen::VectorXd x(5);
  x << 0.3, -1.0, 0.8, 4.0, 0.1;
  paper.Factorise(x, A1, B1);
  pitch.Factorise(x, A0, B0);
  mid.Factorise(x, Am, Bm);
  const Eigen::MatrixXd blend = 0.3 * A1 + 0.7 * A0;
  for (Eigen::Index i = 0; i < 5; ++i)
    for (Eigen::Index j = 0; j < 5; ++j)
      EXPECT_NEAR(Am(i, j), blend(i, j), 1e-14 * std::max(1.0, std::abs(blend(i, j))));
  EXPECT_EQ(B1, B0);
  EXPECT_EQ(B1, Bm);
  const Eigen::MatrixXd diff = (A1 - A0).cwiseAbs();
  for (Eigen::Index i = 0; i < 5; ++i)
    for (Eigen::Index j = 0; j < 5; ++j) {
      const bool centripetal = (i == 1 || i == 3) && (j == 2 || j == 3);
      if (centripetal)
        EXPECT_GT(diff(i, j), 1e-3) << i << "," << j;
      else
        EXPECT_EQ(diff(i, j), 0.0) << i << "," << j;
    }
}

TEST(TwrSdc, NamesRoundTripAndBadOnesAreRefused) {
  EXPECT_EQ(ParseTwrSdc("paper").alpha, 1.0);
  EXPECT_EQ(ParseTwrSdc("pitch").alpha, 0.0);
  EXPECT_EQ(ParseTwrSdc("alpha:0.25").alpha, 0.25);
  EXPECT_EQ(ParseTwrSdc("alpha:1").ToString(), "paper");
  for (double a : {0.0, 0.1, 1.0 / 3.0, 0.999, 1.0})
    EXPECT_EQ(ParseTwrSdc(TwrSdc{a}.ToString()).alpha, a) << a;
  for (const char* bad :
       {"", "Paper", "alpha:", "alpha:1.5", "alpha:-0.1", "alpha:nan", "alpha:0.5x", "beta:0.5"}) {
    try {
      ParseTwrSdc(bad);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "sdc") << bad;
    }
  }
  EXPECT_THROW(TwrModel(Ev3Spec().Resolve(), TwrSdc{2.0}), InputError);
}

TEST_F(TwrModelTest, SdcIsExactAtTinyPitch) {
  // x3 -> 0 is where e23/x3 would cancel badly without Sinc.
  Eigen::MatrixXd A(5, 5), B(5, 2);
  Eigen::VectorXd f(5), x(5);
  for (double x3 : {1e-9, -3e-6, 2e-5, 1e-4}) {
    x << 0.1, 0.2, x3, 0.3, 0.0;
    model.Factorise(x, A, B);
    model.Dynamics(x, Eigen::Vector2d(1.0, -2.0), f);
    const Eigen::VectorXd sdc = A * x + B * Eigen::Vector2d(1.0, -2.0);
    EXPECT_LE((sdc - f).norm(), 1e-13 * f.norm()) << "x3 = " << x3;
  }
}

TEST_F(TwrModelTest, ForceModelAgreesWithVoltageModelThroughTheMotorMap) {
  const RobotParameters p = Ev3Spec().Resolve();
  TwrForceModel force(p);
  Eigen::MatrixXd A(4, 4), B(4, 2);
  Eigen::VectorXd fv(5), ff(4);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::VectorXd x = RandomState();
    const Eigen::Vector2d v(3.0, -1.0);
    model.Dynamics(x, v, fv);
    const Eigen::Vector2d F = VoltagesToForces(p, x, v);
    force.Dynamics(x.head(4), F, ff);
    EXPECT_LE((fv.head(4) - ff).norm(), 1e-12 * std::max(1.0, ff.norm()));
    force.Factorise(x.head(4), A, B);
    EXPECT_LE((A * x.head(4) + B * F - ff).norm(), 1e-12 * std::max(1.0, ff.norm()));
  }
}

TEST_F(TwrModelTest, LinearisedModelIsTheJacobianAtTheOrigin) {
  // Central differences with h = 1e-6: truncation O(h^2) ~ 1e-12 and rounding ~ eps/h ~ 1e-10,
  // relative to the largest entry; 1e-7 leaves margin for both.
  Eigen::MatrixXd AL, BL, AJ, BJ;
  model.Linearised(AL, BL);
  LineariseNumerically(model, Eigen::VectorXd::Zero(5), Eigen::Vector2d::Zero(), AJ, BJ);
  EXPECT_LE((AL - AJ).cwiseAbs().maxCoeff(), 1e-7 * AL.cwiseAbs().maxCoeff());
  EXPECT_LE((BL - BJ).cwiseAbs().maxCoeff(), 1e-7 * BL.cwiseAbs().maxCoeff());
  // And the SDC matrices frozen at the origin are that same linearisation.
  Eigen::MatrixXd A0(5, 5), B0(5, 2);
  model.Factorise(Eigen::VectorXd::Zero(5), A0, B0);
  EXPECT_LE((A0 - AL).cwiseAbs().maxCoeff(), 1e-14 * AL.cwiseAbs().maxCoeff());
  EXPECT_LE((B0 - BL).cwiseAbs().maxCoeff(), 1e-14 * BL.cwiseAbs().maxCoeff());
}

TEST_F(TwrModelTest, UprightIsAnEquilibriumAndHangingIsToo) {
  Eigen::VectorXd f(5), x = Eigen::VectorXd::Zero(5);
  model.Dynamics(x, Eigen::Vector2d::Zero(), f);
  EXPECT_EQ(f.norm(), 0.0);
  x(2) = M_PI;  // hanging: sin(pi) ~ 1e-16, so f is at rounding level
  model.Dynamics(x, Eigen::Vector2d::Zero(), f);
  EXPECT_LT(f.norm(), 1e-13);
}

TEST_F(TwrModelTest, TiltForwardFallsForward) {
  // Positive pitch, no input: gravity accelerates the pitch further (x4' > 0).
  Eigen::VectorXd f(5), x = Eigen::VectorXd::Zero(5);
  x(2) = 0.1;
  model.Dynamics(x, Eigen::Vector2d::Zero(), f);
  EXPECT_GT(f(3), 0.0);
}

}  // namespace
}  // namespace nfoc
