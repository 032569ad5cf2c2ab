#pragma once
// A fixed-size, warm-started CARE solver for the NFOC inner loop: A'P + PA - PGP + Q = 0 with
// G = B R^-1 B' = F F', from a nearby P (the previous update's), by Newton's method on the
// residual. G comes as its factor F (n x r): PGP = (PF)(PF)' costs 2n^2 r instead of 2n^3, and
// when the inputs act through one direction (the robot's two motors share B's column) r = 1.
//
// Why it is fast: for n <= 8 every matrix lives on the stack, and the Newton (Lyapunov) operator
// E -> Ac'E + E Ac, Ac = A - GP, is a dense n(n+1)/2 square system that is inverted once and
// then reused while it still contracts (a chord iteration): between consecutive updates the state
// moves little, so one inversion serves many updates, and from a cubic prediction of P an update
// costs one or two residuals and one or two matrix-vector products. Why it is safe: a solution is
// accepted only when its relative residual meets the tolerance, the correction the operator would
// still give it (its first-order error) is below correction_tolerance, and a Lyapunov certificate
// proves A - GP Hurwitz (P > 0 and -(Ac'P + P Ac) > 0, by LDL' factorisations or, for the second,
// a bound from a diagonal Q); the stabilising solution is the only one with that property, so an
// accepted P is the stabilising P to that accuracy. Anything else is a typed stop, and the caller
// falls back to the reference solver.
#include <string>
#include <string_view>

#include <Eigen/Core>

namespace nfoc {

/// Why FixedCareSolver::Solve stopped.
enum class FixedCareStop {
  kConverged,         ///< residual at or below the tolerance, closed loop certified Hurwitz
  kNotFinite,         ///< a non-finite entry in A, G, Q or the warm start
  kSingularOperator,  ///< the Lyapunov operator at A - GP could not be factorised
  kNoConvergence,     ///< the residual did not reach the tolerance within max_steps
  kNotCertified,      ///< converged, but P or -(Ac'P + P Ac) is not positive definite
};
const char* ToString(FixedCareStop stop);
/// Inverts ToString. @throws InputError(field) for any other name, listing the accepted ones.
FixedCareStop ParseFixedCareStop(std::string_view name, std::string_view field = "stop");

struct FixedCareOptions {
  /// Accept P when CareRelativeResidual (the reference's definition) is at or below this.
  double residual_tolerance = 1e-12;
  /// Correction steps (triangular solves) allowed per Solve.
  int max_steps = 6;
  /// Accept P only when the correction the operator would give it next (its first-order error)
  /// is at most this relative to ||P||_F, so the residual test alone cannot pass a P that is off
  /// by cond * residual. 1e-11 leaves a factor of 10 to the fast path's 1e-10 promise.
  double correction_tolerance = 1e-11;
  /// Correction steps taken even when the start already passes both tests.
  int min_steps = 0;
  /// A step that shrinks the residual by less than this factor triggers a fresh factorisation
  /// of the operator at the current P (a full Newton step next).
  double refactor_ratio = 0.01;
  /// Start from the extrapolation of the last converged solves' warm starts (cubic once four are
  /// known: 4 P - 6 P1 + 4 P2 - P3) when that has the smaller residual. While it keeps winning
  /// within one step, only its residual is computed.
  bool extrapolate = true;

  /// residual_tolerance in (0, 1), correction_tolerance > 0, max_steps in [0, 1000], min_steps
  /// in [0, max_steps], refactor_ratio in [0, 1]: false and a message naming the field
  /// otherwise. Solve assumes valid options (it is the inner loop, and NfocController forms them
  /// from a validated WarmStartOptions): a caller with options of its own checks them once.
  bool IsValid(std::string* why) const;
  /// @throws InputError("FixedCareOptions", why) when !IsValid(&why).
  void Validate() const;
};

struct FixedCareSummary {
  FixedCareStop stop = FixedCareStop::kNoConvergence;
  int steps = 0;                  ///< correction steps taken
  int factorisations = 0;         ///< of them, how many refactorised the operator
  double relative_residual = -1;  ///< at the returned P
};

template <int N>
class FixedCareSolver {
  static_assert(N >= 1 && N <= 8, "FixedCareSolver is for small n; use SolveCare beyond");

 public:
  using Matrix = Eigen::Matrix<double, N, N>;
  static constexpr int kMaxFactorColumns = 8;
  /// G's factor: n rows, at most 8 columns (a one-row matrix must be row-major in Eigen).
  using Factor = Eigen::Matrix<double, N, Eigen::Dynamic,
                               N == 1 ? Eigen::RowMajor : Eigen::ColMajor, N, kMaxFactorColumns>;
  static constexpr int kUnknowns = N * (N + 1) / 2;

  /// Views of a caller's column-major n x n storage (a dynamic-size matrix of the right size):
  /// the controller's A, Q and P are solved in place, with no copy in or out.
  using ConstMap = Eigen::Map<const Matrix>;
  using Map = Eigen::Map<Matrix>;

  /// Solves from the P passed in (a nearby solution), with G = F F'. On kConverged P holds the
  /// stabilising solution; otherwise P is untouched and the caller must solve afresh (summary
  /// says how far the attempt got). Does no heap allocation.
  FixedCareStop Solve(ConstMap A, const Factor& F, ConstMap Q, Map P,
                      const FixedCareOptions& options, FixedCareSummary& summary);
  FixedCareStop Solve(const Matrix& A, const Factor& F, const Matrix& Q, Matrix& P,
                      const FixedCareOptions& options, FixedCareSummary& summary) {
    return Solve(ConstMap(A.data()), F, ConstMap(Q.data()), Map(P.data()), options, summary);
  }

  /// P F at the P the last kConverged Solve returned: with G = B R^-1 B' and F = B T (T T' =
  /// R^-1), the gain is K = R^-1 B' P = T (PF)', with no product by P.
  const Factor& SolutionTimesFactor() const { return PF_; }

  /// Forget the factorised operator (e.g. after the caller replaced P from elsewhere). Solve
  /// works either way; this only avoids one wasted chord step from a stale operator.
  void Invalidate() { have_operator_ = extrapolation_won_ = false; }
  /// Also forget the previous solution used for extrapolation (a new, unrelated sequence).
  void Reset() {
    have_operator_ = have_last_ = have_last2_ = have_last3_ = extrapolation_won_ = false;
  }

 private:
  // The inverse's columns padded to an even length (a zero last row when kUnknowns is odd), so
  // each is whole, aligned SSE2 packets: the 6-state model's 21 unknowns made every other column
  // start mid-packet, with a scalar tail on each.
  static constexpr int kPadded = (kUnknowns + 1) / 2 * 2;
  using OperatorMatrix = Eigen::Matrix<double, kPadded, kUnknowns>;
  using Vector = Eigen::Matrix<double, kUnknowns, 1>;

  // Residual A'P + PA - PGP + Q, packed, into res_ (PF_ for that P), relative to the reference's
  // denominator. A is the one whose nonzeros Solve put in a_nonzeros_; Q is q_kept_.
  double Residual(const Factor& F, const Matrix& P);
  void Factorise(const Matrix& Ac);
  // rhs_ <- L^-1 rhs_ with the factorised operator's explicit inverse.
  void SolveOperator();
  // M += scale * S for a symmetric S given packed; M comes out exactly symmetric, from its upper
  // triangle.
  static void AddPacked(double scale, const Vector& v, Matrix& M);
  // ||S||_F of a symmetric S from its packed upper triangle.
  static double PackedNorm(const Vector& v);
  // The extrapolated start from this solve's warm start and the previous ones (last, last2,
  // last3): the polynomial through as many as are known (up to cubic), one step ahead.
  void Predict(Matrix& P) const;
  // Warm starts in a ring, so an accepted solve moves an index instead of three matrices:
  // last = starts_[newest_], last2 and last3 the two before it, this solve's at Entry().
  const Matrix& Start(int back) const { return starts_[(newest_ - back) & 3]; }
  Matrix& Entry() { return starts_[(newest_ + 1) & 3]; }
  const Matrix& Entry() const { return starts_[(newest_ + 1) & 3]; }
  // P > 0, usually without a factorisation: see the definition.
  bool CertifyPositive(const Matrix& P);
  // Positive definiteness by an LDL' without pivoting: every pivot > 0 (no square roots).
  static bool PositiveDefinite(const Matrix& M);
  // lambda_min(Q) when Q is diagonal, else 0 (no cheap bound).
  static double DiagonalFloor(const Matrix& Q);

  static constexpr int Index(int i, int j) {  // packed upper triangle, column by column
    return i <= j ? j * (j + 1) / 2 + i : i * (i + 1) / 2 + j;
  }

  // P_ is the P being solved for; the caller's is written only when it is accepted.
  Matrix P_, PA_, PGP_, Ac_, Pprev_, work_;
  Matrix starts_[4];
  int newest_ = 0;
  Factor PF_, saved_pf_;
  // Q and what is derived from it, recomputed only when Q changes (a weight schedule).
  Matrix q_kept_;
  double q_norm_ = 0.0, q_floor_ = 0.0;
  bool have_q_ = false;
  // A P proven positive definite in the scaling S = D^-1/2 P D^-1/2, D = diag(certified_P_), with
  // lambda_min(S) > 2 sqrt(pd_radius2_): every symmetric P whose scaled difference from it,
  // (P - certified_P_) .* pd_scale_, is within Frobenius distance sqrt(pd_radius2_) is positive
  // definite (Weyl, and congruence keeps definiteness). 0: none yet.
  Matrix certified_P_ = Matrix::Zero();
  Matrix pd_scale_ = Matrix::Zero();  // d^-1/2 (d^-1/2)', d = diag(certified_P_)
  double pd_radius2_ = 0.0;
  double shift_fraction_ = 0.01;  // mu, relative to S's unit diagonal, for the next renewal
  // The operator, then (in place) its inverse, row-major for Gauss-Jordan's row operations.
  Eigen::Matrix<double, kUnknowns, kUnknowns, Eigen::RowMajor> L_;
  OperatorMatrix inverse_;
  Vector res_, saved_res_;  // residuals, packed (they are symmetric)
  Vector rhs_;
  double res_norm_ = 0.0, saved_res_norm_ = 0.0;  // ||Res||_F of res_, saved_res_
  struct ANonzero {
    int row;
    double value;
  };
  // The nonzeros of the A being solved for, column j's in [a_column_start_[j], [j + 1]).
  ANonzero a_nonzeros_[N * N];
  int a_column_start_[N + 1] = {};
  bool have_operator_ = false;
  bool have_last_ = false;   // Start(0) holds the warm start of the last converged solve
  bool have_last2_ = false;  // Start(1) holds the one before it
  bool have_last3_ = false;  // and Start(2) the one before that
  // The last P returned; when have_polished_, Entry() holds it plus its last correction.
  Matrix returned_;
  bool have_polished_ = false;
  // Whether the last solve's extrapolated start beat the previous P: then only its residual is
  // computed (one residual per update instead of two); a loss switches back for one update.
  bool extrapolation_won_ = false;
  // The residual contraction of the operator's last step (0 right after a factorisation).
  double last_contraction_ = 1.0;
};

extern template class FixedCareSolver<1>;
extern template class FixedCareSolver<2>;
extern template class FixedCareSolver<3>;
extern template class FixedCareSolver<4>;
extern template class FixedCareSolver<5>;
extern template class FixedCareSolver<6>;
extern template class FixedCareSolver<7>;
extern template class FixedCareSolver<8>;

}  // namespace nfoc
