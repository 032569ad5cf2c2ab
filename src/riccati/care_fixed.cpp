#include "nfoc/riccati/care_fixed.hpp"

#include <cmath>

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

template <int N>
double FixedCareSolver<N>::Residual(const Matrix& A, const Matrix& G, const Matrix& Q,
                                    const Matrix& P) {
  AtP_.noalias() = A.transpose() * P;
  GP_.noalias() = G * P;
  PGP_.noalias() = P * GP_;
  res_ = AtP_ + AtP_.transpose() - PGP_ + Q;
  // CareRelativeResidual's denominator, so the tolerance means what it means for SolveCare.
  const double denom = 2.0 * AtP_.norm() + PGP_.norm() + Q.norm();
  const double r = res_.norm();
  return denom == 0.0 ? r : r / denom;
}

// Row (i, j), i <= j, of the operator E -> Ac'E + E Ac on packed symmetric E:
//   (Ac'E)(i, j) = sum_m Ac(m, i) E(m, j),  (E Ac)(i, j) = sum_m E(i, m) Ac(m, j).
template <int N>
void FixedCareSolver<N>::Factorise(const Matrix& Ac) {
  L_.setZero();
  for (int j = 0; j < N; ++j)
    for (int i = 0; i <= j; ++i) {
      const int row = Index(i, j);
      for (int m = 0; m < N; ++m) {
        L_(row, Index(m, j)) += Ac(m, i);
        L_(row, Index(i, m)) += Ac(m, j);
      }
    }
  lu_.compute(L_);
  const auto d = lu_.matrixLU().diagonal().cwiseAbs();
  // A zero pivot means Ac has eigenvalues summing to zero (e.g. on the imaginary axis): no
  // unique correction. Scale-aware, since the operator's entries carry A's units.
  have_operator_ = d.allFinite() && d.minCoeff() > 1e-14 * d.maxCoeff();
}

template <int N>
FixedCareStop FixedCareSolver<N>::Solve(const Matrix& A, const Matrix& G, const Matrix& Q,
                                        Matrix& P, const FixedCareOptions& options,
                                        FixedCareSummary& summary) {
  summary = FixedCareSummary{};
  auto stop = [&](FixedCareStop why) { return summary.stop = why; };
  if (!A.allFinite() || !G.allFinite() || !Q.allFinite() || !P.allFinite())
    return stop(FixedCareStop::kNotFinite);
  P = 0.5 * (P + P.transpose()).eval();
  entry_ = P;

  double rel = Residual(A, G, Q, P);
  // Along a trajectory P moves smoothly: the linear extrapolation from the last two solutions is
  // a second-order predictor. Kept only when its residual is smaller, so a jump costs one residual.
  if (have_last_ && options.extrapolate) {
    Pprev_ = P;
    saved_res_ = res_;
    saved_pgp_ = PGP_;
    P = 2.0 * Pprev_ - last_;
    const double extrapolated = Residual(A, G, Q, P);
    if (extrapolated < rel) {
      rel = extrapolated;
    } else {
      P = Pprev_;
      res_ = saved_res_;
      PGP_ = saved_pgp_;
    }
  }
  bool refactor = !have_operator_;
  while (!(rel <= options.residual_tolerance) || summary.steps < options.min_steps) {
    if (!std::isfinite(rel)) return stop(FixedCareStop::kNotFinite);
    if (summary.steps == options.max_steps) {
      summary.relative_residual = rel;
      return stop(FixedCareStop::kNoConvergence);
    }
    const bool fresh = refactor;
    if (refactor) {
      Ac_.noalias() = G * P;
      Ac_ = A - Ac_;
      Factorise(Ac_);
      ++summary.factorisations;
      if (!have_operator_) return stop(FixedCareStop::kSingularOperator);
    }
    for (int j = 0; j < N; ++j)
      for (int i = 0; i <= j; ++i) rhs_(Index(i, j)) = -0.5 * (res_(i, j) + res_(j, i));
    rhs_ = lu_.solve(rhs_).eval();
    Pprev_ = P;
    for (int j = 0; j < N; ++j)
      for (int i = 0; i <= j; ++i) {
        P(i, j) += rhs_(Index(i, j));
        if (i != j) P(j, i) = P(i, j);
      }
    ++summary.steps;
    const double next = Residual(A, G, Q, P);
    // A chord step from a stale operator that contracts too little: the next step is a full
    // Newton step from a fresh factorisation. A fresh one that does not help at all is divergence.
    refactor = !(next <= options.refactor_ratio * rel);
    if (!(next < rel)) {
      if (fresh) {
        summary.relative_residual = next;
        return stop(FixedCareStop::kNoConvergence);
      }
      P = Pprev_;  // a stale operator made it worse: undo, and take a Newton step instead
      rel = Residual(A, G, Q, P);
      continue;
    }
    rel = next;
  }
  summary.relative_residual = rel;

  // Lyapunov certificate: P > 0 and W = -(Ac'P + P Ac) > 0 imply Ac Hurwitz. With the last
  // residual's pieces, W = Q + PGP - Res(P) exactly (PGP_ is that P's), so no product is needed.
  llt_.compute(P);
  if (llt_.info() != Eigen::Success) return stop(FixedCareStop::kNotCertified);
  GP_ = Q + PGP_ - res_;
  llt_.compute(GP_);
  if (llt_.info() != Eigen::Success) return stop(FixedCareStop::kNotCertified);
  last_ = entry_;
  have_last_ = true;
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
