#include "nfoc/riccati/care.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>

#include <fmt/format.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "care_internal.hpp"
#include "nfoc/error.hpp"

namespace nfoc {

const char* ToString(CareStatus status) {
  switch (status) {
    case CareStatus::kSuccess:
      return "success";
    case CareStatus::kNotSolved:
      return "not_solved";
    case CareStatus::kNonFiniteInput:
      return "non_finite_input";
    case CareStatus::kRNotPositiveDefinite:
      return "r_not_positive_definite";
    case CareStatus::kQNotSymmetric:
      return "q_not_symmetric";
    case CareStatus::kNotStabilisable:
      return "not_stabilisable";
    case CareStatus::kImaginaryAxisEigenvalues:
      return "imaginary_axis_eigenvalues";
    case CareStatus::kSingularSolutionBasis:
      return "singular_solution_basis";
    case CareStatus::kInaccurate:
      return "inaccurate";
    case CareStatus::kBackendFailure:
      return "backend_failure";
    case CareStatus::kPrecisionExhausted:
      return "precision_exhausted";
  }
  return "unknown";
}

CareStatus ParseCareStatus(std::string_view name, std::string_view field) {
  return internal::ParseName(
      name, field,
      {CareStatus::kSuccess, CareStatus::kNotSolved, CareStatus::kNonFiniteInput,
       CareStatus::kRNotPositiveDefinite, CareStatus::kQNotSymmetric, CareStatus::kNotStabilisable,
       CareStatus::kImaginaryAxisEigenvalues, CareStatus::kSingularSolutionBasis,
       CareStatus::kInaccurate, CareStatus::kBackendFailure, CareStatus::kPrecisionExhausted});
}

const char* ToString(CareMethod method) {
  switch (method) {
    case CareMethod::kHamiltonianSchur:
      return "hamiltonian-schur";
    case CareMethod::kSlicotSb02od:
      return "slicot-sb02od";
  }
  return "unknown";
}

CareMethod ParseCareMethod(std::string_view name, std::string_view field) {
  return internal::ParseName(name, field,
                             {CareMethod::kHamiltonianSchur, CareMethod::kSlicotSb02od});
}

const char* ToString(CareOrigin origin) {
  switch (origin) {
    case CareOrigin::kHamiltonianSchur:
      return "hamiltonian-schur";
    case CareOrigin::kSlicotSb02od:
      return "slicot-sb02od";
    case CareOrigin::kWarmNewton:
      return "warm-newton";
    case CareOrigin::kMultiprecision:
      return "multiprecision";
  }
  return "unknown";
}

CareOrigin ParseCareOrigin(std::string_view name, std::string_view field) {
  return internal::ParseName(name, field,
                             {CareOrigin::kHamiltonianSchur, CareOrigin::kSlicotSb02od,
                              CareOrigin::kWarmNewton, CareOrigin::kMultiprecision});
}

CareOrigin OriginOf(CareMethod method) {
  return method == CareMethod::kSlicotSb02od ? CareOrigin::kSlicotSb02od
                                             : CareOrigin::kHamiltonianSchur;
}

bool CareOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (method != CareMethod::kHamiltonianSchur && method != CareMethod::kSlicotSb02od)
    return fail(fmt::format("method must be hamiltonian-schur or slicot-sb02od, got {}",
                            static_cast<int>(method)));
  if (refinement_steps < 0 || refinement_steps > 20)
    return fail(fmt::format("refinement_steps must be in [0, 20], got {}", refinement_steps));
  if (max_adaptive_refinement_steps < 0 || max_adaptive_refinement_steps > 20)
    return fail(fmt::format("max_adaptive_refinement_steps must be in [0, 20], got {}",
                            max_adaptive_refinement_steps));
  if (!(adaptive_refinement_threshold >= 0.0 && adaptive_refinement_threshold <= 1.0))
    return fail(fmt::format("adaptive_refinement_threshold must be in [0, 1], got {}",
                            adaptive_refinement_threshold));
  if (!(imaginary_axis_tolerance >= 0.0 && imaginary_axis_tolerance < 1e-2))
    return fail(fmt::format("imaginary_axis_tolerance must be in [0, 1e-2), got {}",
                            imaginary_axis_tolerance));
  if (!(residual_tolerance > 0.0 && residual_tolerance <= 1.0))
    return fail(fmt::format("residual_tolerance must be in (0, 1], got {}", residual_tolerance));
  return true;
}

void CareOptions::Validate() const {
  if (std::string why; !IsValid(&why)) throw InputError("CareOptions", why);
}

std::string CareSummary::BriefReport() const {
  // Only what was computed: a failed solve has no residual or closed loop to report.
  std::string out = fmt::format("CARE {} ({})", ToString(status), ToString(origin));
  if (relative_residual >= 0.0) out += fmt::format(": relative residual {:.3e}", relative_residual);
  if (rcond >= 0.0) out += fmt::format(", rcond {:.3e}", rcond);
  if (status == CareStatus::kSuccess || status == CareStatus::kInaccurate)
    out += std::isfinite(spectral_abscissa)
               ? fmt::format(", spectral abscissa {:.6g}", spectral_abscissa)
               : std::string(", closed loop certified Hurwitz by a Lyapunov function");
  if (IsUsable() && !within_double_range)
    out += fmt::format(", P beyond double's range (held at {} bits)", precision_bits);
  if (!message.empty()) out += ": " + message;
  return out;
}

CareWorkspace::CareWorkspace(Eigen::Index n, Eigen::Index m)
    : P(n, n),
      K(m, n),
      G(n, n),
      H(2 * n, 2 * n),
      U(2 * n, 2 * n),
      As(n, n),
      Gs(n, n),
      Qs(n, n),
      Rinv_Bt(m, n),
      Rchol(m, m),
      Rmm(m, m),
      nn1(n, n),
      nn2(n, n),
      nn3(n, n),
      nn4(n, n),
      mn(m, n),
      wr(2 * n),
      wi(2 * n),
      scale(2 * n),
      bwork(2 * n),
      ipiv(n),
      eig(n) {
  // dgees needs at least 3N; a generous block keeps it on the blocked path.
  work.resize(std::max<Eigen::Index>(64 * 2 * n, 1));
}

double CareRelativeResidual(const Eigen::Ref<const Eigen::MatrixXd>& A,
                            const Eigen::Ref<const Eigen::MatrixXd>& B,
                            const Eigen::Ref<const Eigen::MatrixXd>& Q,
                            const Eigen::Ref<const Eigen::MatrixXd>& R,
                            const Eigen::Ref<const Eigen::MatrixXd>& P) {
  const Eigen::MatrixXd BtP = B.transpose() * P;
  const Eigen::MatrixXd PGP = BtP.transpose() * R.llt().solve(BtP);
  const Eigen::MatrixXd AtP = A.transpose() * P;
  const Eigen::MatrixXd res = AtP + AtP.transpose() - PGP + Q;
  const double denom = 2.0 * AtP.norm() + PGP.norm() + Q.norm();
  if (denom == 0.0) return res.norm();
  return res.norm() / denom;
}

bool IsStabilisable(const Eigen::Ref<const Eigen::MatrixXd>& A,
                    const Eigen::Ref<const Eigen::MatrixXd>& B, double rank_tol) {
  const Eigen::Index n = A.rows(), m = B.cols();
  if (n == 0) return true;
  // Left eigenvectors w (w^T A = lambda w^T) as the right ones of A^T.
  Eigen::EigenSolver<Eigen::MatrixXd> es(A.transpose(), true);
  if (es.info() != Eigen::Success) return false;
  const Eigen::VectorXcd& lambda = es.eigenvalues();
  // The spectral radius, not ||A||: it is the same in every state units (||A|| of
  // [[1, 1e12], [0, 2]] would call the eigenvalues 1 and 2 a cluster).
  const double radius = lambda.cwiseAbs().maxCoeff();
  // B's columns to unit length: a change of input units changes no answer.
  Eigen::MatrixXd Bn = B;
  for (Eigen::Index j = 0; j < m; ++j)
    if (const double c = Bn.col(j).norm(); c > 0.0) Bn.col(j) /= c;
  for (Eigen::Index i = 0; i < n; ++i) {
    // Relative: a change of time units scales A, B and the eigenvalues alike.
    if (lambda(i).real() < -1e-10 * radius) continue;
    bool simple = true;
    for (Eigen::Index k = 0; k < n && simple; ++k)
      simple = k == i || std::abs(lambda(k) - lambda(i)) > 1e-6 * radius;
    if (simple) {
      // The mode is uncontrollable when w^T b_j vanishes for every input j. Measured against
      // sum_k |w_k| |b_kj|, the sum it cancels from, the ratio is unchanged by scaling states
      // (w_k d_k times b_kj / d_k) and inputs; the singular values of [A - lambda I, B] are
      // not: B = 1e-12 [1; 1] on A = diag(1, 2) looked uncontrollable to them.
      const Eigen::VectorXcd w = es.eigenvectors().col(i);
      double ratio = 0.0;
      for (Eigen::Index j = 0; j < m; ++j) {
        std::complex<double> dot = 0.0;
        double sum = 0.0;
        for (Eigen::Index k = 0; k < n; ++k) {
          dot += w(k) * B(k, j);
          sum += std::abs(w(k)) * std::abs(B(k, j));
        }
        if (sum > 0.0) ratio = std::max(ratio, std::abs(dot) / sum);
      }
      if (!(ratio > rank_tol)) return false;
      continue;
    }
    // A multiple (or clustered) eigenvalue has no single w: the rank of [A - lambda I, B] on
    // the input-normalised pair, which is free of input units but not of state units.
    Eigen::MatrixXcd pbh(n, n + m);
    pbh.leftCols(n) = A.cast<std::complex<double>>();
    pbh.leftCols(n).diagonal().array() -= lambda(i);
    pbh.rightCols(m) = Bn.cast<std::complex<double>>();
    Eigen::JacobiSVD<Eigen::MatrixXcd> svd(pbh);
    const auto& sv = svd.singularValues();
    if (sv(0) == 0.0 || sv(n - 1) <= rank_tol * sv(0)) return false;
  }
  return true;
}

namespace {

// A failed solve says "no stable subspace of the right size", "U11 singular" or "P does not
// stabilise" without saying why. The PBH test (allocating, so only on failure) tells an
// unstabilisable pair (a fact about the plant) apart from a numerical breakdown.
void Diagnose(const Eigen::Ref<const Eigen::MatrixXd>& A,
              const Eigen::Ref<const Eigen::MatrixXd>& B, CareSummary& summary) {
  if (!IsStabilisable(A, B)) {
    summary.status = CareStatus::kNotStabilisable;
    summary.message =
        "(A, B) is not stabilisable to working precision: an eigenvalue of A with Re >= 0 is "
        "uncontrollable by the PBH test (relative rank tolerance 1e-10)" +
        (summary.message.empty() ? std::string() : "; " + summary.message);
  }
}

// The one check of R for every CARE entry point (SolveCare, and through it SolveGeneralCare, Lqr
// and NfocController's cold solves; RequireInvertibleR for parsers). R is part of the problem's
// statement: one the solve cannot invert is bad input, whatever A, B and Q are. No allocation:
// @p llt has factored R in place, and @p scratch is m x m.
// Returns that reciprocal condition number (1 for m = 1).
double RequireUsableR(const Eigen::Ref<const Eigen::MatrixXd>& R,
                      const Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>>& llt,
                      Eigen::MatrixXd& scratch) {
  if (!internal::IsSymmetric(R)) throw InputError("R", "is not symmetric (to 1e-12 relative)");
  if (llt.info() != Eigen::Success || !(llt.matrixLLT().diagonal().minCoeff() > 0.0))
    throw InputError("R", "is not positive definite (its Cholesky factorisation fails)");
  // Singular to working precision. G = B R^-1 B' and K = R^-1 B' P use R only through its
  // Cholesky factor, whose error in R^-1 B' is governed by the condition number of R scaled to a
  // unit diagonal, S = D^-1/2 R D^-1/2 with D = diag(R), not by R's own (van der Sluis; Demmel,
  // LAPACK Working Note 14): a diagonal R = diag(1, 1e-17) is a change of input units, inverted
  // exactly. Below rcond(S) = m eps the error bound m kappa(S) eps exceeds one: R^-1 has no
  // correct digit, and a P from it would solve some other problem. R = [[2, 2], [2, 2]] passes
  // Cholesky by one rounding and has rcond(S) about 6e-17.
  const Eigen::Index m = R.rows();
  if (m == 1) return 1.0;  // S = 1: a positive scalar is perfectly conditioned, however small
  // S^-1 = D^1/2 R^-1 D^1/2, column by column into the scratch. Square roots taken one by one:
  // d(i) d(j) under- or overflows for R = 1e-320 or 1e200.
  const auto sqrt_d = R.diagonal().array().sqrt();
  scratch.setZero();
  for (Eigen::Index i = 0; i < m; ++i) scratch(i, i) = sqrt_d(i);
  llt.solveInPlace(scratch);
  double norm_s = 0.0, norm_s_inv = 0.0;  // 1-norms: largest absolute column sum
  for (Eigen::Index j = 0; j < m; ++j) {
    double col_s = 0.0, col_inv = 0.0;
    for (Eigen::Index i = 0; i < m; ++i) {
      col_s += std::abs(R(i, j)) / sqrt_d(i) / sqrt_d(j);
      col_inv += std::abs(scratch(i, j)) * sqrt_d(i);
    }
    norm_s = std::max(norm_s, col_s);
    norm_s_inv = std::max(norm_s_inv, col_inv);
  }
  const double rcond = 1.0 / (norm_s * norm_s_inv);
  const double floor = static_cast<double>(m) * std::numeric_limits<double>::epsilon();
  if (!(rcond >= floor))
    throw InputError("R", fmt::format("is singular to working precision: reciprocal condition "
                                      "number {:.1e} (scaled to a unit diagonal), below m eps = "
                                      "{:.1e}",
                                      rcond, floor));
  return rcond;
}

}  // namespace

void RequireInvertibleR(const Eigen::Ref<const Eigen::MatrixXd>& R) {
  if (R.rows() != R.cols())
    throw InputError("R", fmt::format("must be square, got {}x{}", R.rows(), R.cols()));
  if (!R.allFinite()) throw InputError("R", "contains NaN or Inf");
  Eigen::MatrixXd factor = R, scratch(R.rows(), R.cols());
  const Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(factor);
  RequireUsableR(R, llt, scratch);
}

CareSummary SolveCare(const Eigen::Ref<const Eigen::MatrixXd>& A,
                      const Eigen::Ref<const Eigen::MatrixXd>& B,
                      const Eigen::Ref<const Eigen::MatrixXd>& Q,
                      const Eigen::Ref<const Eigen::MatrixXd>& R, const CareOptions& options,
                      CareWorkspace& ws) {
  CareSummary summary;
  SolveCare(A, B, Q, R, options, ws, summary);
  return summary;
}

void SolveCare(const Eigen::Ref<const Eigen::MatrixXd>& A,
               const Eigen::Ref<const Eigen::MatrixXd>& B,
               const Eigen::Ref<const Eigen::MatrixXd>& Q,
               const Eigen::Ref<const Eigen::MatrixXd>& R, const CareOptions& options,
               CareWorkspace& ws, CareSummary& summary) {
  const Eigen::Index n = A.rows(), m = B.cols();
  internal::RequireSize("A", A, n, n);
  internal::RequireSize("B", B, n, m);
  internal::RequireSize("Q", Q, n, n);
  internal::RequireSize("R", R, m, m);
  // An empty problem has nothing to solve, and the checks below would read an empty diagonal.
  if (n == 0 || m == 0)
    throw InputError(n == 0 ? "A" : "B", "the CARE needs at least one state and one input");
  if (ws.n() != n || ws.m() != m)
    throw InputError("workspace", fmt::format("sized for n={}, m={}, problem has n={}, m={}",
                                              ws.n(), ws.m(), n, m));
  options.Validate();
  // Reset in place: clear() and a same-size resize keep their storage.
  summary.status = CareStatus::kNotSolved;
  summary.origin = OriginOf(options.method);
  summary.message.clear();
  summary.relative_residual = -1.0;
  summary.rcond = -1.0;
  // NaN until a backend forms a P: a failed solve must not report what the storage held before
  // (a fresh vector's uninitialised memory, or the last solve's closed loop).
  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  summary.closed_loop_eigenvalues.resize(n);
  summary.closed_loop_eigenvalues.setConstant(std::complex<double>(kNaN, kNaN));
  summary.spectral_abscissa = kNaN;
  summary.refinement_steps_done = 0;

  // A finite R is checked first, so that whether R is refused does not depend on A, B and Q.
  Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(ws.Rchol = R);
  const double r_rcond = R.allFinite() ? RequireUsableR(R, llt, ws.Rmm) : 1.0;
  if (!A.allFinite() || !B.allFinite() || !Q.allFinite() || !R.allFinite()) {
    summary.status = CareStatus::kNonFiniteInput;
    summary.message = "A, B, Q or R contains NaN or Inf";
    return;
  }
  if (!internal::IsSymmetric(Q)) {
    summary.status = CareStatus::kQNotSymmetric;
    summary.message = "Q is not symmetric";
    return;
  }
  ws.Rinv_Bt = B.transpose();
  llt.solveInPlace(ws.Rinv_Bt);
  // Finite A, B, Q, R can still give an infinite G (R = 1e-320, or B = 1e200), and LAPACK's
  // balancing stops the whole program on the NaNs that follow (dgebal calls XERBLA).
  ws.G.noalias() = B * ws.Rinv_Bt;
  if (!ws.Rinv_Bt.allFinite() || !ws.G.allFinite()) {
    summary.status = CareStatus::kNonFiniteInput;
    summary.message = "B R^-1 B' overflows: R is too near singular for the size of B";
    return;
  }

  if (options.method == CareMethod::kHamiltonianSchur) {
    internal::SolveCareHamiltonianSchur(A, B, Q, options, ws, summary);
  } else {
    internal::SolveCareSlicot(A, B, Q, R, ws, summary);
    // SB02OD has no such tolerance of its own: the same test as the Schur method's, on the
    // eigenvalues of its stable deflating subspace, so that one option means one thing.
    const double gap = summary.status == CareStatus::kSuccess
                           ? internal::SpectralGap(A, Q, ws, summary.closed_loop_eigenvalues)
                           : 1.0;
    if (!(gap > options.imaginary_axis_tolerance)) {
      summary.status = CareStatus::kImaginaryAxisEigenvalues;
      summary.message = fmt::format(
          "SB02OD: closed-loop eigenvalues on or too near the imaginary axis: smallest |Re| is "
          "{:.3e} of ||H||_F, the tolerance {:.1e}",
          gap, options.imaginary_axis_tolerance);
    }
  }
  if (summary.status != CareStatus::kSuccess) {
    // A backend that stopped part-way may have written eigenvalues of a subspace that gives no P.
    summary.closed_loop_eigenvalues.setConstant(std::complex<double>(kNaN, kNaN));
    Diagnose(A, B, summary);
    return;
  }

  double residual = internal::CareResidualInto(A, B, Q, ws);
  for (int i = 0; i < options.refinement_steps; ++i) {
    if (!internal::NewtonKleinmanStep(A, B, ws)) break;
    ws.K.noalias() = ws.Rinv_Bt * ws.P;
    residual = internal::CareResidualInto(A, B, Q, ws);
    ++summary.refinement_steps_done;
  }
  // Adaptive steps are kept only when they help, so an ill-conditioned problem where Newton's
  // step is no better than rounding cannot be made worse by them.
  for (int i = 0; i < options.max_adaptive_refinement_steps &&
                  residual > options.adaptive_refinement_threshold;
       ++i) {
    ws.nn4 = ws.P;
    if (!internal::NewtonKleinmanStep(A, B, ws)) {
      ws.P = ws.nn4;
      break;
    }
    ws.K.noalias() = ws.Rinv_Bt * ws.P;
    const double refined = internal::CareResidualInto(A, B, Q, ws);
    if (!(refined < residual)) {
      ws.P = ws.nn4;
      ws.K.noalias() = ws.Rinv_Bt * ws.P;
      break;
    }
    residual = refined;
    ++summary.refinement_steps_done;
  }

  if (options.max_adaptive_refinement_steps > 0 &&
      (r_rcond < internal::kExtendedRefinementGap ||
       internal::SpectralGap(A, Q, ws, summary.closed_loop_eigenvalues) <
           internal::kExtendedRefinementGap))
    residual = internal::RefineInExtendedPrecision(A, B, Q, R, options, ws, summary);

  summary.relative_residual = residual;
  summary.spectral_abscissa = summary.closed_loop_eigenvalues.real().maxCoeff();
  if (options.verify_closed_loop) {
    const Eigen::MatrixXd Ac = A - B * ws.K;
    Eigen::EigenSolver<Eigen::MatrixXd> es(Ac, false);
    summary.closed_loop_eigenvalues = es.eigenvalues();
    summary.spectral_abscissa = es.eigenvalues().real().maxCoeff();
  }
  if (!std::isfinite(summary.relative_residual) ||
      summary.relative_residual > options.residual_tolerance) {
    summary.status = CareStatus::kInaccurate;
    summary.message = fmt::format("relative residual {:.3e} exceeds the tolerance {:.1e}",
                                  summary.relative_residual, options.residual_tolerance);
  } else if (!(summary.spectral_abscissa < 0.0)) {
    summary.status = CareStatus::kInaccurate;
    summary.message = fmt::format("closed loop A - BK is not Hurwitz (spectral abscissa {:.3e})",
                                  summary.spectral_abscissa);
  }
  if (summary.status != CareStatus::kSuccess) Diagnose(A, B, summary);
}

}  // namespace nfoc
