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

// The Hamiltonian's stable and unstable eigenvalues are +-lambda_i(A - BK): min |Re lambda_i|
// over ||H||_F, H = [A, -G; -Q, -A'] of the caller's data. A backward-stable Schur or QZ step
// resolves the stable subspace only to eps over this gap (CAREX 2.4: 4e-7, a 1e-11 error), and a
// Newton step on a residual rounded in double cannot do better, since rounding in the residual is
// already eps ||H|| ||P||.
double SpectralGap(const ConstMat& A, const ConstMat& Q, const CareWorkspace& ws,
                   const Eigen::VectorXcd& closed_loop_eigenvalues);
// Below this gap (or reciprocal condition number of R) the eps / gap error can exceed 2e-11
// relative, and SolveCare refines. Not
// higher: the robot's models (gap 5e-5 upright, 4e-4 at 85 deg) come out of the Schur step at
// 1e-12 error, and the refinement would double the cost of their solve for that last digit.
inline constexpr double kExtendedRefinementGap = 1e-5;

// Newton-Kleinman steps whose residual A'P + PA - (B'P)' R^-1 (B'P) + Q is summed in
// double-double from the caller's data and rounded once: mixed-precision iterative refinement,
// which converges to the double-rounded solution while the double Lyapunov solve still contracts
// (Higham, Accuracy and Stability, ch. 12). R^-1 B'P is refined against R itself, not taken from
// the rounded G = B R^-1 B': with R ill conditioned (CAREX 2.2) G alone is wrong by eps cond(R).
// For SolveCare when the spectral gap or R's reciprocal condition number (scaled to a unit
// diagonal) is below kExtendedRefinementGap. A step is kept only if it lowers the extended
// residual; stops once a correction is below 4 eps ||P||. Allocates its double-double scratch.
// Needs R's Cholesky factor in ws.Rchol (lower triangle). Returns the relative residual, summed
// the same way, of the P it leaves (CareResidualInto's in double would be rounding in R^-1 B'
// once cond(R) is large), and leaves K = R^-1 B'P from the refined solve in ws.K.
double RefineInExtendedPrecision(const ConstMat& A, const ConstMat& B, const ConstMat& Q,
                                 const ConstMat& R, const CareOptions& options, CareWorkspace& ws,
                                 CareSummary& summary);

}  // namespace nfoc::internal
