#include "nfoc/riccati/dare.hpp"

#include <algorithm>
#include <vector>

#include <fmt/format.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "care_internal.hpp"
#include "lapack.hpp"
#include "nfoc/error.hpp"

namespace nfoc {

const char* ToString(DareStatus status) {
  switch (status) {
    case DareStatus::kSuccess:
      return "success";
    case DareStatus::kNotSolved:
      return "not_solved";
    case DareStatus::kNonFiniteInput:
      return "non_finite_input";
    case DareStatus::kRNotPositiveDefinite:
      return "r_not_positive_definite";
    case DareStatus::kQNotSymmetric:
      return "q_not_symmetric";
    case DareStatus::kUnitCircleEigenvalues:
      return "unit_circle_eigenvalues";
    case DareStatus::kSingularSolutionBasis:
      return "singular_solution_basis";
    case DareStatus::kInaccurate:
      return "inaccurate";
    case DareStatus::kBackendFailure:
      return "backend_failure";
  }
  return "unknown";
}

DareStatus ParseDareStatus(std::string_view name, std::string_view field) {
  return internal::ParseName(
      name, field,
      {DareStatus::kSuccess, DareStatus::kNotSolved, DareStatus::kNonFiniteInput,
       DareStatus::kRNotPositiveDefinite, DareStatus::kQNotSymmetric,
       DareStatus::kUnitCircleEigenvalues, DareStatus::kSingularSolutionBasis,
       DareStatus::kInaccurate, DareStatus::kBackendFailure});
}

bool DareOptions::IsValid(std::string* why) const {
  if (residual_tolerance > 0.0 && residual_tolerance <= 1.0) return true;
  if (why) *why = fmt::format("residual_tolerance must be in (0, 1], got {}", residual_tolerance);
  return false;
}

void DareOptions::Validate() const {
  if (std::string why; !IsValid(&why)) throw InputError("DareOptions", why);
}

std::string DareSummary::BriefReport() const {
  if (status == DareStatus::kSuccess)
    return fmt::format("success (DARE, residual {:.1e}, spectral radius {:.6f})", relative_residual,
                       spectral_radius);
  return fmt::format("{}: {}", ToString(status), message);
}

double DareRelativeResidual(const Eigen::Ref<const Eigen::MatrixXd>& A,
                            const Eigen::Ref<const Eigen::MatrixXd>& B,
                            const Eigen::Ref<const Eigen::MatrixXd>& Q,
                            const Eigen::Ref<const Eigen::MatrixXd>& R,
                            const Eigen::Ref<const Eigen::MatrixXd>& P) {
  const Eigen::MatrixXd AtPA = A.transpose() * P * A;
  const Eigen::MatrixXd BtPA = B.transpose() * P * A;
  const Eigen::MatrixXd S = R + B.transpose() * P * B;
  const Eigen::MatrixXd F = BtPA.transpose() * S.ldlt().solve(BtPA);
  const double scale = AtPA.norm() + P.norm() + F.norm() + Q.norm();
  const double res = (AtPA - P - F + Q).norm();
  return scale > 0.0 ? res / scale : res;
}

DareSolution SolveDare(const Eigen::Ref<const Eigen::MatrixXd>& A,
                       const Eigen::Ref<const Eigen::MatrixXd>& B,
                       const Eigen::Ref<const Eigen::MatrixXd>& Q,
                       const Eigen::Ref<const Eigen::MatrixXd>& R, const DareOptions& options) {
  const Eigen::Index n = A.rows(), m = B.cols();
  internal::RequireSize("A", A, n, n);
  internal::RequireSize("B", B, n, m);
  internal::RequireSize("Q", Q, n, n);
  internal::RequireSize("R", R, m, m);
  options.Validate();
  DareSolution sol;
  DareSummary& summary = sol.summary;
  auto fail = [&](DareStatus status, std::string message) {
    summary.status = status;
    summary.message = std::move(message);
    return sol;
  };
  if (!A.allFinite() || !B.allFinite() || !Q.allFinite() || !R.allFinite())
    return fail(DareStatus::kNonFiniteInput, "A, B, Q or R holds NaN or Inf");
  if (!internal::IsSymmetric(Q)) return fail(DareStatus::kQNotSymmetric, "Q is not symmetric");
  if (!internal::IsSymmetric(R) || R.llt().info() != Eigen::Success)
    return fail(DareStatus::kRNotPositiveDefinite, "R is not symmetric positive definite");

  internal::Sb02odOut out;
  internal::CallSb02od('D', A, B, Q, R, out);
  const int info = out.info;
  const Eigen::MatrixXd& x = out.X;
  summary.rcond = out.rcond;
  switch (info) {
    case 0:
      break;
    case 1:
      return fail(DareStatus::kBackendFailure, "SB02OD: the extended pencil is singular");
    case 2:
      return fail(DareStatus::kBackendFailure, "SB02OD: the QZ algorithm failed");
    case 3:
    case 4:
      return fail(DareStatus::kUnitCircleEigenvalues,
                  fmt::format("SB02OD: reordering of the generalised Schur form failed (info "
                              "{}): eigenvalues too close to the unit circle",
                              info));
    case 5:
      return fail(DareStatus::kUnitCircleEigenvalues,
                  "SB02OD: the stable deflating subspace does not have dimension n");
    case 6:
      return fail(DareStatus::kSingularSolutionBasis,
                  "SB02OD: the system for X is singular (no stabilising solution)");
    default:
      return fail(DareStatus::kBackendFailure, fmt::format("SB02OD returned info {}", info));
  }
  sol.P = 0.5 * (x + x.transpose());
  if (!sol.P.allFinite())
    return fail(DareStatus::kInaccurate, "SB02OD returned a non-finite solution");
  const Eigen::MatrixXd S = R + B.transpose() * sol.P * B;
  sol.K = S.ldlt().solve(B.transpose() * sol.P * A);
  summary.relative_residual = DareRelativeResidual(A, B, Q, R, sol.P);
  summary.closed_loop_eigenvalues = (A - B * sol.K).eval().eigenvalues();
  summary.spectral_radius = summary.closed_loop_eigenvalues.cwiseAbs().maxCoeff();
  if (!(summary.relative_residual <= options.residual_tolerance))
    return fail(DareStatus::kInaccurate,
                fmt::format("relative residual {:.2e} above the tolerance {:.1e}",
                            summary.relative_residual, options.residual_tolerance));
  if (!(summary.spectral_radius < 1.0))
    return fail(DareStatus::kInaccurate,
                fmt::format("closed loop not Schur stable: spectral radius {:.17g}",
                            summary.spectral_radius));
  summary.status = DareStatus::kSuccess;
  summary.message.clear();
  return sol;
}

}  // namespace nfoc
