#pragma once
// The general CARE of MATLAB's and python-control's care(), with a cross term S and a descriptor
// matrix E:
//   E'XA + A'XE - (E'XB + S) R^-1 (B'XE + S') + Q = 0,   G = R^-1 (B'XE + S'),
// X the stabilising solution: every generalised eigenvalue of (A - BG, E) in the open left
// half-plane. S = 0 and E = I give Eq. (9) of the paper with X = P, G = K.
//
// Solved by the standard reductions to SolveCare's form, for an invertible E:
//   A_r = E^-1 (A - B R^-1 S'),  B_r = E^-1 B,  Q_r = Q - S R^-1 S',
// whose stabilising P gives X = E^-T P E^-1. The reduction costs two LU solves with E and
// rounds A_r by kappa(E) eps, and Q_r by eps ||S R^-1 S'||; so X is then refined on the caller's
// own equation (Newton steps whose residual is summed in long double from A, B, Q, R, S, E), and
// G and the residual reported are those of the X returned. Without S and E it is SolveCare's P, K.
#include <Eigen/Core>

#include "nfoc/riccati/care.hpp"

namespace nfoc {

struct GeneralCareResult {
  Eigen::MatrixXd X;  ///< n x n stabilising solution (valid when summary.IsUsable())
  Eigen::MatrixXd G;  ///< m x n gain R^-1 (B'XE + S')
  /// summary.closed_loop_eigenvalues: the generalised eigenvalues of (A - BG, E).
  /// summary.relative_residual: ||res||_F / (||E'XA||_F + ||A'XE||_F + ||(E'XB + S) G||_F +
  /// ||Q||_F) of the returned X on the general equation above, summed in long double (with S or
  /// E; SolveCare's residual without); kInaccurate when above options.residual_tolerance.
  /// summary.refinement_steps_done counts the steps on the general equation too.
  CareSummary summary;
};

/// @param A n x n, @param B n x m, @param Q n x n symmetric, @param R m x m symmetric PD,
/// @param S n x m cross weight, or an empty (0 x 0) matrix for S = 0,
/// @param E n x n invertible, or an empty matrix for E = I.
/// @throws InputError naming the argument for wrong sizes or a singular E (reciprocal condition
/// number below 1e-14: a descriptor system with algebraic equations, which this does not solve),
/// and InputError("R") for an R that SolveCare refuses (not symmetric positive definite, or
/// singular to working precision). Every numerical failure, including non-finite entries, is a
/// status in the summary.
GeneralCareResult SolveGeneralCare(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                   const Eigen::Ref<const Eigen::MatrixXd>& B,
                                   const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                   const Eigen::Ref<const Eigen::MatrixXd>& R,
                                   const Eigen::Ref<const Eigen::MatrixXd>& S,
                                   const Eigen::Ref<const Eigen::MatrixXd>& E,
                                   const CareOptions& options = {});

}  // namespace nfoc
