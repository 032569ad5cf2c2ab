#pragma once
// The CARE A'P + PA - P B R^-1 B' P + Q = 0 in arbitrary precision (MPFR), for the states where
// double precision cannot certify a stabilising solution.
//
// Why it is needed: the saturation-augmented robot (Eq. 16-17) winds x6 up far past the voltage
// limit, where phi(x6)/x6 = lambda/|x6|. P's entries then grow like x6^2 while the slowest
// closed-loop poles approach the imaginary axis, so a certificate that the closed loop is Hurwitz
// needs an absolute residual below Q's smallest eigenvalue: about log2(||A'P|| / lambda_min(Q))
// bits, two decimal digits per decade of x6 (reading-notes item 14).
//
// Method, all in the working precision:
//  - Newton-Kleinman in correction form, (A - GP)'X + X(A - GP) = -Res(P), P <- P + X, with the
//    Lyapunov equation solved as its n(n+1)/2 linear system by LU with partial pivoting; started
//    from the last certified P (a warm start) or from a caller's double-precision P;
//  - when no warm start converges: Newton's iteration for the sign of the Hamiltonian with norm
//    scaling, P from [W12; W22 + I] P = -[W11 + I; W21], then the same Newton-Kleinman polish.
// Certificate (every accepted P): relative residual (as CareRelativeResidual) at or below the
// tolerance, and a Lyapunov function V of the closed loop, so that A - GP is Hurwitz. With Q > 0,
// V = x'Px: P > 0 and Q + PGP - Res(P) = -((A - GP)'P + P(A - GP)) > 0. With Q singular or
// indefinite that matrix can be singular at any precision (its rank is at most rank(Q) + m), so
// V = x'Xx with (A - GP)'X + X(A - GP) = -I: X > 0 and -((A - GP)'X + X(A - GP)) > 0. Each
// definiteness by Cholesky with a pivot margin.
//
// MPFR is called directly, not through Boost.Multiprecision: Debian 12's Boost (1.74) keeps one
// process-wide default precision for its variable-precision type, so two threads solving at two
// precisions would race and the results would depend on the thread count.
#include <memory>
#include <string>

#include <Eigen/Core>

#include "nfoc/riccati/care.hpp"

namespace nfoc {

struct MultiprecisionCareOptions {
  static constexpr int kMinBits = 64;
  static constexpr int kMaxBits = 65536;
  int bits = 256;  ///< working precision (significand bits), in [kMinBits, kMaxBits]
  double residual_tolerance = 1e-12;  ///< on the relative residual, in (0, 1)
  int max_newton_steps = 40;          ///< Newton-Kleinman steps per start, in [1, 200]
  int max_sign_iterations = 400;      ///< sign-function iterations, in [1, 2000]
  /// False: where every warm start failed and one of them reached the residual tolerance but
  /// not the certificate (summary's precision_short), return without the full solve, for a
  /// caller that raises the precision next. At a precision too low for the certificate the
  /// sign iteration rarely certifies either and costs as much as 20 to 400 Newton steps.
  bool full_solve_when_precision_short = true;
  /// False and a message naming the field when a value is outside the range above.
  bool IsValid(std::string* why) const;
  /// @throws InputError("MultiprecisionCareOptions", why) when !IsValid(&why).
  void Validate() const;
};

struct MultiprecisionCareSummary {
  /// kSuccess (certified), kNonFiniteInput, kRNotPositiveDefinite, kImaginaryAxisEigenvalues
  /// (the sign function counted the wrong number of stable eigenvalues), kInaccurate (no start
  /// reached the certificate at this precision).
  CareStatus status = CareStatus::kNotSolved;
  std::string message = "not solved";
  int bits = 0;                     ///< the working precision of this solve
  double relative_residual = -1.0;  ///< of the returned (or last) P, in the working precision
  int newton_steps = 0;             ///< over every start tried
  int sign_iterations = 0;          ///< 0 when a warm start was certified
  bool warm_started = false;        ///< the accepted P came from a warm start
  /// A start reached the residual tolerance but not the certificate: more precision may
  /// certify it, whatever the sign function counted.
  bool precision_short = false;
  /// The sign iteration ran out of iterations without converging: the Hamiltonian has
  /// eigenvalues on or so near the imaginary axis that the iteration barely moves them, which
  /// more precision does not change.
  bool sign_iteration_exhausted = false;
  /// The accepted P was certified through X (Q not positive definite), not through x'Px.
  bool closed_loop_certificate = false;
  bool IsUsable() const { return status == CareStatus::kSuccess; }
};

/// One solver per problem size (n states, m inputs); its scratch is allocated once per
/// precision. Keeps the last certified P as the next solve's warm start. Not thread-safe: one per
/// controller, one controller per thread.
class MultiprecisionCareSolver {
 public:
  /// @throws InputError for n < 1 or m < 1.
  MultiprecisionCareSolver(Eigen::Index n, Eigen::Index m);
  ~MultiprecisionCareSolver();
  MultiprecisionCareSolver(const MultiprecisionCareSolver&) = delete;
  MultiprecisionCareSolver& operator=(const MultiprecisionCareSolver&) = delete;

  /// Solves for the stabilising P at options.bits. On success P(), K() and ApplyGain() refer to
  /// it; on failure the warm start is kept as it was.
  /// @throws InputError for wrong sizes or invalid options (numerical trouble is a status).
  const MultiprecisionCareSummary& Solve(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                         const Eigen::Ref<const Eigen::MatrixXd>& B,
                                         const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                         const Eigen::Ref<const Eigen::MatrixXd>& R,
                                         const MultiprecisionCareOptions& options);

  /// As Solve above for weights beyond double's range: the weights used are D Q D with
  /// D = diag(2^q_exponents(i)), formed exactly in MPFR. When the exponents differ from the last
  /// solve's, the warm start is carried over as D' P D' with D' = diag(2^(new - old)), which is
  /// how the solution moves when A and B change by the matching similarity (SdcPlant's scaled
  /// coordinates). The plain Solve uses exponents 0.
  /// @throws InputError also when q_exponents does not have n entries in [-2^24, 2^24].
  const MultiprecisionCareSummary& Solve(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                         const Eigen::Ref<const Eigen::MatrixXd>& B,
                                         const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                         const Eigen::Ref<const Eigen::MatrixXd>& R,
                                         const MultiprecisionCareOptions& options,
                                         const Eigen::Ref<const Eigen::VectorXi>& q_exponents);

  /// The next Solve starts from @p P (n x n, finite, symmetric: e.g. a double-precision
  /// solution at a nearby state) instead of the last certified P.
  void SetWarmStart(const Eigen::Ref<const Eigen::MatrixXd>& P);
  /// (@p P is taken to be in the coordinates of exponents 0.)
  /// The next Solve (only) first tries D P D from the last certified P, D = diag(@p d) (n finite
  /// nonzero entries, in the coordinates of that Solve's exponents): the caller's knowledge of
  /// how the solution moves with the state where a geometric extrapolation of the last two
  /// cannot follow (SaturationAugmentedPlant past the limit: P_pp ~ x6^2, P_p6 ~ x6, P_66 ~ 1,
  /// so d = x6 ratio on the physical states and 1 on x6). The certificate decides, as for every
  /// start; the other starts follow when it fails.
  void SetStartScaling(const Eigen::Ref<const Eigen::VectorXd>& d);
  /// Forgets the warm start: the next Solve uses the sign function.
  void Reset();
  bool has_warm_start() const;

  /// The last certified solution and gain K = R^-1 B'P, rounded to double (entries beyond
  /// double's range round to +-inf).
  const Eigen::MatrixXd& P() const;
  const Eigen::MatrixXd& K() const;
  /// u = -K x, the products summed in the working precision and rounded once.
  void ApplyGain(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> u) const;
  const MultiprecisionCareSummary& last_summary() const;

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace nfoc
