#pragma once
// The discrete LQR of a sampled linear plant: the design for a controller that runs at a fixed
// period T behind a zero-order hold, where the continuous LQR gain is only an approximation.
#include <Eigen/Core>

#include "nfoc/riccati/care.hpp"
#include "nfoc/riccati/dare.hpp"

namespace nfoc {

/// The exact ZOH discretisation of x' = A x + B u over T [s]: x_{k+1} = Ad x_k + Bd u_k with
/// Ad = e^{AT} and Bd = int_0^T e^{As} ds B, read off exp([[A, B], [0, 0]] T) = [[Ad, Bd], [0, I]].
/// @throws InputError for wrong sizes, non-finite entries or T not finite and > 0.
void ZohDiscretise(const Eigen::Ref<const Eigen::MatrixXd>& A,
                   const Eigen::Ref<const Eigen::MatrixXd>& B, double T, Eigen::MatrixXd& Ad,
                   Eigen::MatrixXd& Bd);

struct DiscreteLqrResult {
  Eigen::MatrixXd K;       ///< m x n: u_k = -K x_k
  Eigen::MatrixXd P;       ///< n x n, the DARE's stabilising solution
  Eigen::MatrixXd Ad, Bd;  ///< the ZOH model the gain was designed on
  DareSummary summary;
};

/// u_k = -K x_k minimising sum_k T (x_k'Q x_k + u_k'R u_k) on the ZOH model of (A, B) over T:
/// the continuous weights of 1/2 int x'Qx + u'Ru dt taken per sample, scaled by T so that P
/// approximates the continuous P and K tends to the continuous LQR gain as T -> 0 (the scale
/// alone does not change K).
/// @throws InputError as ZohDiscretise, or for Q, R of the wrong size; numerical failures are
/// summary.status.
DiscreteLqrResult DiscreteLqr(const Eigen::Ref<const Eigen::MatrixXd>& A,
                              const Eigen::Ref<const Eigen::MatrixXd>& B,
                              const Eigen::Ref<const Eigen::MatrixXd>& Q,
                              const Eigen::Ref<const Eigen::MatrixXd>& R, double T,
                              const DareOptions& options = {});

/// The DARE design in the CareSummary a Controller reports (last_summary()): the status mapped
/// to its continuous counterpart (unit circle -> imaginary axis), method kSlicotSb02od, and the
/// closed-loop eigenvalues z mapped to the equivalent continuous poles log(z) / T, so that
/// spectral_abscissa < 0 keeps meaning "the loop is stable".
CareSummary AsCareSummary(const DareSummary& dare, double T);

}  // namespace nfoc
