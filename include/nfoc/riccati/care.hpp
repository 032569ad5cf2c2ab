#pragma once
// Continuous-time algebraic Riccati equation (CARE), paper Eq. (9):
//   A'P + P A - P B R^-1 B' P + Q = 0,
// solved for its stabilising solution P (A - B K Hurwitz, K = R^-1 B' P).
//
// Shape after Ceres: Options in, Summary out, the status says why it stopped; a numerical failure
// is a status, never an exception. Bad dimensions, and an R that cannot be inverted, are bad
// input and throw InputError.
#include <string>
#include <string_view>

#include <Eigen/Core>

namespace nfoc {

enum class CareStatus {
  kSuccess,         ///< P is the stabilising solution, residual within tolerance
  kNotSolved,       ///< the summary was never filled in
  kNonFiniteInput,  ///< A, B, Q or R holds NaN or Inf
  /// R is not symmetric positive definite (MultiprecisionCareSolver, the DARE-based designs;
  /// SolveCare throws InputError("R") instead).
  kRNotPositiveDefinite,
  kQNotSymmetric,             ///< Q is not symmetric (to 1e-12 relative)
  kNotStabilisable,           ///< (A, B) has an uncontrollable mode with Re >= 0 (PBH test)
  kImaginaryAxisEigenvalues,  ///< the Hamiltonian has eigenvalues on/too near the imaginary axis
  kSingularSolutionBasis,  ///< U11 of the stable invariant subspace is singular: no stabilising P
  kInaccurate,             ///< a P was formed but its residual or closed loop fails the checks
  kBackendFailure,         ///< LAPACK/SLICOT reported an internal failure (QR/QZ not converged)
  /// NfocController only: double precision failed and no working precision up to the cap
  /// (PrecisionOptions) certified a solution.
  kPrecisionExhausted,
};

/// Stable lower-case name, used in JSON output ("success", "not_stabilisable", ...).
const char* ToString(CareStatus status);
/// Inverts ToString. @throws InputError(field) for any other name, listing the accepted ones.
CareStatus ParseCareStatus(std::string_view name, std::string_view field = "status");

/// The backend SolveCare is asked to use (CareOptions::method).
enum class CareMethod {
  kHamiltonianSchur,  ///< Laub's method: ordered real Schur form of the Hamiltonian (LAPACK dgees)
  kSlicotSb02od,      ///< SLICOT SB02OD: generalised Schur of the extended pencil, with scaling
};
/// "hamiltonian-schur" or "slicot-sb02od".
const char* ToString(CareMethod method);
/// Inverts ToString. @throws InputError(field) for any other name, listing the accepted ones.
CareMethod ParseCareMethod(std::string_view name, std::string_view field = "method");

/// How the P a CareSummary describes was produced (CareSummary::origin): the SolveCare backend
/// that ran, or one of NfocController's own paths. Not an option: a caller can only ask for a
/// CareMethod.
enum class CareOrigin {
  kHamiltonianSchur,  ///< SolveCare with CareMethod::kHamiltonianSchur
  kSlicotSb02od,      ///< SolveCare with CareMethod::kSlicotSb02od, or SLICOT's DARE (DiscreteLqr)
  /// NfocController's warm path: Newton from the previous update's P. For n <= 8
  /// (FixedCareSolver) the closed loop is certified Hurwitz by a Lyapunov function and its
  /// eigenvalues are not computed (NaN); beyond, Newton-Kleinman steps on the reference
  /// workspace, with the closed-loop eigenvalues computed.
  kWarmNewton,
  /// NfocController where double precision failed: MultiprecisionCareSolver (Newton-Kleinman in
  /// MPFR, certified by a Lyapunov function) at CareSummary::precision_bits.
  kMultiprecision,
};
/// "hamiltonian-schur", "slicot-sb02od", "warm-newton" or "multiprecision" (the JSON "method").
const char* ToString(CareOrigin origin);
/// Inverts ToString. @throws InputError(field) for any other name, listing the accepted ones.
CareOrigin ParseCareOrigin(std::string_view name, std::string_view field = "origin");
/// The origin a SolveCare with @p method reports.
CareOrigin OriginOf(CareMethod method);

struct CareOptions {
  CareMethod method = CareMethod::kHamiltonianSchur;
  /// Symplectic diagonal scaling of the state before the Schur step (Hamiltonian method only).
  bool balance = true;
  /// Newton-Kleinman steps always applied to the backend's solution (each is one Lyapunov solve).
  int refinement_steps = 0;
  /// Adaptive refinement: while the relative residual is above this threshold, take further
  /// Newton-Kleinman steps (at most max_adaptive_refinement_steps), keeping a step only if it
  /// lowers the residual. A backward-stable solution has a residual of a few eps; badly scaled
  /// models (the robot near x3 = +-90 deg) come out of the Schur step at 1e-11 and one step brings
  /// them back to ~1e-14. Costs one n x n Schur form per step, and nothing when not triggered.
  ///
  /// The same budget serves a second refinement where double cannot resolve the solution: when
  /// the closed loop's slowest |Re lambda| is below 1e-5 ||H||_F (H the Hamiltonian of the
  /// caller's data), or R's reciprocal condition number (scaled to a unit diagonal) is below
  /// 1e-5, the Schur step's error is up to eps over that, whatever the residual says. Newton
  /// steps whose residual is summed in double-double (and R^-1 B'P refined against R) then bring
  /// P to double's accuracy. Costs a few O(n^3) passes in software double-double, allocates, and
  /// is off with max_adaptive_refinement_steps = 0.
  double adaptive_refinement_threshold = 1e-12;
  int max_adaptive_refinement_steps = 3;
  /// A Hamiltonian eigenvalue with |Re| < tolerance * ||H||_F counts as on the imaginary axis
  /// (both methods; for SB02OD, on the eigenvalues of the stable deflating subspace, against the
  /// unscaled H = [A, -G; -Q, -A']).
  double imaginary_axis_tolerance = 1e-13;
  /// kInaccurate above this relative residual (see CareSummary::relative_residual).
  double residual_tolerance = 1e-8;
  /// Check the closed loop with an eigenvalue solve. The Hamiltonian method gets the closed-loop
  /// eigenvalues for free from the Schur form; this adds an independent check of A - B K.
  bool verify_closed_loop = false;

  /// Ceres-style validation: false and a message naming the field when a value is out of range.
  bool IsValid(std::string* why) const;
  /// @throws InputError("CareOptions", why) when !IsValid(&why).
  void Validate() const;
};

struct CareSummary {
  CareStatus status = CareStatus::kNotSolved;
  /// How P was produced.
  CareOrigin origin = CareOrigin::kHamiltonianSchur;
  /// Empty on success. The default is short enough for the small-string buffer, so a fresh
  /// summary costs no heap allocation for it.
  std::string message = "not solved";
  /// ||A'P + PA - PGP + Q||_F / (||A'P||_F + ||PA||_F + ||PGP||_F + ||Q||_F), G = B R^-1 B', of
  /// the returned P on the caller's A, B, Q, R (never a scaled copy); summed in double-double
  /// when the second refinement (CareOptions) ran.
  double relative_residual = -1.0;
  /// Reciprocal condition number of U11 (Hamiltonian) or SLICOT's RCOND.
  double rcond = -1.0;
  /// Eigenvalues of A - B K (from the stable invariant subspace). NaN when not computed: the
  /// n <= 8 warm path and the multiprecision one (their closed loop is certified Hurwitz by a
  /// Lyapunov function instead), and every failed solve that formed no P (any status but
  /// kSuccess and kInaccurate, whose values are those of the rejected P).
  Eigen::VectorXcd closed_loop_eigenvalues;
  /// Largest real part of those: negative when the closed loop is stable; NaN when not computed.
  double spectral_abscissa = 0.0;
  int refinement_steps_done = 0;
  /// Significand bits of the arithmetic that produced P: 53 (double) or the multiprecision path's
  /// working precision.
  int precision_bits = 53;
  /// False when an entry of P or K lies beyond double's range (only the multiprecision path can
  /// produce one: in the saturated windup P grows like x6^2). The double views of P and K then
  /// hold +-inf there, never NaN, and the controller applies the gain in the working precision.
  bool within_double_range = true;

  bool IsUsable() const { return status == CareStatus::kSuccess; }
  std::string BriefReport() const;
};

/// Scratch space for one problem size, allocated once (Pinocchio's Model/Data split): solving
/// repeatedly with one workspace does no heap allocation in the Hamiltonian path. Only P and K are
/// results; the rest is scratch whose contents mean nothing between calls.
struct CareWorkspace {
  CareWorkspace(Eigen::Index n, Eigen::Index m);
  Eigen::Index n() const { return P.rows(); }
  Eigen::Index m() const { return K.rows(); }

  Eigen::MatrixXd P;  ///< the solution (n x n), valid when the summary is usable
  Eigen::MatrixXd K;  ///< R^-1 B' P (m x n)

  // Scratch.
  Eigen::MatrixXd G, H, U, As, Gs, Qs, Rinv_Bt, Rchol, Rmm, nn1, nn2, nn3, nn4, mn;
  Eigen::VectorXd wr, wi, work, scale;
  Eigen::VectorXi bwork, ipiv;
  Eigen::VectorXcd eig;
};

/// Solves the CARE into ws.P and ws.K.
/// @param A n x n, @param B n x m, @param Q n x n symmetric, possibly indefinite (as in SLICOT
/// and MATLAB's icare: the solve succeeds whenever a stabilising solution exists, and P need not
/// then be positive semidefinite), @param R m x m symmetric PD.
/// @throws InputError for wrong sizes, and InputError("R") for a finite R that is not symmetric,
///         not positive definite, or singular to working precision (reciprocal condition number,
///         scaled to a unit diagonal, below m eps): the problem is then not well posed. Every
///         other problem, including non-finite entries, is a status in the summary.
CareSummary SolveCare(const Eigen::Ref<const Eigen::MatrixXd>& A,
                      const Eigen::Ref<const Eigen::MatrixXd>& B,
                      const Eigen::Ref<const Eigen::MatrixXd>& Q,
                      const Eigen::Ref<const Eigen::MatrixXd>& R, const CareOptions& options,
                      CareWorkspace& ws);

/// The same, filling a caller-owned summary. With a summary and a workspace reused across calls
/// (same n, m), a successful Hamiltonian-Schur solve does no heap allocation: the message is
/// cleared in place and the eigenvalues are written into the existing vector. (The returning
/// overload above must allocate the fresh summary's eigenvalue vector.)
/// verify_closed_loop = true adds an allocating eigenvalue solve.
void SolveCare(const Eigen::Ref<const Eigen::MatrixXd>& A,
               const Eigen::Ref<const Eigen::MatrixXd>& B,
               const Eigen::Ref<const Eigen::MatrixXd>& Q,
               const Eigen::Ref<const Eigen::MatrixXd>& R, const CareOptions& options,
               CareWorkspace& ws, CareSummary& summary);

/// The check SolveCare makes of a finite R, for callers that refuse bad input before solving
/// (a parser, a binding): R must be symmetric (to 1e-12 relative), positive definite, and not
/// singular to working precision (reciprocal 1-norm condition number of R scaled to a unit
/// diagonal at least m eps). @throws InputError("R", why) otherwise, and for a non-square or
/// non-finite R.
void RequireInvertibleR(const Eigen::Ref<const Eigen::MatrixXd>& R);

/// Relative residual as defined in CareSummary, for any candidate P.
double CareRelativeResidual(const Eigen::Ref<const Eigen::MatrixXd>& A,
                            const Eigen::Ref<const Eigen::MatrixXd>& B,
                            const Eigen::Ref<const Eigen::MatrixXd>& Q,
                            const Eigen::Ref<const Eigen::MatrixXd>& R,
                            const Eigen::Ref<const Eigen::MatrixXd>& P);

/// PBH test: returns whether every eigenvalue lambda of A with Re(lambda) >= -1e-10 rho(A) is
/// controllable. A simple eigenvalue with left eigenvector w is uncontrollable when, for every
/// column b_j of B, |w^T b_j| <= @p rank_tol sum_k |w_k| |b_kj| (a ratio that changes of state,
/// input and time units leave alone); a multiple one (within 1e-6 rho(A) of another) when
/// [A - lambda I, B D] has sigma_min <= @p rank_tol sigma_max, D scaling B's columns to unit
/// length. rho(A) is the spectral radius, the same in any state units.
bool IsStabilisable(const Eigen::Ref<const Eigen::MatrixXd>& A,
                    const Eigen::Ref<const Eigen::MatrixXd>& B, double rank_tol = 1e-10);

}  // namespace nfoc
