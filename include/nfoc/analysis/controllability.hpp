#pragma once
// Controllability of one frozen pair (A, B), Section 4.1 of the paper.
//
// The paper decides controllability by the rank of the Kalman matrix C = [B, AB, ..., A^(n-1) B]
// and its figures read like MATLAB's rank(). For the two-wheel robot C spans many decades (its
// sigma_min / sigma_max is around 1e-13 at the upright equilibrium), so that rank says as much
// about the units of the states as about the robot (reading-notes item 12). Next to the two rank
// rules this reports two measures that do not move with a change of units:
//  - the singular-value ratio of C after diagonal row and column equilibration, and
//  - the PBH margin min_lambda sigma_min([A - lambda I, B]) / ||[A, B]||.
#include <complex>
#include <string>

#include <Eigen/Core>

#include "nfoc/model/plant.hpp"

namespace nfoc {

struct ControllabilityOptions {
  /// Rule (b): sigma_i counts when sigma_i > relative_tolerance * sigma_max. The default sits
  /// between the TWR's own sigma ratio at the equilibrium (~1e-13) and 1: deliberately a test
  /// that is stricter than MATLAB's, so the two rules can be told apart on a map.
  double relative_tolerance = 1e-10;

  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range; Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  /// @throws InputError("relative_tolerance", ...) unless 0 < relative_tolerance < 1.
  void Validate() const;
};

struct ControllabilityResult {
  Eigen::Index n = 0;  ///< states
  Eigen::Index m = 0;  ///< inputs
  /// The Kalman matrix [B, AB, ..., A^(n-1) B], n x n*m.
  Eigen::MatrixXd kalman;
  /// Singular values of kalman, descending (min(n, n*m) = n of them).
  Eigen::VectorXd singular_values;

  /// Rule (a), MATLAB's rank(C): tolerance max(size(C)) * eps(norm(C)), with
  /// eps(x) = 2^(floor(log2 x) - 52) and norm(C) = sigma_max.
  double matlab_tolerance = 0.0;
  int rank_matlab = 0;  ///< #{sigma_i > matlab_tolerance}
  /// Rule (b): #{sigma_i > options.relative_tolerance * sigma_max}.
  int rank_rel = 0;
  /// sigma_min / sigma_max of C as it stands (0 when C = 0): what both rank rules threshold.
  double sigma_ratio = 0.0;

  /// matlab_tolerance / sigma_max: sigma_ratio above this is full rank under rule (a), so
  /// sigma_ratio / matlab_tolerance_ratio says how far a point is from MATLAB's verdict flipping.
  double matlab_tolerance_ratio = 0.0;

  /// Measure (i): sigma_min / sigma_max of D_r C D_c, where D_r, D_c are the positive diagonal
  /// matrices of Ruiz equilibration: every row and column of D_r C D_c that is not zero has
  /// largest |entry| 1 (to 1e-9). Row scaling is a change of state units (the Kalman matrix of
  /// (D A D^-1, D B) is D C); column scaling changes input units and the weight of each power of
  /// A. Neither changes the exact rank, so this ratio separates "badly scaled" (sigma_ratio tiny,
  /// this one not) from "nearly uncontrollable" (both tiny). It is not the best ratio any diagonal
  /// scaling achieves, only a good one found cheaply, and it cannot undo the ill-conditioning a
  /// Krylov matrix has whatever the units (eigenvalues of A spread over decades). 0 when C = 0.
  double sigma_ratio_scaled = 0.0;
  /// MATLAB's rule applied to the equilibrated matrix D_r C D_c.
  int rank_scaled = 0;
  Eigen::VectorXd row_scale;  ///< diag(D_r)
  Eigen::VectorXd col_scale;  ///< diag(D_c)

  /// Measure (ii): min over the eigenvalues lambda of A of
  /// sigma_min([A - lambda I, B]) / ||[A, B]||_2 (0 when [A, B] = 0). By the PBH test the pair
  /// is uncontrollable exactly when this is 0. Unnormalised, the minimum over all complex
  /// lambda (not only eigenvalues) is the distance to uncontrollability (Eising 1984): the
  /// smallest ||[dA, dB]||_2 making the pair uncontrollable. Restricting lambda to the eigenvalues
  /// makes this an upper bound on that distance relative to ||[A, B]||, usually close to it;
  /// for an uncontrollable pair it is 0 up to rounding (~ eps * ||A|| / ||[A, B]||).
  double pbh_margin = 0.0;
  /// The eigenvalue of A at which pbh_margin is attained.
  std::complex<double> pbh_eigenvalue{0.0, 0.0};

  bool full_rank_matlab() const { return rank_matlab == n; }
  bool full_rank_rel() const { return rank_rel == n; }
};

/// eps(x) as in MATLAB: the spacing of doubles at |x|, 2^(floor(log2 |x|) - 52) for normal x,
/// the smallest subnormal for x = 0 or subnormal x.
double MatlabEps(double x);

/// [B, AB, ..., A^(n-1) B]. @throws InputError("A"/"B", ...) on a size mismatch.
Eigen::MatrixXd KalmanMatrix(const ConstMatRef& A, const ConstMatRef& B);

/// Everything above for one pair. Allocates; does not touch global state (safe on many threads).
/// @throws InputError for a non-square A, a B with another number of rows, no inputs, a
/// non-finite entry or invalid options.
ControllabilityResult AnalyseControllability(const ConstMatRef& A, const ConstMatRef& B,
                                             const ControllabilityOptions& options = {});

}  // namespace nfoc
