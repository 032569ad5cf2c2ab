#pragma once
// Discrete-time algebraic Riccati equation (DARE) of x_{k+1} = A x_k + B u_k with the cost
// sum_k x_k'Q x_k + u_k'R u_k:
//   A'PA - P - A'PB (R + B'PB)^-1 B'PA + Q = 0,
// solved for its stabilising solution P: with K = (R + B'PB)^-1 B'PA, every eigenvalue of
// A - B K lies inside the unit circle. Sizes: A n x n, B n x m, Q n x n symmetric PSD, R m x m
// symmetric PD; P n x n, K m x n. Units are those of the model (P in cost per squared state).
//
// The style of care.hpp: Options in, Summary out, a numerical failure is a status, never an
// exception; only wrong sizes throw InputError.
#include <string>
#include <string_view>

#include <Eigen/Core>

namespace nfoc {

enum class DareStatus {
  kSuccess,                ///< P is the stabilising solution, residual within tolerance
  kNotSolved,              ///< the summary was never filled in
  kNonFiniteInput,         ///< A, B, Q or R holds NaN or Inf
  kRNotPositiveDefinite,   ///< R is not symmetric positive definite
  kQNotSymmetric,          ///< Q is not symmetric (to 1e-12 relative)
  kUnitCircleEigenvalues,  ///< the symplectic pencil has eigenvalues on/too near the unit circle
  kSingularSolutionBasis,  ///< the stable deflating subspace gives no P (U11 singular)
  kInaccurate,             ///< a P was formed but its residual or closed loop fails the checks
  kBackendFailure,         ///< SLICOT reported an internal failure (singular pencil, QZ)
};
/// Stable lower-case name ("success", "unit_circle_eigenvalues", ...).
const char* ToString(DareStatus status);
/// Inverts ToString. @throws InputError(field) for any other name, listing the accepted ones.
DareStatus ParseDareStatus(std::string_view name, std::string_view field = "status");

struct DareOptions {
  /// kInaccurate above this relative residual (see DareSummary::relative_residual).
  double residual_tolerance = 1e-8;
  /// Ceres-style validation: false and a message naming the field when out of range.
  bool IsValid(std::string* why) const;
  /// @throws InputError("DareOptions", why) when !IsValid(&why).
  void Validate() const;
};

struct DareSummary {
  DareStatus status = DareStatus::kNotSolved;
  std::string message = "not solved";  ///< empty on success
  /// ||A'PA - P - A'PB (R + B'PB)^-1 B'PA + Q||_F over the sum of the four terms' norms.
  double relative_residual = -1.0;
  double rcond = -1.0;  ///< SLICOT SB02OD's RCOND of the system solved for P
  /// Eigenvalues of A - B K (computed from the gain, not taken from the pencil).
  Eigen::VectorXcd closed_loop_eigenvalues;
  /// Largest modulus of those: below 1 when the closed loop is stable.
  double spectral_radius = -1.0;

  bool IsUsable() const { return status == DareStatus::kSuccess; }
  std::string BriefReport() const;
};

struct DareSolution {
  Eigen::MatrixXd P;  ///< n x n, valid when the summary is usable
  Eigen::MatrixXd K;  ///< (R + B'PB)^-1 B'PA, m x n
  DareSummary summary;
};

/// Solves the DARE with SLICOT SB02OD (DICO = 'D': the generalised Schur form of the extended
/// 2n + m pencil, which needs no inverse of A).
/// @throws InputError only for wrong sizes.
DareSolution SolveDare(const Eigen::Ref<const Eigen::MatrixXd>& A,
                       const Eigen::Ref<const Eigen::MatrixXd>& B,
                       const Eigen::Ref<const Eigen::MatrixXd>& Q,
                       const Eigen::Ref<const Eigen::MatrixXd>& R, const DareOptions& options = {});

/// Relative residual as defined in DareSummary, for any candidate P.
double DareRelativeResidual(const Eigen::Ref<const Eigen::MatrixXd>& A,
                            const Eigen::Ref<const Eigen::MatrixXd>& B,
                            const Eigen::Ref<const Eigen::MatrixXd>& Q,
                            const Eigen::Ref<const Eigen::MatrixXd>& R,
                            const Eigen::Ref<const Eigen::MatrixXd>& P);

}  // namespace nfoc
