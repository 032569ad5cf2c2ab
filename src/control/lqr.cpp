#include "nfoc/control/lqr.hpp"

#include <utility>

namespace nfoc {

LqrResult Lqr(const Eigen::Ref<const Eigen::MatrixXd>& A,
              const Eigen::Ref<const Eigen::MatrixXd>& B,
              const Eigen::Ref<const Eigen::MatrixXd>& Q,
              const Eigen::Ref<const Eigen::MatrixXd>& R, const CareOptions& options) {
  CareWorkspace ws(A.rows(), B.cols());
  LqrResult result;
  result.summary = SolveCare(A, B, Q, R, options, ws);
  if (result.summary.IsUsable()) {
    result.K = ws.K;
    result.P = ws.P;
  }
  return result;
}

LinearController::LinearController(Eigen::MatrixXd K, CareSummary design, std::string name)
    : K_(std::move(K)), design_(std::move(design)), name_(std::move(name)) {}

bool LinearController::Compute(const ConstVecRef& x, VecRef u) {
  // Coefficient-wise, as NfocController::Compute: the general product for these runtime sizes is
  // a gemv call, 9 % of a LOC run's instructions (callgrind, simulate at dt 0.1 ms).
  u.noalias() = -K_.lazyProduct(x);
  return true;
}

}  // namespace nfoc
