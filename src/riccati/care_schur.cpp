// Laub's Schur method: the stable invariant subspace [U11; U21] of the Hamiltonian
//   H = [A, -G; -Q, -A'],  G = B R^-1 B',
// gives P = U21 U11^-1. LAPACK's dgees orders the stable eigenvalues first.
#include <cmath>
#include <limits>
#include <vector>

#include <fmt/format.h>

#include "care_internal.hpp"
#include "lapack.hpp"

namespace nfoc::internal {
namespace {

int SelectStable(const double* wr, const double* /*wi*/) {
  return *wr < 0.0 ? 1 : 0;
}

// Symplectic diagonal scaling x = D x~: A~ = D^-1 A D, G~ = D^-1 G D^-1, Q~ = D Q D, so that
// P = D^-1 P~ D^-1. D is the geometric mean of dgebal's two halves, rounded to powers of two
// so the scaling itself is exact.
void ComputeScaling(const ConstMat& A, const ConstMat& Q, CareWorkspace& ws, int n) {
  ws.H.topLeftCorner(n, n) = A.cwiseAbs();
  ws.H.topRightCorner(n, n) = ws.G.cwiseAbs();
  ws.H.bottomLeftCorner(n, n) = Q.cwiseAbs();
  ws.H.bottomRightCorner(n, n) = A.transpose().cwiseAbs();
  const int n2 = 2 * n;
  int ilo = 0, ihi = 0, info = 0;
  dgebal_("S", &n2, ws.H.data(), &n2, &ilo, &ihi, ws.scale.data(), &info, 1);
  for (int i = 0; i < n; ++i) {
    const double ratio = ws.scale(i) / ws.scale(n + i);
    const double d = (info == 0 && std::isfinite(ratio) && ratio > 0.0)
                         ? std::exp2(std::round(0.5 * std::log2(ratio)))
                         : 1.0;
    ws.scale(i) = d;
  }
}

// One Schur solve with the symplectic scaling D = diag(ws.scale.head(n)).
void SchurPass(const ConstMat& A, const ConstMat& Q, const CareOptions& options, CareWorkspace& ws,
               CareSummary& summary) {
  const int n = static_cast<int>(A.rows());
  const int n2 = 2 * n;
  const auto d = ws.scale.head(n);
  // As = D^-1 A D, Gs = D^-1 G D^-1, Qs = D Q D.
  const auto dinv = d.cwiseInverse();
  ws.As = dinv.asDiagonal() * A * d.asDiagonal();
  ws.Gs = dinv.asDiagonal() * ws.G * dinv.asDiagonal();
  ws.Qs = d.asDiagonal() * Q * d.asDiagonal();
  ws.H.topLeftCorner(n, n) = ws.As;
  ws.H.topRightCorner(n, n) = -ws.Gs;
  ws.H.bottomLeftCorner(n, n) = -ws.Qs;
  ws.H.bottomRightCorner(n, n) = -ws.As.transpose();
  const double h_norm = ws.H.norm();

  int sdim = 0, info = 0;
  const int lwork = static_cast<int>(ws.work.size());
  dgees_("V", "S", &SelectStable, &n2, ws.H.data(), &n2, &sdim, ws.wr.data(), ws.wi.data(),
         ws.U.data(), &n2, ws.work.data(), &lwork, ws.bwork.data(), &info, 1, 1);
  if (info != 0 && info <= n2) {
    summary.status = CareStatus::kBackendFailure;
    summary.message = fmt::format("dgees: the QR algorithm did not converge (info {})", info);
    return;
  }
  double min_abs_re = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n2; ++i) min_abs_re = std::min(min_abs_re, std::abs(ws.wr(i)));
  if (sdim != n || min_abs_re <= options.imaginary_axis_tolerance * h_norm || info != 0) {
    summary.status = CareStatus::kImaginaryAxisEigenvalues;
    summary.message = fmt::format(
        "Hamiltonian eigenvalues on or too near the imaginary axis: {} with Re < 0 (need {}), "
        "smallest |Re| = {:.3e} against ||H|| = {:.3e}{}",
        sdim, n, min_abs_re, h_norm, info != 0 ? " (dgees could not reorder the Schur form)" : "");
    return;
  }
  // SolveCare sized the vector; assigning element-wise keeps its storage.
  for (int i = 0; i < n; ++i) summary.closed_loop_eigenvalues(i) = {ws.wr(i), ws.wi(i)};

  // P~ = U21 U11^-1, i.e. U11' P~ = U21' since P~ is symmetric. LAPACK's LU (pivots and
  // condition-estimate scratch live in the workspace) rather than Eigen's PartialPivLU, whose
  // permutation members and rcond estimate allocate on every call.
  ws.nn1 = ws.U.topLeftCorner(n, n).transpose();
  const double u11_norm = dlange_("1", &n, &n, ws.nn1.data(), &n, nullptr, 1);
  dgetrf_(&n, &n, ws.nn1.data(), &n, ws.ipiv.data(), &info);
  summary.rcond = 0.0;
  if (info == 0) {
    dgecon_("1", &n, ws.nn1.data(), &n, &u11_norm, &summary.rcond, ws.work.data(), ws.bwork.data(),
            &info, 1);
  }
  if (!(summary.rcond > std::numeric_limits<double>::epsilon())) {
    summary.status = CareStatus::kSingularSolutionBasis;
    summary.message =
        fmt::format("U11 is singular to working precision (rcond {:.3e})", summary.rcond);
    return;
  }
  ws.nn2 = ws.U.bottomLeftCorner(n, n).transpose();
  dgetrs_("N", &n, &n, ws.nn1.data(), &n, ws.ipiv.data(), ws.nn2.data(), &n, &info, 1);
  // P = D^-1 sym(P~) D^-1, written entry by entry to stay in place.
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i)
      ws.P(i, j) = 0.5 * (ws.nn2(i, j) + ws.nn2(j, i)) * dinv(i) * dinv(j);
  ws.K.noalias() = ws.Rinv_Bt * ws.P;
  if (!ws.P.allFinite()) {
    summary.status = CareStatus::kSingularSolutionBasis;
    summary.message = "P has non-finite entries";
    return;
  }
  summary.status = CareStatus::kSuccess;
}

}  // namespace

void SolveCareHamiltonianSchur(const ConstMat& A, const ConstMat& B, const ConstMat& Q,
                               const CareOptions& options, CareWorkspace& ws,
                               CareSummary& summary) {
  const int n = static_cast<int>(A.rows());
  auto d = ws.scale.head(n);
  if (options.balance) {
    ComputeScaling(A, Q, ws, n);
  } else {
    d.setOnes();
  }
  SchurPass(A, Q, options, ws, summary);
  if (summary.status != CareStatus::kSuccess || !options.balance ||
      options.max_adaptive_refinement_steps == 0)
    return;
  // Scaling by the solution. Balancing H cannot help when ||A||^2 >> ||G|| ||Q|| (CAREX 2.6:
  // A ~ 1e7, G ~ 1e-7): the backward error eps ||H|| swamps G. What keeps the stable subspace
  // and U11 well conditioned is a scaled solution D P D of order one, and the first pass, however
  // inaccurate, knows P's scale. Only when that pass is unusable: it costs a second Schur form.
  const double r0 = CareResidualInto(A, B, Q, ws);
  if (!(r0 > options.residual_tolerance)) return;
  ws.nn4 = ws.P;
  ws.eig = summary.closed_loop_eigenvalues;
  const double rcond0 = summary.rcond;
  for (int i = 0; i < n; ++i) {
    const double p = ws.P(i, i);
    if (p > 0.0 && std::isfinite(p)) d(i) = std::exp2(std::round(-0.5 * std::log2(p)));
  }
  SchurPass(A, Q, options, ws, summary);
  if (summary.status == CareStatus::kSuccess && CareResidualInto(A, B, Q, ws) < r0) return;
  ws.P = ws.nn4;
  ws.K.noalias() = ws.Rinv_Bt * ws.P;
  summary.closed_loop_eigenvalues = ws.eig;
  summary.rcond = rcond0;
  summary.status = CareStatus::kSuccess;
  summary.message.clear();
}

double CareResidualInto(const ConstMat& A, const ConstMat& B, const ConstMat& Q,
                        CareWorkspace& ws) {
  // Res = A'P + PA - P G P + Q with P G P = (B'P)' K, K = R^-1 B'P; left in ws.nn3.
  ws.mn.noalias() = B.transpose() * ws.P;
  ws.nn1.noalias() = ws.mn.transpose() * ws.K;
  ws.nn2.noalias() = A.transpose() * ws.P;
  ws.nn3 = ws.nn2 + ws.nn2.transpose() - ws.nn1 + Q;
  const double denom = 2.0 * ws.nn2.norm() + ws.nn1.norm() + Q.norm();
  const double res = ws.nn3.norm();
  return denom == 0.0 ? res : res / denom;
}

bool NewtonKleinmanStep(const ConstMat& A, const ConstMat& B, CareWorkspace& ws) {
  // Newton's method on Res(P) = 0 in correction form: with Ac = A - BK, solve
  //   Ac' E + E Ac = -Res(P),  P <- P + E.
  // The same iterate as Kleinman's Ac'X + X Ac = -(Q + K'RK), but the right-hand side is the
  // (small) residual, so rounding in the Lyapunov solve is relative to E, not to P.
  // Expects Res(P) in ws.nn3 (CareResidualInto) and K = R^-1 B' P in ws.K.
  const int n = static_cast<int>(A.rows());
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < j; ++i) ws.nn3(i, j) = ws.nn3(j, i) = 0.5 * (ws.nn3(i, j) + ws.nn3(j, i));
  // Bartels-Stewart: Ac = Z T Z', Y = Z' E Z, T'Y + Y T = -Z' Res Z (dtrsyl).
  ws.nn1 = A;
  ws.nn1.noalias() -= B * ws.K;
  int sdim = 0, info = 0;
  const int lwork = static_cast<int>(ws.work.size());
  dgees_("V", "N", nullptr, &n, ws.nn1.data(), &n, &sdim, ws.wr.data(), ws.wi.data(), ws.nn2.data(),
         &n, ws.work.data(), &lwork, ws.bwork.data(), &info, 1, 1);
  if (info != 0) return false;
  if (!(ws.wr.head(n).maxCoeff() < 0.0)) return false;  // Ac not Hurwitz: no unique E
  const auto& T = ws.nn1;
  const auto& Z = ws.nn2;
  auto tmp = ws.U.topLeftCorner(n, n);
  // Solved with +Z' Res Z (a negated product would need a temporary), so E = -Z Y Z' / scale.
  tmp.noalias() = ws.nn3 * Z;
  ws.nn3.noalias() = Z.transpose() * tmp;
  double scale = 1.0;
  const int isgn = 1;
  dtrsyl_("T", "N", &isgn, &n, &n, T.data(), &n, T.data(), &n, ws.nn3.data(), &n, &scale, &info, 1,
          1);
  if (info < 0 || !(scale > 0.0)) return false;
  tmp.noalias() = Z * ws.nn3;
  ws.nn3.noalias() = tmp * Z.transpose();
  if (!ws.nn3.allFinite()) return false;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) ws.P(i, j) -= 0.5 * (ws.nn3(i, j) + ws.nn3(j, i)) / scale;
  return true;
}

}  // namespace nfoc::internal

namespace nfoc::internal {

double SpectralGap(const ConstMat& A, const ConstMat& Q, const CareWorkspace& ws,
                   const Eigen::VectorXcd& closed_loop_eigenvalues) {
  const double h_norm = std::sqrt(2.0 * A.squaredNorm() + ws.G.squaredNorm() + Q.squaredNorm());
  const double gap = closed_loop_eigenvalues.real().cwiseAbs().minCoeff();
  return h_norm > 0.0 ? gap / h_norm : std::numeric_limits<double>::infinity();
}

namespace {

// Double-double accumulation (Dekker; Hida, Li and Bailey's "sloppy" sum): a product of doubles
// is exact as hi + lo through fma, and sums keep about 2 x 53 bits. Portable, unlike __float128
// (the EV3's ARM build has none), and long double's 64 bits are too few: the refined P's error is
// the residual's rounding over the gap, so the residual needs about eps * gap.
struct Dd {
  double hi = 0.0, lo = 0.0;
};
inline Dd QuickTwoSum(double a, double b) {
  const double s = a + b;
  return {s, b - (s - a)};
}
inline Dd TwoSum(double a, double b) {
  const double s = a + b, bb = s - a;
  return {s, (a - (s - bb)) + (b - bb)};
}
// acc += x * b, x double-double.
inline void AddProduct(Dd& acc, const Dd& x, double b) {
  const double p = x.hi * b;
  const double e = std::fma(x.hi, b, -p) + x.lo * b;
  Dd s = TwoSum(acc.hi, p);
  s.lo += acc.lo + e;
  acc = QuickTwoSum(s.hi, s.lo);
}
inline void AddProduct(Dd& acc, double a, double b) {
  AddProduct(acc, Dd{a, 0.0}, b);
}

inline void AddProduct(Dd& acc, const Dd& x, const Dd& y) {
  AddProduct(acc, x, y.hi);
  AddProduct(acc, Dd{x.hi, 0.0}, y.lo);
}

struct ExtendedScratch {
  std::vector<Dd> BtP, K;  // m x n, column-major
  Eigen::MatrixXd rhs;     // m x n
};

// Res(P) = A'P + PA - (B'P)' K + Q, K = R^-1 B'P, summed in double-double from the double data,
// rounded into ws.nn3; returns ||Res||_F over the denominator of CareRelativeResidual. K is the
// double solve with R's Cholesky factor plus one correction from its double-double residual
// B'P - R K (iterative refinement of the linear solve).
double ExtendedResidualInto(const ConstMat& A, const ConstMat& B, const ConstMat& Q,
                            const ConstMat& R, CareWorkspace& ws, ExtendedScratch& x) {
  const Eigen::Index n = A.rows(), m = B.cols();
  const Eigen::MatrixXd& P = ws.P;
  const auto at = [m](Eigen::Index i, Eigen::Index j) { return static_cast<size_t>(j * m + i); };
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < m; ++i) {
      Dd acc;
      for (Eigen::Index k = 0; k < n; ++k) AddProduct(acc, B(k, i), P(k, j));
      x.BtP[at(i, j)] = acc;
      x.rhs(i, j) = acc.hi + acc.lo;
    }
  const auto L = ws.Rchol.triangularView<Eigen::Lower>();
  L.solveInPlace(x.rhs);
  L.adjoint().solveInPlace(x.rhs);
  const Eigen::MatrixXd K0 = x.rhs;
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < m; ++i) {
      Dd r = x.BtP[at(i, j)];
      for (Eigen::Index k = 0; k < m; ++k) AddProduct(r, Dd{-R(i, k), 0.0}, K0(k, j));
      x.rhs(i, j) = r.hi + r.lo;
    }
  L.solveInPlace(x.rhs);
  L.adjoint().solveInPlace(x.rhs);
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < m; ++i) x.K[at(i, j)] = TwoSum(K0(i, j), x.rhs(i, j));
  double atp2 = 0.0, pgp2 = 0.0, res2 = 0.0;
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < n; ++i) {
      Dd atp, pgp, pa;
      for (Eigen::Index k = 0; k < n; ++k) {
        AddProduct(atp, A(k, i), P(k, j));
        AddProduct(pa, A(k, j), P(k, i));  // (PA)(i, j) = (A'P)(j, i)
      }
      for (Eigen::Index k = 0; k < m; ++k) AddProduct(pgp, x.BtP[at(k, i)], x.K[at(k, j)]);
      Dd res = atp;
      AddProduct(res, pa, 1.0);
      AddProduct(res, pgp, -1.0);
      AddProduct(res, Q(i, j), 1.0);
      ws.nn3(i, j) = res.hi + res.lo;
      atp2 += atp.hi * atp.hi;
      pgp2 += pgp.hi * pgp.hi;
      res2 += ws.nn3(i, j) * ws.nn3(i, j);
    }
  const double denom = 2.0 * std::sqrt(atp2) + std::sqrt(pgp2) + Q.norm();
  return denom > 0.0 ? std::sqrt(res2) / denom : std::sqrt(res2);
}

}  // namespace

double RefineInExtendedPrecision(const ConstMat& A, const ConstMat& B, const ConstMat& Q,
                                 const ConstMat& R, const CareOptions& options, CareWorkspace& ws,
                                 CareSummary& summary) {
  const size_t mn = static_cast<size_t>(B.rows() * B.cols());
  ExtendedScratch scratch{std::vector<Dd>(mn), std::vector<Dd>(mn),
                          Eigen::MatrixXd(B.cols(), B.rows())};
  double extended = ExtendedResidualInto(A, B, Q, R, ws, scratch);
  for (int i = 0; i < options.max_adaptive_refinement_steps; ++i) {
    ws.nn4 = ws.P;
    if (!NewtonKleinmanStep(A, B, ws)) {
      ws.P = ws.nn4;
      break;
    }
    ws.K.noalias() = ws.Rinv_Bt * ws.P;
    const double refined = ExtendedResidualInto(A, B, Q, R, ws, scratch);
    if (!(refined < extended)) {
      ws.P = ws.nn4;
      break;
    }
    extended = refined;
    ++summary.refinement_steps_done;
    if ((ws.P - ws.nn4).norm() <= 4 * std::numeric_limits<double>::epsilon() * ws.P.norm()) break;
  }
  // The residual and K of the P kept (a rejected step's were computed last), K from its refined
  // solve rather than the rounded R^-1 B'.
  extended = ExtendedResidualInto(A, B, Q, R, ws, scratch);
  for (Eigen::Index j = 0; j < ws.K.cols(); ++j)
    for (Eigen::Index i = 0; i < ws.K.rows(); ++i) {
      const Dd& k = scratch.K[static_cast<size_t>(j * ws.K.rows() + i)];
      ws.K(i, j) = k.hi + k.lo;
    }
  return extended;
}

}  // namespace nfoc::internal
