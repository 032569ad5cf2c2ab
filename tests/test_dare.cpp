// The DARE (SLICOT SB02OD, discrete mode) and the discrete LQR of a ZOH model: closed forms, an
// independent solver on the robot, and the T -> 0 limit of the continuous LQR.
#include <array>
#include <cmath>

#include <gtest/gtest.h>
#include <Eigen/LU>

#include "nfoc/control/discrete_lqr.hpp"
#include "nfoc/control/lqr.hpp"
#include "nfoc/error.hpp"
#include "nfoc/riccati/dare.hpp"
#include "nfoc/twr/model.hpp"

namespace nfoc {
namespace {

Eigen::MatrixXd M1(double v) {
  return Eigen::MatrixXd::Constant(1, 1, v);
}

TEST(Dare, ScalarMatchesTheClosedForm) {
  // x+ = a x + b u, cost q x^2 + r u^2: p = q + a^2 p r / (r + b^2 p), the positive root of
  // b^2 p^2 + (r - a^2 r - q b^2) p - q r = 0; k = a b p / (r + b^2 p). A few eps of p's scale.
  for (const auto& [a, b, q, r] :
       {std::array<double, 4>{2.0, 1.0, 1.0, 1.0}, std::array<double, 4>{0.5, 2.0, 3.0, 0.1},
        std::array<double, 4>{-1.5, 0.3, 0.0 + 1e-3, 4.0}}) {
    const double c = r - a * a * r - q * b * b;
    const double p = (-c + std::sqrt(c * c + 4.0 * b * b * q * r)) / (2.0 * b * b);
    const double k = a * b * p / (r + b * b * p);
    const DareSolution s = SolveDare(M1(a), M1(b), M1(q), M1(r));
    ASSERT_TRUE(s.summary.IsUsable()) << s.summary.BriefReport();
    EXPECT_NEAR(s.P(0, 0), p, 1e-13 * std::max(1.0, p)) << a << " " << b;
    EXPECT_NEAR(s.K(0, 0), k, 1e-13 * std::max(1.0, std::abs(k))) << a << " " << b;
    EXPECT_NEAR(std::abs(s.summary.closed_loop_eigenvalues(0)), std::abs(a - b * k), 1e-13);
    EXPECT_LT(s.summary.spectral_radius, 1.0);
    EXPECT_LT(s.summary.relative_residual, 1e-14);
  }
  // a = 2, b = q = r = 1: p = 2 + sqrt(5), k = 2 p / (1 + p).
  const DareSolution s = SolveDare(M1(2.0), M1(1.0), M1(1.0), M1(1.0));
  EXPECT_NEAR(s.P(0, 0), 2.0 + std::sqrt(5.0), 1e-14);
}

TEST(Dare, ReportsBadInputAsAStatus) {
  const Eigen::MatrixXd A = Eigen::MatrixXd::Identity(2, 2), B = Eigen::MatrixXd::Ones(2, 1);
  const Eigen::MatrixXd Q = Eigen::MatrixXd::Identity(2, 2);
  EXPECT_EQ(SolveDare(A, B, Q, M1(-1.0)).summary.status, DareStatus::kRNotPositiveDefinite);
  Eigen::MatrixXd Qn = Q;
  Qn(0, 1) = 1.0;
  EXPECT_EQ(SolveDare(A, B, Qn, M1(1.0)).summary.status, DareStatus::kQNotSymmetric);
  Qn = Q;
  Qn(1, 1) = std::nan("");
  EXPECT_EQ(SolveDare(A, B, Qn, M1(1.0)).summary.status, DareStatus::kNonFiniteInput);
  // An unstable mode B cannot reach: x2+ = 2 x2 whatever u.
  const Eigen::MatrixXd Au = (Eigen::MatrixXd(2, 2) << 0.5, 0, 0, 2).finished();
  const Eigen::MatrixXd Bu = (Eigen::MatrixXd(2, 1) << 1, 0).finished();
  const DareSummary s = SolveDare(Au, Bu, Q, M1(1.0)).summary;
  EXPECT_FALSE(s.IsUsable());
  EXPECT_FALSE(s.BriefReport().empty());
  EXPECT_THROW(SolveDare(A, B, Eigen::MatrixXd::Identity(3, 3), M1(1.0)), InputError);
}

TEST(Zoh, ScalarAndDoubleIntegratorMatchTheClosedForm) {
  // x' = a x + b u: Ad = e^{aT}, Bd = (e^{aT} - 1) b / a. Double integrator: Ad = [1 T; 0 1],
  // Bd = [T^2/2; T]. Pade with scaling and squaring: a few eps.
  Eigen::MatrixXd Ad, Bd;
  const double a = -3.0, b = 2.0, T = 0.04;
  ZohDiscretise(M1(a), M1(b), T, Ad, Bd);
  EXPECT_NEAR(Ad(0, 0), std::exp(a * T), 1e-15);
  EXPECT_NEAR(Bd(0, 0), (std::exp(a * T) - 1.0) * b / a, 1e-15);
  const Eigen::MatrixXd A = (Eigen::MatrixXd(2, 2) << 0, 1, 0, 0).finished();
  const Eigen::MatrixXd B = (Eigen::MatrixXd(2, 1) << 0, 1).finished();
  ZohDiscretise(A, B, T, Ad, Bd);
  EXPECT_NEAR((Ad - (Eigen::MatrixXd(2, 2) << 1, T, 0, 1).finished()).norm(), 0.0, 1e-15);
  EXPECT_NEAR((Bd - (Eigen::MatrixXd(2, 1) << T * T / 2, T).finished()).norm(), 0.0, 1e-15);
  EXPECT_THROW(ZohDiscretise(A, B, 0.0, Ad, Bd), InputError);
  EXPECT_THROW(ZohDiscretise(A, B, std::nan(""), Ad, Bd), InputError);
}

// The structure-preserving doubling algorithm (Chu, Fan, Lin 2005), an independent DARE solver:
// H_k -> P quadratically for a stabilisable, detectable pair.
Eigen::MatrixXd DoublingDare(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                             const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R) {
  const Eigen::Index n = A.rows();
  const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(n, n);
  Eigen::MatrixXd Ak = A, G = B * R.inverse() * B.transpose(), H = Q;
  for (int k = 0; k < 60; ++k) {
    const Eigen::PartialPivLU<Eigen::MatrixXd> W(I + G * H);
    const Eigen::MatrixXd WA = W.solve(Ak), WG = W.solve(G);
    const Eigen::MatrixXd Hn = H + Ak.transpose() * H * WA;
    G = G + Ak * WG * Ak.transpose();
    Ak = Ak * WA;
    const double change = (Hn - H).norm() / Hn.norm();
    H = 0.5 * (Hn + Hn.transpose());
    if (change < 1e-16) break;
  }
  return H;
}

class RobotDlqr : public ::testing::Test {
 protected:
  TwrModel model{Ev3Spec().Resolve()};
  Eigen::MatrixXd A, B;
  const Eigen::MatrixXd Q = (Eigen::VectorXd(5) << 20, 1, 1, 1, 5).finished().asDiagonal();
  const Eigen::MatrixXd R = Eigen::Vector2d(10, 10).asDiagonal();
  void SetUp() override { model.Linearised(A, B); }
};

TEST_F(RobotDlqr, SlicotAgreesWithAnIndependentDoublingSolver) {
  // The EV3's linearised model sampled at 1, 4 (its loop) and 16 ms. The two solvers share no
  // code. As T shrinks the eigenvalues of Ad crowd z = 1 and the DARE's condition grows like
  // 1/T: the solvers measured 3e-10 apart at 1 ms (5e-11 at 4 ms), SB02OD's residual 1.8e-12.
  // The bounds leave a factor 30-50 for other LAPACK builds; a wrong P (or K from the wrong
  // formula) is off at 1e-3 or more.
  for (double T : {1e-3, 4e-3, 16e-3}) {
    const DiscreteLqrResult d = DiscreteLqr(A, B, Q, R, T);
    ASSERT_TRUE(d.summary.IsUsable()) << d.summary.BriefReport();
    EXPECT_LT(d.summary.relative_residual, 1e-10) << T;
    EXPECT_LT(d.summary.spectral_radius, 1.0) << T;
    const Eigen::MatrixXd P = DoublingDare(d.Ad, d.Bd, T * Q, T * R);
    const double rel = (d.P - P).norm() / P.norm();
    EXPECT_LT(rel, 1e-8) << "T = " << T;
  }
}

TEST_F(RobotDlqr, DiscreteGainTendsToTheContinuousOneAsThePeriodShrinks) {
  // The discrete LQR of the ZOH model differs from the continuous gain by O(T): measured
  // 4.9e-2, 1.3e-2 and 1.35e-3 (relative, Frobenius) at 4, 1 and 0.1 ms. The ratios bracket
  // first order; the last bound has a factor 2 over its measurement.
  const LqrResult c = Lqr(A, B, Q, R);
  ASSERT_TRUE(c.summary.IsUsable());
  auto gap = [&](double T) {
    const DiscreteLqrResult d = DiscreteLqr(A, B, Q, R, T);
    EXPECT_TRUE(d.summary.IsUsable()) << d.summary.BriefReport();
    return (d.K - c.K).norm() / c.K.norm();
  };
  const double g4 = gap(4e-3), g1 = gap(1e-3), g01 = gap(1e-4);
  EXPECT_GT(g4 / g1, 3.0);  // ~4 for first order
  EXPECT_LT(g4 / g1, 5.0);
  EXPECT_GT(g1 / g01, 8.0);  // ~10
  EXPECT_LT(g1 / g01, 12.0);
  EXPECT_LT(g01, 3e-3);
  // The DARE design's poles, as continuous equivalents, are stable.
  const DiscreteLqrResult d = DiscreteLqr(A, B, Q, R, 4e-3);
  const CareSummary s = AsCareSummary(d.summary, 4e-3);
  EXPECT_TRUE(s.IsUsable());
  EXPECT_LT(s.spectral_abscissa, 0.0);
  EXPECT_EQ(s.closed_loop_eigenvalues.size(), 5);
}

}  // namespace
}  // namespace nfoc
