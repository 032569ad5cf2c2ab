#include "nfoc/riccati/care_fixed.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>
#include <utility>

#include <fmt/format.h>

#include "care_internal.hpp"
#include "nfoc/error.hpp"

namespace nfoc {

const char* ToString(FixedCareStop stop) {
  switch (stop) {
    case FixedCareStop::kConverged:
      return "converged";
    case FixedCareStop::kNotFinite:
      return "not_finite";
    case FixedCareStop::kSingularOperator:
      return "singular_operator";
    case FixedCareStop::kNoConvergence:
      return "no_convergence";
    case FixedCareStop::kNotCertified:
      return "not_certified";
  }
  return "unknown";
}

bool FixedCareOptions::IsValid(std::string* why) const {
  std::string bad;
  if (!(residual_tolerance > 0.0 && residual_tolerance < 1.0))
    bad = fmt::format("residual_tolerance must be in (0, 1), got {}", residual_tolerance);
  else if (!(correction_tolerance > 0.0 && std::isfinite(correction_tolerance)))
    bad = fmt::format("correction_tolerance must be finite and > 0, got {}", correction_tolerance);
  else if (max_steps < 0 || max_steps > 1000)
    bad = fmt::format("max_steps must be in [0, 1000], got {}", max_steps);
  else if (min_steps < 0 || min_steps > max_steps)
    bad = fmt::format("min_steps must be in [0, max_steps = {}], got {}", max_steps, min_steps);
  else if (!(refactor_ratio >= 0.0 && refactor_ratio <= 1.0))
    bad = fmt::format("refactor_ratio must be in [0, 1], got {}", refactor_ratio);
  if (bad.empty()) return true;
  if (why) *why = std::move(bad);
  return false;
}

void FixedCareOptions::Validate() const {
  if (std::string why; !IsValid(&why)) throw InputError("FixedCareOptions", why);
}

FixedCareStop ParseFixedCareStop(std::string_view name, std::string_view field) {
  return internal::ParseName(
      name, field,
      {FixedCareStop::kConverged, FixedCareStop::kNotFinite, FixedCareStop::kSingularOperator,
       FixedCareStop::kNoConvergence, FixedCareStop::kNotCertified});
}

namespace {

// M = F F', a fixed-size outer product per column: F's column count is a runtime value, and the
// general product for it goes through Eigen's blocked GEMM.
template <typename FactorT, typename MatrixT>
void OuterProducts(const FactorT& F, MatrixT& M) {
  M.noalias() = F.col(0) * F.col(0).transpose();
  for (Eigen::Index c = 1; c < F.cols(); ++c) M.noalias() += F.col(c) * F.col(c).transpose();
}

// Bit-for-bit equality of two fixed-size matrices: one memcmp, where operator== branches on each
// entry. Stricter than ==, which only errs towards "changed" (for -0 against 0), a safe answer.
template <typename MatrixX, typename MatrixY>
bool SameBits(const MatrixX& X, const MatrixY& Y) {
  static_assert(int{MatrixX::SizeAtCompileTime} == int{MatrixY::SizeAtCompileTime});
  return std::memcmp(X.data(), Y.data(), sizeof(double) * X.size()) == 0;
}

}  // namespace

template <int N>
double FixedCareSolver<N>::Residual(const Factor& F, const Matrix& P) {
  // P A rather than A'P: P is symmetric, so P A = (A'P)', and the product is then column axpys
  // (vectorised) instead of dot products, one per nonzero of A. A SDC A(x) is mostly structure
  // (integrator chains): the robot's has 9 nonzeros of 25.
  for (int j = 0; j < N; ++j) {
    Eigen::Matrix<double, N, 1> column = Eigen::Matrix<double, N, 1>::Zero();
    for (int k = a_column_start_[j]; k < a_column_start_[j + 1]; ++k)
      column += a_nonzeros_[k].value * P.col(a_nonzeros_[k].row);
    PA_.col(j) = column;
  }
  // Column by column: fixed-size kernels whatever F's (runtime) rank; r = 1 for the robot.
  PF_.resize(N, F.cols());
  for (Eigen::Index c = 0; c < F.cols(); ++c) PF_.col(c).noalias() = P * F.col(c);
  // The residual is symmetric: only its upper triangle is formed, packed as the Newton operator
  // takes it. Rank one (the robot) needs no PGP matrix at all, and ||PGP||_F = ||PF||^2.
  double pgp_norm;
  int k = 0;
  if (F.cols() == 1) {
    const auto pf = PF_.col(0);
#pragma GCC unroll 8
    for (int j = 0; j < N; ++j)
#pragma GCC unroll 8
      for (int i = 0; i <= j; ++i, ++k)
        res_(k) = PA_(i, j) + PA_(j, i) - pf(i) * pf(j) + q_kept_(i, j);
    pgp_norm = pf.squaredNorm();
  } else {
    OuterProducts(PF_, PGP_);
    for (int j = 0; j < N; ++j)
      for (int i = 0; i <= j; ++i, ++k)
        res_(k) = PA_(i, j) + PA_(j, i) - PGP_(i, j) + q_kept_(i, j);
    pgp_norm = PGP_.norm();
  }
  const double r = PackedNorm(res_);
  res_norm_ = r;
  // CareRelativeResidual's denominator, so the tolerance means what it means for SolveCare.
  const double denom = 2.0 * PA_.norm() + pgp_norm + q_norm_;
  return denom == 0.0 ? r : r / denom;
}

// Row (i, j), i <= j, of the operator E -> Ac'E + E Ac on packed symmetric E:
//   (Ac'E)(i, j) = sum_m Ac(m, i) E(m, j),  (E Ac)(i, j) = sum_m E(i, m) Ac(m, j).
template <int N>
void FixedCareSolver<N>::Factorise(const Matrix& Ac) {
  L_.setZero();
#pragma GCC unroll 8
  for (int j = 0; j < N; ++j)
#pragma GCC unroll 8
    for (int i = 0; i <= j; ++i) {
      const int row = Index(i, j);
#pragma GCC unroll 8
      for (int m = 0; m < N; ++m) {
        L_(row, Index(m, j)) += Ac(m, i);
        L_(row, Index(i, m)) += Ac(m, j);
      }
    }
  // Chord steps reuse the operator many times (about 70 updates per factorisation along a run at
  // dt = 0.1 ms), so its explicit inverse pays: a step is then one dense matrix-vector product
  // instead of two dependent triangular sweeps. Gauss-Jordan with partial pivoting on contiguous
  // rows, in place: Eigen's PartialPivLU::inverse() for this size goes through its blocked GEMM
  // machinery and cost a fifth of a basin sweep.
  constexpr int K = kUnknowns;
  int pivot_row[K];
  double largest = 0.0, smallest = 0.0;
  for (int k = 0; k < K; ++k) {
    int p = k;
    double best = std::abs(L_(k, k));
    for (int i = k + 1; i < K; ++i)
      if (std::abs(L_(i, k)) > best) best = std::abs(L_(p = i, k));
    // A zero pivot means Ac has eigenvalues summing to zero (e.g. on the imaginary axis): no
    // unique correction. Judged at the end against the largest pivot: scale-aware, since the
    // operator's entries carry A's units.
    if (!(best > 0.0) || !std::isfinite(best)) {
      have_operator_ = false;
      return;
    }
    largest = k == 0 ? best : std::max(largest, best);
    smallest = k == 0 ? best : std::min(smallest, best);
    pivot_row[k] = p;
    if (p != k) L_.row(k).swap(L_.row(p));
    const double inv = 1.0 / L_(k, k);
    L_(k, k) = 1.0;
    L_.row(k) *= inv;
    for (int i = 0; i < K; ++i) {
      if (i == k) continue;
      const double f = L_(i, k);
      if (f == 0.0) continue;
      L_(i, k) = 0.0;
      L_.row(i) -= f * L_.row(k);
    }
  }
  for (int k = K - 1; k >= 0; --k)  // the row swaps, undone as column swaps of the inverse
    if (pivot_row[k] != k) L_.col(k).swap(L_.col(pivot_row[k]));
  have_operator_ = smallest > 1e-14 * largest && internal::AllFinite(L_);
  if (have_operator_) {  // to column-major: SolveOperator runs down columns
    inverse_.template topRows<kUnknowns>() = L_;
    inverse_.template bottomRows<kPadded - kUnknowns>().setZero();
  }
}

template <int N>
void FixedCareSolver<N>::SolveOperator() {
  // Column-oriented: each column is an axpy over a compile-time length, unrolled and vectorised,
  // into a local accumulator the compiler can keep in registers (a member is stored and reloaded
  // after every column).
  Eigen::Matrix<double, kPadded, 1> acc = inverse_.col(0) * rhs_(0);
  // Not unrolled further: fully unrolled it cut instructions but timed slower (21 x 11 packets
  // of straight-line code for 6 states); unrolling Factorise's row loop gained nothing.
  for (int j = 1; j < kUnknowns; ++j) acc.noalias() += inverse_.col(j) * rhs_(j);
  rhs_ = acc.template head<kUnknowns>();
}

template <int N>
bool FixedCareSolver<N>::PositiveDefinite(const Matrix& M) {
  // Column-by-column LDL': M = L D L' with L unit lower; D(k) > 0 for all k iff M > 0.
  Matrix W = M;
#pragma GCC unroll 8
  for (int k = 0; k < N; ++k) {
    const double d = W(k, k);
    if (!(d > 0.0)) return false;
    const double inv = 1.0 / d;
#pragma GCC unroll 8
    for (int j = k + 1; j < N; ++j) {
      const double l = W(j, k) * inv;
#pragma GCC unroll 8
      for (int i = j; i < N; ++i) W(i, j) -= l * W(i, k);
    }
  }
  return true;
}

// Along a run P moves a little per update, so positive definiteness is proven once with a margin
// and then inherited. In the unit-diagonal scaling S = D^-1/2 P D^-1/2 (D = diag(P), a congruence:
// S > 0 iff P > 0): if Sc - mu I > 0 then lambda_min(Sc) > mu, and any S with ||S - Sc||_F < mu / 2
// has lambda_min(S) > mu / 2 > 0 (Weyl). The scaling matters: the saturated model's P has
// diagonal entries decades apart, and a radius from the smallest of them, unscaled, was renewed
// at nearly every update. mu is learned: it grows slowly (5 %) while the shifted LDL' passes and
// halves when it fails, so a renewal usually costs one factorisation, as the plain test did.
template <int N>
bool FixedCareSolver<N>::CertifyPositive(const Matrix& P) {
  if ((P - certified_P_).cwiseProduct(pd_scale_).squaredNorm() < pd_radius2_) return true;
  pd_radius2_ = 0.0;
  const Eigen::Matrix<double, N, 1> d = P.diagonal();
  if (!(d.minCoeff() > 0.0)) return false;  // a positive definite P has a positive diagonal
  const Eigen::Matrix<double, N, 1> s = d.cwiseSqrt().cwiseInverse();
  const double mu = shift_fraction_;
  Matrix S = s.asDiagonal() * P * s.asDiagonal();
  S.diagonal().array() -= mu;
  if (PositiveDefinite(S)) {
    certified_P_ = P;
    pd_scale_.noalias() = s * s.transpose();
    pd_radius2_ = 0.25 * mu * mu;
    shift_fraction_ = std::min(0.5, 1.05 * shift_fraction_);
    return true;
  }
  shift_fraction_ = std::max(1e-6, 0.5 * shift_fraction_);  // floored: it must be able to regrow
  return PositiveDefinite(P);
}

template <int N>
double FixedCareSolver<N>::DiagonalFloor(const Matrix& Q) {
  for (int j = 0; j < N; ++j)
    for (int i = 0; i < N; ++i)
      if (i != j && Q(i, j) != 0.0) return 0.0;
  return Q.diagonal().minCoeff();
}

template <int N>
double FixedCareSolver<N>::PackedNorm(const Vector& v) {
  double diagonal = 0.0, off_diagonal = 0.0;
#pragma GCC unroll 8
  for (int j = 0, k = 0; j < N; ++j, ++k) {
#pragma GCC unroll 8
    for (int i = 0; i < j; ++i, ++k) off_diagonal += v(k) * v(k);
    diagonal += v(k) * v(k);
  }
  return std::sqrt(diagonal + 2.0 * off_diagonal);
}

template <int N>
void FixedCareSolver<N>::AddPacked(double scale, const Vector& v, Matrix& M) {
#pragma GCC unroll 8
  for (int j = 0, k = 0; j < N; ++j)
#pragma GCC unroll 8
    for (int i = 0; i <= j; ++i, ++k) {
      M(i, j) += scale * v(k);
      M(j, i) = M(i, j);
    }
}

template <int N>
void FixedCareSolver<N>::Predict(Matrix& P) const {
  if (have_last3_)
    P = 4.0 * (Entry() + Start(1)) - 6.0 * Start(0) - Start(2);
  else if (have_last2_)
    P = 3.0 * (Entry() - Start(0)) + Start(1);
  else
    P = 2.0 * Entry() - Start(0);
}

template <int N>
FixedCareStop FixedCareSolver<N>::Solve(ConstMap A, const Factor& F, ConstMap Q, Map P_out,
                                        const FixedCareOptions& options,
                                        FixedCareSummary& summary) {
  summary = FixedCareSummary{};
  Matrix& P = P_;
  bool used_extrapolation = false;
  auto stop = [&](FixedCareStop why) {
    // Trust the predictor next time only after it served a one-step solve.
    extrapolation_won_ =
        why == FixedCareStop::kConverged && used_extrapolation && summary.steps <= 1;
    return summary.stop = why;
  };
  if (!internal::AllFinite(A) || !internal::AllFinite(F)) return stop(FixedCareStop::kNotFinite);
  if (!have_q_ || !SameBits(Q, q_kept_)) {  // q_kept_ is finite: a non-finite Q lands here
    if (!internal::AllFinite(Q)) return stop(FixedCareStop::kNotFinite);
    q_kept_ = Q;
    q_norm_ = Q.norm();
    q_floor_ = DiagonalFloor(Q);
    have_q_ = true;
  }
  // With branches, not branch-free: A's pattern is the same at every update, so they are always
  // predicted, and the branch-free form (fewer instructions) timed slower.
  int nonzeros = 0;
  for (int j = 0; j < N; ++j) {
    a_column_start_[j] = nonzeros;
#pragma GCC unroll 8
    for (int m = 0; m < N; ++m)
      if (A(m, j) != 0.0) a_nonzeros_[nonzeros++] = {m, A(m, j)};
  }
  a_column_start_[N] = nonzeros;
  // The caller hands back the P this solver returned: its polished copy (that P plus the
  // correction the acceptance test formed), which the last accepted solve left in Entry(), is the
  // better point for the prediction and the start. The polish is never returned itself (its
  // residual is unknown), only predicted from. Both are finite and exactly symmetric, so only a P
  // from elsewhere needs the check and the symmetrising.
  if (!(have_polished_ && SameBits(P_out, returned_))) {
    if (!internal::AllFinite(P_out)) return stop(FixedCareStop::kNotFinite);
    Entry() = 0.5 * (P_out + P_out.transpose());
  }

  // Along a trajectory P moves smoothly: the cubic through the last four solutions predicts the
  // next to O(dt^4) (linear: O(dt^2); along the 60 deg run at dt = 0.1 ms, with one step still
  // forced then, steps per update fell from 1.24 to 1.02; see BENCHMARKS.md for today's counts).
  // Kept only when its residual is smaller, so a jump costs one residual; while it keeps winning
  // (and the solve needs one step) its rival is not evaluated.
  const bool extrapolate = have_last_ && options.extrapolate;
  double rel;
  if (extrapolate && extrapolation_won_) {
    Predict(P);
    rel = Residual(F, P);
    used_extrapolation = true;
  } else {
    P = Entry();
    rel = Residual(F, P);
    if (extrapolate) {
      saved_res_ = res_;
      saved_res_norm_ = res_norm_;
      saved_pf_ = PF_;
      Predict(P);
      const double extrapolated = Residual(F, P);
      if (extrapolated < rel) {
        rel = extrapolated;
        used_extrapolation = true;
      } else {
        P = Entry();
        res_ = saved_res_;
        res_norm_ = saved_res_norm_;
        PF_ = saved_pf_;
      }
    }
  }
  // Each pass forms the correction the operator gives the current P (a Newton step when it was
  // just factorised, a chord step otherwise), then either accepts P or applies it. P is accepted
  // when its residual meets the tolerance and that correction, P's first-order error, is small:
  // with one predictor variant a residual of 1e-12 alone let through a P off by 3.2e-10. A stale
  // operator's correction is scaled by 1 / (1 - rho), rho the residual contraction of its last
  // step, and not trusted at all past rho = 1/2.
  bool refactor = !have_operator_;
  double rho = have_operator_ ? last_contraction_ : 1.0;
  for (;;) {
    if (!std::isfinite(rel)) return stop(FixedCareStop::kNotFinite);
    const bool may_accept = rel <= options.residual_tolerance && summary.steps >= options.min_steps;
    bool fresh = false;
    auto factorise = [&] {
      Ac_.noalias() = F * PF_.transpose();  // G P = F (PF)'
      Ac_ = A - Ac_;
      Factorise(Ac_);
      ++summary.factorisations;
      fresh = true;
      rho = 0.0;
    };
    if (!have_operator_ || (refactor && !(may_accept && rho <= 0.5))) {
      factorise();
      if (!have_operator_) return stop(FixedCareStop::kSingularOperator);
    }
    rhs_ = -res_;
    SolveOperator();
    if (may_accept && rho <= 0.5 &&
        PackedNorm(rhs_) <= (1.0 - rho) * options.correction_tolerance * P.norm()) {
      // P's first-order error is the correction just formed (rhs_): P + correction is far more
      // accurate (a predictor through four solutions amplifies their errors fifteenfold). It is
      // the next start, stored once P is certified.
      break;
    }
    if (summary.steps == options.max_steps) {
      summary.relative_residual = rel;
      return stop(FixedCareStop::kNoConvergence);
    }
    if (refactor && !fresh) {  // the stale estimate did not accept P: step from a fresh operator
      factorise();
      if (!have_operator_) return stop(FixedCareStop::kSingularOperator);
      rhs_ = -res_;
      SolveOperator();
    }
    Pprev_ = P;
    AddPacked(1.0, rhs_, P);
    ++summary.steps;
    const double next = Residual(F, P);
    // A chord step from a stale operator that contracts too little: the next step is a full
    // Newton step from a fresh factorisation. A chord step that made things worse is undone. A
    // full Newton step is kept even when the residual grew: from a far start Newton's residual is
    // not monotone (its P is, from a stabilising start), and max_steps bounds the attempt.
    refactor = !(next <= options.refactor_ratio * rel);
    if (!(next < rel) && !fresh) {
      P = Pprev_;
      rel = Residual(F, P);
      rho = 1.0;
      continue;
    }
    rho = rel > 0.0 ? next / rel : 0.0;
    rel = next;
  }
  last_contraction_ = rho;
  summary.relative_residual = rel;

  // Lyapunov certificate: P > 0 and W = -(Ac'P + P Ac) > 0 imply Ac Hurwitz. With the last
  // residual's pieces, W = Q + PGP - Res(P) exactly (PF_ is that P's), so only PGP is formed.
  // Since PGP >= 0, lambda_min(W) >= lambda_min(Q) - ||Res||_2: for a diagonal Q (the usual
  // weights) whose smallest entry exceeds ||Res||_F, W > 0 without a factorisation.
  if (!CertifyPositive(P)) return stop(FixedCareStop::kNotCertified);
  if (!(q_floor_ > res_norm_)) {
    OuterProducts(PF_, work_);
    work_ += q_kept_;
    AddPacked(-1.0, res_, work_);
    if (!PositiveDefinite(work_)) return stop(FixedCareStop::kNotCertified);
  }
  returned_ = P;
  P_out = P;
  newest_ = (newest_ + 1) & 3;
  have_last3_ = have_last2_;
  have_last2_ = have_last_;
  have_last_ = true;
  // The polish, straight into the next solve's start: the slot that held last3 (read only by the
  // prediction, above), so a P handed back costs no copy.
  Entry() = P;
  AddPacked(1.0, rhs_, Entry());
  have_polished_ = true;
  return stop(FixedCareStop::kConverged);
}

template class FixedCareSolver<1>;
template class FixedCareSolver<2>;
template class FixedCareSolver<3>;
template class FixedCareSolver<4>;
template class FixedCareSolver<5>;
template class FixedCareSolver<6>;
template class FixedCareSolver<7>;
template class FixedCareSolver<8>;

}  // namespace nfoc
