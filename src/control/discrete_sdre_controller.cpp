#include "nfoc/control/discrete_sdre_controller.hpp"

#include <utility>

#include "nfoc/control/discrete_lqr.hpp"
#include "nfoc/error.hpp"

namespace nfoc {

DiscreteSdreController::DiscreteSdreController(const SdcPlant& plant, Eigen::MatrixXd Q,
                                               Eigen::MatrixXd R, double period,
                                               DareOptions options, WeightSchedule schedule)
    : plant_(plant),
      Q_(std::move(Q)),
      R_(std::move(R)),
      A_(plant.state_dim(), plant.state_dim()),
      B_(plant.state_dim(), plant.input_dim()),
      K_(Eigen::MatrixXd::Zero(plant.input_dim(), plant.state_dim())),
      T_(period),
      options_(options),
      schedule_(std::move(schedule)) {
  const Eigen::Index n = plant.state_dim(), m = plant.input_dim();
  internal::RequireSize("Q", Q_, n, n);
  internal::RequireSize("R", R_, m, m);
  internal::RequirePositive("period", T_);
  internal::RequireFinite("period", T_);
  options_.Validate();
}

bool DiscreteSdreController::Compute(const ConstVecRef& x, VecRef u) {
  plant_.Factorise(x, A_, B_);
  if (!A_.allFinite() || !B_.allFinite()) {
    dare_ = DareSummary{};
    dare_.status = DareStatus::kNonFiniteInput;
    dare_.message = "A(x) or B(x) holds NaN or Inf";
    summary_ = AsCareSummary(dare_, T_);
    return false;
  }
  const Eigen::MatrixXd* Q = &Q_;
  const Eigen::MatrixXd* R = &R_;
  if (schedule_) {
    Qx_ = Q_;
    Rx_ = R_;
    schedule_(x, Qx_, Rx_);
    Q = &Qx_;
    R = &Rx_;
  }
  DiscreteLqrResult d = DiscreteLqr(A_, B_, *Q, *R, T_, options_);
  dare_ = std::move(d.summary);
  summary_ = AsCareSummary(dare_, T_);
  if (!dare_.IsUsable()) return false;
  K_ = std::move(d.K);
  u.noalias() = -K_ * x;
  return true;
}

}  // namespace nfoc
