// SLICOT SB02OD: the stabilising CARE solution from the generalised Schur form of the extended
// (2n+m) pencil, with SLICOT's own scaling. The established solver we measure ourselves against.
#include <algorithm>
#include <vector>

#include <fmt/format.h>

#include "care_internal.hpp"
#include "lapack.hpp"

namespace nfoc::internal {

void CallSb02od(char dico, const ConstMat& A, const ConstMat& B, const ConstMat& Q,
                const ConstMat& R, Sb02odOut& out) {
  const int n = static_cast<int>(A.rows());
  const int m = static_cast<int>(B.cols());
  const int p = 0, ldl = 1;
  const int n2 = 2 * n, lds = std::max(1, n2 + m), ldu = std::max(1, n2);
  const int lda = std::max(1, n), ldr = std::max(1, m);
  // SB02OD overwrites nothing it is given with JOBB='B', FACT='N', but takes non-const
  // pointers through Fortran; pass owned copies to be safe about Ref strides.
  Eigen::MatrixXd a = A, b = B, q = Q, r = R;
  out.X.resize(n, n);
  std::vector<double> l(1, 0.0);
  out.alfar.assign(n2, 0.0);
  out.alfai.assign(n2, 0.0);
  out.beta.assign(n2, 0.0);
  std::vector<double> s(static_cast<size_t>(lds) * (n2 + m)), t(static_cast<size_t>(lds) * n2),
      u(static_cast<size_t>(ldu) * n2);
  const int liwork = std::max({1, m, n2});
  std::vector<int> iwork(liwork), bwork(n2);
  const int ldwork = std::max({7 * (n2 + 1) + 16, 16 * n, n2 + m, 3 * m}) * 4;
  std::vector<double> dwork(ldwork);
  const double tol = 0.0;  // SLICOT's default: eps-based
  const char dico_arg[2] = {dico, '\0'};
  sb02od_(dico_arg, "B", "N", "U", "Z", "S", &n, &m, &p, a.data(), &lda, b.data(), &lda, q.data(),
          &lda, r.data(), &ldr, l.data(), &ldl, &out.rcond, out.X.data(), &lda, out.alfar.data(),
          out.alfai.data(), out.beta.data(), s.data(), &lds, t.data(), &lds, u.data(), &ldu, &tol,
          iwork.data(), dwork.data(), &ldwork, bwork.data(), &out.info, 1, 1, 1, 1, 1, 1);
}

void SolveCareSlicot(const ConstMat& A, const ConstMat& B, const ConstMat& Q, const ConstMat& R,
                     CareWorkspace& ws, CareSummary& summary) {
  const int n = static_cast<int>(A.rows());
  Sb02odOut out;
  CallSb02od('C', A, B, Q, R, out);
  const int info = out.info;
  const Eigen::MatrixXd& x = out.X;
  const std::vector<double>&alfar = out.alfar, &alfai = out.alfai, &beta = out.beta;
  summary.rcond = out.rcond;
  switch (info) {
    case 0:
      break;
    case 1:
      summary.status = CareStatus::kBackendFailure;
      summary.message = "SB02OD: the extended pencil is singular";
      return;
    case 2:
      summary.status = CareStatus::kBackendFailure;
      summary.message = "SB02OD: the QZ algorithm failed";
      return;
    case 3:
    case 4:
      summary.status = CareStatus::kImaginaryAxisEigenvalues;
      summary.message = fmt::format(
          "SB02OD: reordering of the generalised Schur form failed (info {}): eigenvalues too "
          "close to the imaginary axis",
          info);
      return;
    case 5:
      summary.status = CareStatus::kImaginaryAxisEigenvalues;
      summary.message =
          "SB02OD: the stable deflating subspace does not have dimension n: eigenvalues on or too "
          "near the imaginary axis";
      return;
    case 6:
      summary.status = CareStatus::kSingularSolutionBasis;
      summary.message = "SB02OD: the system for X is singular (no stabilising solution)";
      return;
    default:
      summary.status = CareStatus::kBackendFailure;
      summary.message = fmt::format("SB02OD returned info {}", info);
      return;
  }
  ws.P = 0.5 * (x + x.transpose());
  ws.K.noalias() = ws.Rinv_Bt * ws.P;
  summary.closed_loop_eigenvalues.resize(n);
  for (int i = 0; i < n; ++i)
    summary.closed_loop_eigenvalues(i) = {alfar[i] / beta[i], alfai[i] / beta[i]};
  summary.status = CareStatus::kSuccess;
}

}  // namespace nfoc::internal
