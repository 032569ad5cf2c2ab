#include "nfoc/control/discrete_lqr.hpp"

#include <cmath>
#include <complex>
#include <limits>

#include <fmt/format.h>
#include <unsupported/Eigen/MatrixFunctions>

#include "nfoc/error.hpp"

namespace nfoc {

void ZohDiscretise(const Eigen::Ref<const Eigen::MatrixXd>& A,
                   const Eigen::Ref<const Eigen::MatrixXd>& B, double T, Eigen::MatrixXd& Ad,
                   Eigen::MatrixXd& Bd) {
  const Eigen::Index n = A.rows(), m = B.cols();
  internal::RequireSize("A", A, n, n);
  internal::RequireSize("B", B, n, m);
  internal::RequireAllFinite("A", A);
  internal::RequireAllFinite("B", B);
  internal::RequirePositive("T", T);
  internal::RequireFinite("T", T);
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n + m, n + m);
  M.topLeftCorner(n, n) = A * T;
  M.topRightCorner(n, m) = B * T;
  // Eigen's Pade approximant with scaling and squaring.
  const Eigen::MatrixXd E = M.exp();
  Ad = E.topLeftCorner(n, n);
  Bd = E.topRightCorner(n, m);
}

DiscreteLqrResult DiscreteLqr(const Eigen::Ref<const Eigen::MatrixXd>& A,
                              const Eigen::Ref<const Eigen::MatrixXd>& B,
                              const Eigen::Ref<const Eigen::MatrixXd>& Q,
                              const Eigen::Ref<const Eigen::MatrixXd>& R, double T,
                              const DareOptions& options) {
  DiscreteLqrResult result;
  ZohDiscretise(A, B, T, result.Ad, result.Bd);
  DareSolution d = SolveDare(result.Ad, result.Bd, T * Q, T * R, options);
  result.summary = std::move(d.summary);
  if (result.summary.IsUsable()) {
    result.K = std::move(d.K);
    result.P = std::move(d.P);
  }
  return result;
}

CareSummary AsCareSummary(const DareSummary& dare, double T) {
  CareSummary s;
  s.origin = CareOrigin::kSlicotSb02od;
  switch (dare.status) {
    case DareStatus::kSuccess:
      s.status = CareStatus::kSuccess;
      break;
    case DareStatus::kNotSolved:
      s.status = CareStatus::kNotSolved;
      break;
    case DareStatus::kNonFiniteInput:
      s.status = CareStatus::kNonFiniteInput;
      break;
    case DareStatus::kRNotPositiveDefinite:
      s.status = CareStatus::kRNotPositiveDefinite;
      break;
    case DareStatus::kQNotSymmetric:
      s.status = CareStatus::kQNotSymmetric;
      break;
    case DareStatus::kUnitCircleEigenvalues:
      s.status = CareStatus::kImaginaryAxisEigenvalues;
      break;
    case DareStatus::kSingularSolutionBasis:
      s.status = CareStatus::kSingularSolutionBasis;
      break;
    case DareStatus::kInaccurate:
      s.status = CareStatus::kInaccurate;
      break;
    case DareStatus::kBackendFailure:
      s.status = CareStatus::kBackendFailure;
      break;
  }
  s.message = dare.IsUsable() ? std::string() : fmt::format("discrete LQR: {}", dare.message);
  s.relative_residual = dare.relative_residual;
  s.rcond = dare.rcond;
  s.closed_loop_eigenvalues.resize(dare.closed_loop_eigenvalues.size());
  s.spectral_abscissa = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < dare.closed_loop_eigenvalues.size(); ++i) {
    s.closed_loop_eigenvalues(i) = std::log(dare.closed_loop_eigenvalues(i)) / T;
    s.spectral_abscissa = std::max(s.spectral_abscissa, s.closed_loop_eigenvalues(i).real());
  }
  if (dare.closed_loop_eigenvalues.size() == 0) s.spectral_abscissa = 0.0;
  return s;
}

}  // namespace nfoc
