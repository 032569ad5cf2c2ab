#pragma once
#include <algorithm>
#include <vector>
#include "nfoc/riccati/care.hpp"

namespace nfoc::internal {

// The symmetry test on Q and R (1e-12 relative, Frobenius); evaluates without a temporary, so
// the allocation-free paths can use it.
inline bool IsSymmetric(const Eigen::Ref<const Eigen::MatrixXd>& X) {
  return (X - X.transpose()).norm() <= 1e-12 * std::max(1.0, X.norm());
}

// Exact symmetry, triangle against triangle: the cheap first test for weights a schedule rewrites
// at every update (they are usually exactly symmetric).
inline bool IsExactlySymmetric(const Eigen::MatrixXd& X) {
  for (Eigen::Index j = 1; j < X.cols(); ++j)
    for (Eigen::Index i = 0; i < j; ++i)
      if (X(i, j) != X(j, i)) return false;
  return true;
}

// Every entry finite: x * 0 is NaN exactly when x is infinite or NaN, and a sum keeps a NaN. One
// vectorised reduction, where allFinite() tests entry by entry (a few % of a 6-state update).
template <typename Derived>
bool AllFinite(const Eigen::DenseBase<Derived>& X) {
  return (X.derived().array() * 0.0).sum() == 0.0;
}

using ConstMat = Eigen::Ref<const Eigen::MatrixXd>;

// Each backend fills ws.P, ws.K, summary.closed_loop_eigenvalues and summary.rcond, and sets
// status to kSuccess or its own failure. Input checks and the residual are done by SolveCare.
void SolveCareHamiltonianSchur(const ConstMat& A, const ConstMat& B, const ConstMat& Q,
                               const CareOptions& options, CareWorkspace& ws, CareSummary& summary);
void SolveCareSlicot(const ConstMat& A, const ConstMat& B, const ConstMat& Q, const ConstMat& R,
                     CareWorkspace& ws, CareSummary& summary);

// CareRelativeResidual without allocation: uses ws.P and ws.K (= R^-1 B' ws.P) and leaves the
// residual matrix A'P + PA - PGP + Q in ws.nn3.
/// SLICOT SB02OD on the continuous (dico 'C') or discrete ('D') Riccati equation, JOBB = 'B',
/// FACT = 'N', UPLO = 'U', JOBL = 'Z', SORT = 'S'. X is n x n; the generalised eigenvalues of the
/// stable deflating subspace are (alfar + i alfai) / beta, n of each. Returns SB02OD's INFO.
struct Sb02odOut {
  Eigen::MatrixXd X;
  std::vector<double> alfar, alfai, beta;
  double rcond = 0.0;
  int info = 0;
};
void CallSb02od(char dico, const ConstMat& A, const ConstMat& B, const ConstMat& Q,
                const ConstMat& R, Sb02odOut& out);

double CareResidualInto(const ConstMat& A, const ConstMat& B, const ConstMat& Q, CareWorkspace& ws);

// One Newton-Kleinman step from ws.P in correction form: (A - BK)'E + E(A - BK) = -Res(P),
// P <- P + E. Needs the residual in ws.nn3 (CareResidualInto) and K in ws.K; leaves K stale.
// Returns false (P untouched) when the Lyapunov solve fails, e.g. A - BK is not Hurwitz.
bool NewtonKleinmanStep(const ConstMat& A, const ConstMat& B, CareWorkspace& ws);

}  // namespace nfoc::internal
