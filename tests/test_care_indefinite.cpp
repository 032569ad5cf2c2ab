// CAREs with an indefinite Q (H-infinity-type problems; a PSD Q with eigenvalues made slightly
// negative by rounding). A stabilising solution exists exactly when the Hamiltonian has no
// eigenvalue on the imaginary axis and its stable subspace is a graph; then every entry point
// must return it, and otherwise refuse with the status that says why.
//
// Tolerances: the problems are small and well conditioned (Hamiltonian eigenvalues of order one,
// away from the axis), so a backward-stable solve reproduces the closed form to a few tens of
// ulps: 1e-13 relative leaves room and still catches a wrong root.
#include <cmath>
#include <string>

#include <gtest/gtest.h>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/model/linear_plant.hpp"
#include "nfoc/riccati/care.hpp"
#include "nfoc/riccati/care_general.hpp"

namespace nfoc {
namespace {

using Eigen::MatrixXd;

constexpr double kTol = 1e-13;

class IndefiniteQ : public ::testing::TestWithParam<CareMethod> {};

INSTANTIATE_TEST_SUITE_P(BothMethods, IndefiniteQ,
                         ::testing::Values(CareMethod::kHamiltonianSchur,
                                           CareMethod::kSlicotSb02od),
                         [](const auto& info) {
                           return info.param == CareMethod::kHamiltonianSchur ? "Schur" : "Slicot";
                         });

CareSummary Solve(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
                  CareMethod method, MatrixXd* P = nullptr) {
  CareOptions options;
  options.method = method;
  CareWorkspace ws(A.rows(), B.cols());
  const CareSummary s = SolveCare(A, B, Q, R, options, ws);
  if (P != nullptr) *P = ws.P;
  return s;
}

MatrixXd Scalar(double v) {
  return MatrixXd::Constant(1, 1, v);
}

// 2 a p - b^2 p^2 / r + q = 0 has the stabilising root p = r (a + s) / b^2, s = sqrt(a^2 + b^2
// q / r), closed loop a - b^2 p / r = -s: it exists exactly when a^2 r + b^2 q > 0, whatever q's
// sign.
double ScalarSolution(double a, double b, double q, double r) {
  return r * (a + std::sqrt(a * a + b * b * q / r)) / (b * b);
}

TEST_P(IndefiniteQ, ScalarWithNegativeQ) {
  struct Case {
    double a, b, q, r;
  };
  // q < 0 in each: an unstable plant (p > 0), a stable one whose p is negative, and one with
  // b, r away from one.
  for (const Case& c : {Case{1, 1, -0.5, 1}, Case{-2, 1, -3, 1}, Case{0.5, 2, -0.1, 3}}) {
    ASSERT_GT(c.a * c.a * c.r + c.b * c.b * c.q, 0.0);
    MatrixXd P;
    const CareSummary s = Solve(Scalar(c.a), Scalar(c.b), Scalar(c.q), Scalar(c.r), GetParam(), &P);
    const std::string where = "a=" + std::to_string(c.a) + " q=" + std::to_string(c.q);
    ASSERT_EQ(s.status, CareStatus::kSuccess) << where << ": " << s.BriefReport();
    const double p = ScalarSolution(c.a, c.b, c.q, c.r);
    EXPECT_NEAR(P(0, 0), p, kTol * std::abs(p)) << where;
    EXPECT_NEAR(s.spectral_abscissa, c.a - c.b * c.b * p / c.r, 1e-12) << where;
  }
}

// q < -a^2 r / b^2: the Hamiltonian's eigenvalues +-sqrt(a^2 + b^2 q / r) are imaginary. No
// stabilising solution: refused, saying why. At q = -a^2 r / b^2 they are a double zero (a Jordan
// block), which rounding splits by about sqrt(eps): refused once the tolerance is at that level
// (as for CAREX 2.5 at eps = 0).
TEST_P(IndefiniteQ, ScalarWithoutStabilisingSolutionIsRefused) {
  for (double q : {-2.0, -1.0, -100.0}) {
    CareOptions options;
    options.method = GetParam();
    if (q == -1.0) options.imaginary_axis_tolerance = 1e-7;
    CareWorkspace ws(1, 1);
    const CareSummary s = SolveCare(Scalar(1), Scalar(1), Scalar(q), Scalar(1), options, ws);
    EXPECT_EQ(s.status, CareStatus::kImaginaryAxisEigenvalues)
        << "q=" << q << ": " << s.BriefReport();
    EXPECT_NE(s.message.find("imaginary axis"), std::string::npos) << s.message;
    EXPECT_FALSE(s.IsUsable());
  }
}

// A 2 x 2 problem built around an indefinite X: Q = -(A'X + XA - X G X) with A - G X Hurwitz, so
// X is the stabilising solution (it is unique). The Q this gives is indefinite (checked).
struct TwoByTwo {
  MatrixXd A, B, Q, R, X;
};

TwoByTwo Indefinite2x2() {
  TwoByTwo p;
  p.A = (MatrixXd(2, 2) << 0, 1, -2, -3).finished();
  p.B = MatrixXd::Identity(2, 2);
  p.R = MatrixXd::Identity(2, 2);
  p.X = (MatrixXd(2, 2) << -0.5, 0.2, 0.2, 0.3).finished();
  p.Q = -(p.A.transpose() * p.X + p.X * p.A - p.X * p.X);
  p.Q = 0.5 * (p.Q + p.Q.transpose());
  return p;
}

TEST_P(IndefiniteQ, TwoByTwoWithKnownSolution) {
  const TwoByTwo p = Indefinite2x2();
  const Eigen::Vector2d q_eig = Eigen::SelfAdjointEigenSolver<MatrixXd>(p.Q).eigenvalues();
  ASSERT_LT(q_eig(0), 0.0);
  ASSERT_GT(q_eig(1), 0.0);
  ASSERT_LT(Eigen::EigenSolver<MatrixXd>(p.A - p.X).eigenvalues().real().maxCoeff(), 0.0);
  MatrixXd P;
  const CareSummary s = Solve(p.A, p.B, p.Q, p.R, GetParam(), &P);
  ASSERT_EQ(s.status, CareStatus::kSuccess) << s.BriefReport();
  EXPECT_LE((P - p.X).norm(), kTol * p.X.norm()) << P;
  EXPECT_LE(s.relative_residual, 1e-14);
}

// Two decoupled scalar problems, the second without a stabilising solution (q = -2 < -a^2).
TEST_P(IndefiniteQ, TwoByTwoWithoutStabilisingSolutionIsRefused) {
  const MatrixXd A = MatrixXd::Identity(2, 2), B = MatrixXd::Identity(2, 2),
                 R = MatrixXd::Identity(2, 2);
  const MatrixXd Q = (MatrixXd(2, 2) << -0.5, 0, 0, -2).finished();
  const CareSummary s = Solve(A, B, Q, R, GetParam());
  EXPECT_EQ(s.status, CareStatus::kImaginaryAxisEigenvalues) << s.BriefReport();
}

// The general form: S and E move the indefinite part around, X is the same.
// With E = 2I and S: E'XA + A'XE - (E'XB + S) R^-1 (B'XE + S') + Q = 0 is solved by X = P / 4
// when A, B are the reduced problem's scaled back: A = 2 (A_r + B_r R^-1 S'), B = 2 B_r, and
// Q = Q_r + S R^-1 S'.
TEST(IndefiniteQGeneral, CrossTermAndDescriptor) {
  const TwoByTwo r = Indefinite2x2();
  const MatrixXd S = (MatrixXd(2, 2) << 0.3, -0.1, 0.2, 0.4).finished();
  const MatrixXd E = 2.0 * MatrixXd::Identity(2, 2);
  const MatrixXd A = E * (r.A + r.B * r.R.inverse() * S.transpose());
  const MatrixXd B = E * r.B;
  const MatrixXd Q = r.Q + S * r.R.inverse() * S.transpose();
  const GeneralCareResult g = SolveGeneralCare(A, B, Q, r.R, S, E);
  ASSERT_EQ(g.summary.status, CareStatus::kSuccess) << g.summary.BriefReport();
  const MatrixXd X = r.X / 4.0;  // E^-T P E^-1
  EXPECT_LE((g.X - X).norm(), kTol * X.norm()) << g.X;
  EXPECT_LE(g.summary.relative_residual, 1e-14);
}

// The controller's warm paths certify the closed loop with P > 0 (a Lyapunov function), which an
// indefinite Q's stabilising P need not satisfy: they must fall back to the reference solve, not
// certify or return another P. Scalar a = -2, q = -3: P = -1.
TEST(IndefiniteQController, WarmPathsFallBackRatherThanCertify) {
  const LinearPlant plant(Scalar(-2), Scalar(1));
  NfocController c(plant, Scalar(-3), Scalar(1));
  for (int k = 0; k < 5; ++k) {
    const CareSummary& s = c.UpdateGain(Eigen::VectorXd::Constant(1, 0.1 * k));
    ASSERT_TRUE(s.IsUsable()) << "update " << k << ": " << s.BriefReport();
    EXPECT_NEAR(c.riccati_solution()(0, 0), -1.0, kTol) << "update " << k;
    EXPECT_NEAR(c.gain()(0, 0), -1.0, kTol) << "update " << k;
  }
}

}  // namespace
}  // namespace nfoc
