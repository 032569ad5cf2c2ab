// Tests of the general CARE E'XA + A'XE - (E'XB + S) R^-1 (B'XE + S') + Q = 0
// (include/nfoc/riccati/care_general.hpp), the form python-control's care() solves.
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "nfoc/error.hpp"
#include "nfoc/riccati/care.hpp"
#include "nfoc/riccati/care_general.hpp"

namespace nfoc {
namespace {

using Eigen::MatrixXd;

// Scalar case with a closed form: with y = e x the equation is
// -(b^2/r) y^2 + (2a - 2bs/r) y + q - s^2/r = 0. For a = b = q = r = 1, s = 0.5, e = 2 the roots
// are y = 1.5 (g = (b y + s)/r = 2, closed loop (a - b g)/e = -0.5) and y = -0.5 (g = 0, unstable).
TEST(GeneralCare, ScalarClosedForm) {
  const MatrixXd one = MatrixXd::Ones(1, 1);
  const GeneralCareResult r = SolveGeneralCare(one, one, one, one, 0.5 * one, 2.0 * one);
  ASSERT_TRUE(r.summary.IsUsable()) << r.summary.BriefReport();
  // A few eps of a well-conditioned scalar problem (the reduction adds two divisions by e).
  EXPECT_NEAR(r.X(0, 0), 0.75, 1e-14);
  EXPECT_NEAR(r.G(0, 0), 2.0, 1e-14);
  EXPECT_NEAR(r.summary.closed_loop_eigenvalues(0).real(), -0.5, 1e-14);
}

// Without S and E it is SolveCare, bit for bit: no reduction is applied.
TEST(GeneralCare, WithoutSAndEIsSolveCare) {
  MatrixXd A(2, 2), B(2, 1);
  A << 0, 1, 2, -1;
  B << 0, 1;
  const MatrixXd Q = MatrixXd::Identity(2, 2), R = MatrixXd::Ones(1, 1), none(0, 0);
  const GeneralCareResult g = SolveGeneralCare(A, B, Q, R, none, none);
  CareWorkspace ws(2, 1);
  const CareSummary s = SolveCare(A, B, Q, R, {}, ws);
  ASSERT_TRUE(g.summary.IsUsable());
  ASSERT_TRUE(s.IsUsable());
  EXPECT_EQ(g.X, ws.P);
  EXPECT_EQ(g.G, ws.K);
}

// Random problems with S and a well-conditioned E: the general residual is a small multiple of
// eps. The solver's own residual is below 1e-12; the test's recomputation (through R^-1 and
// unfactored products, a normalisation without the cross term) reaches 1.6e-12 on trial 10, so
// it is held to 1e-11 (kappa(E) <= ~10 times the reduction's rounding). The generalised
// closed-loop eigenvalues are those of E^-1 (A - BG), all stable.
TEST(GeneralCare, RandomWithCrossTermAndDescriptor) {
  std::mt19937 rng(7);
  std::normal_distribution<double> normal;
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 2 + trial % 5, m = 1 + trial % 2;
    const MatrixXd A = MatrixXd::NullaryExpr(n, n, [&] { return normal(rng); });
    const MatrixXd B = MatrixXd::NullaryExpr(n, m, [&] { return normal(rng); });
    const MatrixXd C = MatrixXd::NullaryExpr(n, n, [&] { return normal(rng); });
    const MatrixXd S = 0.1 * MatrixXd::NullaryExpr(n, m, [&] { return normal(rng); });
    const MatrixXd E =
        MatrixXd::Identity(n, n) + 0.2 * MatrixXd::NullaryExpr(n, n, [&] { return normal(rng); });
    // Q - S R^-1 S' stays positive definite: Q = C'C + I, R = I, |S| small.
    const MatrixXd Q = C.transpose() * C + MatrixXd::Identity(n, n);
    const MatrixXd R = MatrixXd::Identity(m, m);
    const GeneralCareResult r = SolveGeneralCare(A, B, Q, R, S, E);
    ASSERT_TRUE(r.summary.IsUsable()) << "trial " << trial << ": " << r.summary.BriefReport();
    const MatrixXd res =
        E.transpose() * r.X * A + A.transpose() * r.X * E -
        (E.transpose() * r.X * B + S) * R.inverse() * (B.transpose() * r.X * E + S.transpose()) + Q;
    EXPECT_LT(res.norm() / (Q.norm() + (A.transpose() * r.X * E).norm()), 1e-11) << trial;
    EXPECT_LT(r.summary.relative_residual, 1e-12) << trial;
    EXPECT_LT((r.X - r.X.transpose()).norm(), 1e-12 * r.X.norm()) << trial;
    const MatrixXd G = R.inverse() * (B.transpose() * r.X * E + S.transpose());
    EXPECT_LT((G - r.G).norm(), 1e-10 * std::max(1.0, G.norm())) << trial;
    Eigen::EigenSolver<MatrixXd> es(E.inverse() * (A - B * r.G));
    EXPECT_LT(es.eigenvalues().real().maxCoeff(), 0.0) << trial;
  }
}

TEST(GeneralCare, BadInputNamesTheArgument) {
  const MatrixXd A = MatrixXd::Identity(2, 2), B = MatrixXd::Ones(2, 1);
  const MatrixXd Q = MatrixXd::Identity(2, 2), R = MatrixXd::Ones(1, 1), none(0, 0);
  try {
    SolveGeneralCare(A, B, Q, R, MatrixXd::Ones(3, 1), none);
    FAIL() << "a 3 x 1 S was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "S");
  }
  try {
    SolveGeneralCare(A, B, Q, R, none, MatrixXd::Ones(2, 2));  // rank 1
    FAIL() << "a singular E was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "E");
  }
  MatrixXd S = MatrixXd::Zero(2, 1);
  S(1, 0) = NAN;
  EXPECT_EQ(SolveGeneralCare(A, B, Q, R, S, none).summary.status, CareStatus::kNonFiniteInput);
}

// An uncontrollable unstable mode stays a status, whatever S and E do to the reduced problem.
TEST(GeneralCare, UnstabilisableIsAStatus) {
  MatrixXd A(2, 2), B(2, 1);
  A << 1, 0, 0, -1;
  B << 0, 1;
  const MatrixXd Q = MatrixXd::Identity(2, 2), R = MatrixXd::Ones(1, 1);
  const GeneralCareResult r = SolveGeneralCare(A, B, Q, R, 0.1 * B, 2.0 * Q);
  EXPECT_EQ(r.summary.status, CareStatus::kNotStabilisable) << r.summary.BriefReport();
}

// The residual of the returned X on the caller's own equation, recomputed here independently in
// long double (R^-1 by LU, unfactored products), on seeded problems whose E and R span six
// decades each: there the reduction to SolveCare's form rounds A_r by kappa(E) eps, so the
// reduced problem's residual says little about X's. The reported residual must be X's, within a
// factor of 2 (the summation order differs; long double's 11 extra bits keep both sums' rounding
// far below a residual of 1e-16 or more), with and without the refinement on the general
// equation, and the refinement must not leave X worse than the reduction did.
TEST(GeneralCare, ReportedResidualIsTheReturnedXsOnIllScaledProblems) {
  using LongMat = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
  const auto true_residual = [](const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q,
                                const MatrixXd& R, const MatrixXd& S, const MatrixXd& E,
                                const MatrixXd& X) {
    const LongMat Al = A.cast<long double>(), Bl = B.cast<long double>(),
                  Ql = Q.cast<long double>(), Sl = S.cast<long double>(),
                  El = E.cast<long double>(), Xl = X.cast<long double>();
    const LongMat Rinv = R.cast<long double>().fullPivLu().inverse();
    const LongMat EXA = El.transpose() * Xl * Al, AXE = Al.transpose() * Xl * El;
    const LongMat cross =
        (El.transpose() * Xl * Bl + Sl) * Rinv * (Bl.transpose() * Xl * El + Sl.transpose());
    const LongMat res = EXA + AXE - cross + Ql;
    return static_cast<double>(res.norm() / (EXA.norm() + AXE.norm() + cross.norm() + Ql.norm()));
  };
  std::mt19937 rng(20261221);
  std::normal_distribution<double> normal;
  std::uniform_real_distribution<double> decade(-3.0, 3.0);
  for (int trial = 0; trial < 12; ++trial) {
    const int n = 4 + trial % 5, m = 1 + trial % 3;
    const auto random = [&](int r, int c) {
      return MatrixXd(MatrixXd::NullaryExpr(r, c, [&] { return normal(rng); }));
    };
    const auto scales = [&](int k) {
      return Eigen::VectorXd(
          Eigen::VectorXd::NullaryExpr(k, [&] { return std::pow(10.0, decade(rng)); }));
    };
    const MatrixXd A = random(n, n), B = random(n, m), C = random(n, n);
    const MatrixXd E = scales(n).asDiagonal() * (MatrixXd::Identity(n, n) + 0.2 * random(n, n)) *
                       scales(n).asDiagonal();
    const Eigen::VectorXd r = scales(m);
    const MatrixXd R = r.asDiagonal();
    // Q - S R^-1 S' stays positive definite: Q = C'C + I and S = 0.1 L R^(1/2), |L| ~ 1.
    const MatrixXd S = 0.1 * random(n, m) * r.cwiseSqrt().asDiagonal() / std::sqrt(double(n));
    const MatrixXd Q = C.transpose() * C + MatrixXd::Identity(n, n);
    CareOptions unrefined;
    unrefined.max_adaptive_refinement_steps = 0;
    const GeneralCareResult g0 = SolveGeneralCare(A, B, Q, R, S, E, unrefined);
    const GeneralCareResult g = SolveGeneralCare(A, B, Q, R, S, E);
    ASSERT_TRUE(g.summary.IsUsable()) << "trial " << trial << ": " << g.summary.BriefReport();
    // Without refinement the reduced solve may itself be refused (kInaccurate on A_r): then it
    // returns no X, and only the refined one is checked.
    const bool unrefined_x = g0.X.size() != 0;
    for (const GeneralCareResult* x : {&g0, &g}) {
      if (x->X.size() == 0) continue;
      const double reported = x->summary.relative_residual,
                   actual = true_residual(A, B, Q, R, S, E, x->X);
      EXPECT_GT(reported, 0.0) << trial;
      EXPECT_LE(reported, 2.0 * actual) << "trial " << trial << (x == &g ? "" : " unrefined");
      EXPECT_GE(reported, 0.5 * actual) << "trial " << trial << (x == &g ? "" : " unrefined");
    }
    if (unrefined_x) {
      EXPECT_LE(g.summary.relative_residual, g0.summary.relative_residual) << trial;
    }
    // Refined to the adaptive threshold (1e-12), within a factor 10 for the last step's
    // rounding; with no refinement at all some trials stay near 1e-9.
    EXPECT_LT(g.summary.relative_residual, 1e-11) << trial;
    // G is the returned X's: R^-1 (B'XE + S'), to rounding of that product (cond(R) <= 1e6).
    const MatrixXd G = R.inverse() * (B.transpose() * g.X * E + S.transpose());
    EXPECT_LT((G - g.G).norm(), 1e-8 * G.norm()) << trial;
  }
}

}  // namespace
}  // namespace nfoc
