// Section 4.3's saturation by state augmentation: Harrison's phi, the augmented SDC model, the
// two readings of Q_c, and the Riccati solver on the states the saturated runs reach.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "nfoc/control/clipped_controller.hpp"
#include "nfoc/control/lqr.hpp"
#include "nfoc/error.hpp"
#include "nfoc/model/saturation.hpp"
#include "nfoc/riccati/care.hpp"
#include "nfoc/riccati/care_multiprecision.hpp"
#include "nfoc/twr/model.hpp"
#include "nfoc/twr/scenario.hpp"

namespace nfoc {
namespace {

TEST(Harrison, ShapeLimitsAndContinuity) {
  const HarrisonSaturation sat(48.0);
  EXPECT_EQ(sat.Phi(0.0), 0.0);
  EXPECT_DOUBLE_EQ(sat.Phi(48.0), 48.0);
  EXPECT_DOUBLE_EQ(sat.Phi(1e9), 48.0);
  EXPECT_DOUBLE_EQ(sat.Phi(-1e9), -48.0);
  EXPECT_NEAR(sat.Phi(24.0), 48.0 * std::sin(M_PI / 4), 1e-12);
  // Continuous at +-lambda (value and, being a quarter sine, slope 0 on both sides).
  EXPECT_NEAR(sat.Phi(48.0 - 1e-9), 48.0, 1e-8);
  EXPECT_NEAR(sat.Slope(48.0 - 1e-6), 0.0, 1e-6);
  // phi(s)/s is pi/2 at 0, lambda/|s| beyond the limit, and agrees with phi(s)/s elsewhere.
  EXPECT_DOUBLE_EQ(sat.PhiOverS(0.0), M_PI / 2);
  for (double s : {1e-9, 0.3, 10.0, 47.9, 48.1, 1e6, -3.0, -1e12})
    EXPECT_NEAR(sat.PhiOverS(s), sat.Phi(s) / s, 1e-14 * std::abs(sat.Phi(s) / s)) << s;
  EXPECT_THROW(HarrisonSaturation(0.0), InputError);
}

TEST(AugmentedPlant, SdcReproducesTheAugmentedDynamics) {
  // A_c(x) x + B_c w = [f(x, phi(x6) (1,1)); w] to rounding, at random states that include
  // deep saturation (x6 up to 1e12).
  const TwrModel base(Ev3Spec().Resolve());
  const SaturationAugmentedPlant aug(base, 8.3, Eigen::Vector2d(1, 1));
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ang(-1.5, 1.5), rate(-50, 50), lg(-3, 12), sgn(-1, 1);
  Eigen::MatrixXd A(6, 6), B(6, 1);
  Eigen::VectorXd f(6), x(6), w(1);
  for (int i = 0; i < 1000; ++i) {
    x << rate(rng), rate(rng), ang(rng), rate(rng), rate(rng),
        (sgn(rng) < 0 ? -1 : 1) * std::pow(10.0, lg(rng));
    w << rate(rng) * 100;
    aug.Factorise(x, A, B);
    aug.Dynamics(x, w, f);
    const Eigen::VectorXd sdc = A * x + B * w;
    const double scale = (A.cwiseAbs() * x.cwiseAbs() + B.cwiseAbs() * w.cwiseAbs()).maxCoeff();
    EXPECT_LE((sdc - f).cwiseAbs().maxCoeff(), 1e-12 * scale) << x.transpose();
    // The plant sees phi(x6) on both motors, never more than lambda.
    Eigen::VectorXd v(2);
    aug.PhysicalInput(x, w, v);
    EXPECT_LE(v.cwiseAbs().maxCoeff(), 8.3);
    EXPECT_EQ(v(0), v(1));
  }
}

TEST(AugmentedPlant, AtTheOriginItIsTheJacobian) {
  const TwrModel base(Ev3Spec().Resolve());
  const SaturationAugmentedPlant aug(base, 48.0, Eigen::Vector2d(1, 1));
  Eigen::MatrixXd A(6, 6), B(6, 1), AJ, BJ;
  aug.Factorise(Eigen::VectorXd::Zero(6), A, B);
  LineariseNumerically(aug, Eigen::VectorXd::Zero(6), Eigen::VectorXd::Zero(1), AJ, BJ);
  // Central differences, h = 1e-6: see test_model.cpp for the 1e-7 margin.
  EXPECT_LE((A - AJ).cwiseAbs().maxCoeff(), 1e-7 * A.cwiseAbs().maxCoeff());
  EXPECT_LE((B - BJ).cwiseAbs().maxCoeff(), 1e-7);
}

TEST(QcReadings, PrintedAndEnergy) {
  const HarrisonSaturation sat(48.0);
  // Printed: 2 phi^2 R11, zero at x6 = 0, 2 lambda^2 R11 in saturation.
  EXPECT_EQ(AugmentedQ66(sat, 0.0, 10.0, QcReading::kPrinted), 0.0);
  EXPECT_DOUBLE_EQ(AugmentedQ66(sat, 1e9, 10.0, QcReading::kPrinted), 2 * 48.0 * 48.0 * 10.0);
  // Energy: q66 x6^2 = 2 R11 phi^2, i.e. the voltage cost u'Ru of both motors.
  for (double x6 : {0.5, 20.0, 100.0, 1e7}) {
    const double q = AugmentedQ66(sat, x6, 10.0, QcReading::kEnergy);
    EXPECT_NEAR(q * x6 * x6, 2 * 10.0 * sat.Phi(x6) * sat.Phi(x6), 1e-9 * q * x6 * x6);
  }
  EXPECT_THROW(ParseQcReading("typo"), InputError);
}

// The frozen 6-state problem of the 48 V robot (Eq. 17, Q_c printed) at pitch 1.2 rad, pitch
// rate 2 rad/s and the given x6: where the saturated runs go as x6 winds up.
struct AugmentedCareProblem {
  explicit AugmentedCareProblem(double x6) {
    const TwrModel base(Ev3Spec().Resolve());
    const SaturationAugmentedPlant aug(base, 48.0, Eigen::Vector2d(1, 1));
    Eigen::VectorXd x(6);
    x << 0.1, 0.5, 1.2, 2.0, 0.01, x6;
    aug.Factorise(x, A, B);
    Q.topLeftCorner(5, 5) = TwrWeights{}.Q.asDiagonal();
    Q(5, 5) = AugmentedQ66(HarrisonSaturation(48.0), x6, 10.0, QcReading::kPrinted);
  }
  Eigen::MatrixXd A = Eigen::MatrixXd(6, 6), B = Eigen::MatrixXd(6, 1);
  Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(6, 6);
  Eigen::MatrixXd R = Eigen::MatrixXd::Constant(1, 1, 1e-3);
};

TEST(AugmentedCare, SolvedWithSmallResidualWhereTheSaturatedRunsGo) {
  // The 48 V runs wind x6 up to 1e6 and beyond. Up to 1e6 the double solver must still give
  // the stabilising solution with a small residual (1e-10: the problem's condition grows like
  // x6, and this is what the solver reaches on this machine's LAPACK with margin).
  CareWorkspace ws(6, 1);
  for (double x6 : {1.0, 47.0, 100.0, 1e3, 1e4, 1e5, 1e6}) {
    const AugmentedCareProblem p(x6);
    const CareSummary s = SolveCare(p.A, p.B, p.Q, p.R, CareOptions{}, ws);
    ASSERT_TRUE(s.IsUsable()) << "x6 = " << x6 << ": " << s.BriefReport();
    EXPECT_LE(s.relative_residual, 1e-10) << x6;
    EXPECT_LT(s.spectral_abscissa, 0.0);
  }
}

TEST(AugmentedCare, BeyondDoubleItFailsWithACauseAndMultiprecisionCertifies) {
  // At x6 = 1e9 the Hamiltonian's slowest eigenvalues are within 1e-12 ||H|| of the imaginary
  // axis: double must refuse with a cause (never return garbage); MPFR at 192 bits certifies.
  const AugmentedCareProblem p(1e9);
  CareWorkspace ws(6, 1);
  const CareSummary s = SolveCare(p.A, p.B, p.Q, p.R, CareOptions{}, ws);
  EXPECT_FALSE(s.IsUsable());
  EXPECT_FALSE(s.message.empty());
  MultiprecisionCareSolver mp(6, 1);
  MultiprecisionCareOptions o;
  o.bits = 192;
  const MultiprecisionCareSummary& q = mp.Solve(p.A, p.B, p.Q, p.R, o);
  ASSERT_TRUE(q.IsUsable()) << q.message;
  EXPECT_LE(q.relative_residual, 1e-12);
  // P grows like x6^2 in its plant block: 1e9 squared is far beyond what double certified.
  EXPECT_GT(mp.P().cwiseAbs().maxCoeff(), 1e12);
}

TEST(MultiprecisionCare, AgreesWithDoubleWhereBothCertify) {
  // The linearised robot and the augmented one below the windup: double's Hamiltonian-Schur P
  // and the MPFR P agree to 1e-12 relative (double's forward error is about cond * eps, and the
  // condition of these problems is below 1e3, measured 2e-15 to 4e-13).
  const TwrModel model(Ev3Spec().Resolve());
  Eigen::MatrixXd A, B;
  model.Linearised(A, B);
  const Eigen::MatrixXd Q = TwrWeights{}.Q.asDiagonal(), R = TwrWeights{}.R.asDiagonal();
  CareWorkspace ws(5, 2);
  ASSERT_TRUE(SolveCare(A, B, Q, R, CareOptions{}, ws).IsUsable());
  MultiprecisionCareSolver mp5(5, 2);
  ASSERT_TRUE(mp5.Solve(A, B, Q, R, MultiprecisionCareOptions{}).IsUsable());
  EXPECT_LE((mp5.P() - ws.P).norm(), 1e-12 * ws.P.norm());
  // K = R^-1 B'P: cancellation in B'P lifts P's relative difference by up to ~10 (measured
  // 1.0e-12 here), hence 1e-11.
  EXPECT_LE((mp5.K() - ws.K).norm(), 1e-11 * ws.K.norm());
  CareWorkspace ws6(6, 1);
  for (double x6 : {1.0, 47.0, 1e3}) {
    const AugmentedCareProblem p(x6);
    ASSERT_TRUE(SolveCare(p.A, p.B, p.Q, p.R, CareOptions{}, ws6).IsUsable()) << x6;
    MultiprecisionCareSolver mp(6, 1);
    const MultiprecisionCareSummary& q = mp.Solve(p.A, p.B, p.Q, p.R, MultiprecisionCareOptions{});
    ASSERT_TRUE(q.IsUsable()) << x6 << ": " << q.message;
    EXPECT_LE((mp.P() - ws6.P).norm(), 1e-12 * ws6.P.norm()) << x6;
  }
}

TEST(Scenarios, SaturatedLocAndNfocKeepTheVoltageWithinTheLimit) {
  for (auto model : {SaturationModel::kAugmented, SaturationModel::kClip}) {
    TwrScenario s;
    s.controller = ControllerKind::kLoc;
    s.saturation_V = 8.3;
    s.saturation_model = model;
    CareSummary why;
    auto e = TwrExperiment::Build(s, &why);
    ASSERT_TRUE(e) << why.BriefReport();
    TwrRunOptions o;
    o.pitch_deg = 10.0;
    o.sim.dt = 1e-4;
    o.sim.duration = 2.0;
    const TwrRunResult r = e->Run(o);
    EXPECT_LE(r.metrics.peak_voltage_V, 8.3 + 1e-12) << ToString(model);
    EXPECT_GT(r.metrics.peak_voltage_V, 8.0) << "a 10 deg start should use the whole limit";
  }
}

TEST(Scenarios, UncertainPlantIsNotTheDesignPlant) {
  TwrScenario s;
  s.saturation_V = 48.0;
  s.plant = UncertainSpec(s.design);
  CareSummary why;
  auto e = TwrExperiment::Build(s, &why);
  ASSERT_TRUE(e);
  Eigen::MatrixXd Ad(6, 6), Bd(6, 1), Ap(6, 6), Bp(6, 1);
  const Eigen::VectorXd x = Eigen::VectorXd::Zero(6);
  e->design_plant().Factorise(x, Ad, Bd);
  e->plant().Factorise(x, Ap, Bp);
  EXPECT_GT((Ad - Ap).norm(), 1e-3 * Ad.norm());
}

}  // namespace
}  // namespace nfoc
