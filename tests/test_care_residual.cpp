// The residual SolveCare reports is the residual of the P it returns, on the caller's A, B, Q, R:
// not of a scaled or balanced copy, and not of an earlier iterate. Checked on seeded random
// problems n = 2..60, well scaled and badly scaled (states in units 1e6 or 1e12 apart), against
// a recomputation in long double by the plain formula.
//
// Tolerance: within a factor 2, or both at rounding level (below 1e-15 = 4.5 eps, where the
// double evaluation's own rounding, a few eps relative to the same denominator, is the whole
// value).
#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include <gtest/gtest.h>
#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "nfoc/riccati/care.hpp"

namespace nfoc {
namespace {

using Eigen::MatrixXd;
using MatrixLd = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;

// ||A'P + PA - P B R^-1 B' P + Q||_F / (2 ||A'P||_F + ||PGP||_F + ||Q||_F), in long double.
double Recomputed(const MatrixXd& A, const MatrixXd& B, const MatrixXd& Q, const MatrixXd& R,
                  const MatrixXd& P) {
  const MatrixLd a = A.cast<long double>(), b = B.cast<long double>(), q = Q.cast<long double>(),
                 r = R.cast<long double>(), p = P.cast<long double>();
  const MatrixLd BtP = b.transpose() * p;
  const MatrixLd PGP = BtP.transpose() * r.llt().solve(BtP);
  const MatrixLd AtP = a.transpose() * p;
  const MatrixLd res = AtP + AtP.transpose() - PGP + q;
  return static_cast<double>(res.norm() / (2 * AtP.norm() + PGP.norm() + q.norm()));
}

struct Problem {
  MatrixXd A, B, Q, R;
};

// Random A, B, C (Q = C'C) in units x = D x~ with D's diagonal spread over 10^spread.
Problem Random(int n, double spread, std::mt19937& rng) {
  std::normal_distribution<double> N;
  const int m = 1 + n / 3;
  Problem p;
  MatrixXd A(n, n), B(n, m), C(n, n);
  for (MatrixXd* M : {&A, &B, &C})
    for (Eigen::Index i = 0; i < M->size(); ++i) M->data()[i] = N(rng);
  Eigen::VectorXd d(n);
  for (int i = 0; i < n; ++i) d(i) = std::pow(10.0, spread * (i / double(n) - 0.5));
  p.A = d.asDiagonal() * A * d.cwiseInverse().asDiagonal();
  p.B = d.asDiagonal() * B;
  p.Q = d.cwiseInverse().asDiagonal() * (C.transpose() * C) * d.cwiseInverse().asDiagonal();
  p.Q = 0.5 * (p.Q + p.Q.transpose());
  p.R = MatrixXd::Identity(m, m);
  return p;
}

TEST(CareResidual, ReportedIsTheReturnedPsOnTheCallersProblem) {
  std::mt19937 rng(20261220);
  int checked = 0;
  for (double spread : {0.0, 6.0, 12.0}) {
    for (int n = 2; n <= 60; n += (n < 10 ? 1 : 7)) {
      const Problem p = Random(n, spread, rng);
      for (CareMethod method : {CareMethod::kHamiltonianSchur, CareMethod::kSlicotSb02od}) {
        CareOptions options;
        options.method = method;
        CareWorkspace ws(n, p.B.cols());
        const CareSummary s = SolveCare(p.A, p.B, p.Q, p.R, options, ws);
        const std::string where = std::string(ToString(method)) + " n=" + std::to_string(n) +
                                  " spread 1e" + std::to_string(static_cast<int>(spread)) + ": " +
                                  s.BriefReport();
        // Ours solves every one of these; SB02OD fails some of the badly scaled ones.
        if (method == CareMethod::kHamiltonianSchur) {
          ASSERT_TRUE(s.IsUsable()) << where;
        }
        if (!s.IsUsable()) continue;
        const double recomputed = Recomputed(p.A, p.B, p.Q, p.R, ws.P);
        const double reported = s.relative_residual;
        EXPECT_TRUE(std::max(reported, recomputed) <= 1e-15 ||
                    (reported <= 2 * recomputed && recomputed <= 2 * reported))
            << where << ": recomputed " << recomputed;
        ++checked;
      }
    }
  }
  EXPECT_GE(checked, 40);
}

}  // namespace
}  // namespace nfoc
