#include "nfoc/model/linear_plant.hpp"

#include <utility>

#include <fmt/format.h>

#include "nfoc/error.hpp"

namespace nfoc {

LinearPlant::LinearPlant(Eigen::MatrixXd A, Eigen::MatrixXd B)
    : A_(std::move(A)), B_(std::move(B)) {
  if (A_.rows() == 0 || A_.rows() != A_.cols())
    throw InputError(
        "A", fmt::format("must be square and non-empty, got {} x {}", A_.rows(), A_.cols()));
  if (B_.rows() != A_.rows() || B_.cols() == 0)
    throw InputError("B", fmt::format("must be {} x m with m >= 1, got {} x {}", A_.rows(),
                                      B_.rows(), B_.cols()));
  internal::RequireAllFinite("A", A_);
  internal::RequireAllFinite("B", B_);
}

void LinearPlant::Factorise(const ConstVecRef& /*x*/, MatRef A, MatRef B) const {
  A = A_;
  B = B_;
}

void LinearPlant::Dynamics(const ConstVecRef& x, const ConstVecRef& u, VecRef xdot) const {
  xdot.noalias() = A_ * x;
  xdot.noalias() += B_ * u;
}

std::string LinearPlant::StateName(Eigen::Index i) const {
  return fmt::format("x{}", i + 1);
}

}  // namespace nfoc
