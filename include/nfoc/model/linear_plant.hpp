#pragma once
// The linear time-invariant plant x' = A x + B u as an SdcPlant: A(x) = A, B(x) = B. NFOC on it
// is LQR; it is the plant for checking the machinery against closed forms.
#include <Eigen/Core>

#include "nfoc/model/plant.hpp"

namespace nfoc {

class LinearPlant final : public SdcPlant {
 public:
  /// @throws InputError unless A is square, B has A's rows, and both are finite.
  LinearPlant(Eigen::MatrixXd A, Eigen::MatrixXd B);

  Eigen::Index state_dim() const override { return A_.rows(); }
  Eigen::Index input_dim() const override { return B_.cols(); }
  void Factorise(const ConstVecRef& x, MatRef A, MatRef B) const override;
  void Dynamics(const ConstVecRef& x, const ConstVecRef& u, VecRef xdot) const override;
  std::string StateName(Eigen::Index i) const override;

  const Eigen::MatrixXd& A() const { return A_; }
  const Eigen::MatrixXd& B() const { return B_; }

 private:
  Eigen::MatrixXd A_, B_;
};

}  // namespace nfoc
