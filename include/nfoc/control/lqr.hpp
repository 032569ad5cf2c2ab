#pragma once
// Linear quadratic regulator (Section 3.1) and the paper's linear optimal controller (LOC): LQR
// on the linearised model, gains computed once.
#include <Eigen/Core>

#include "nfoc/control/controller.hpp"
#include "nfoc/riccati/care.hpp"

namespace nfoc {

struct LqrResult {
  Eigen::MatrixXd K;  ///< R^-1 B' P, size m x n
  Eigen::MatrixXd P;  ///< stabilising CARE solution, n x n
  CareSummary summary;
};

/// u = -K x minimising 1/2 int x'Qx + u'Ru dt for x' = Ax + Bu.
/// @throws InputError for wrong sizes or an R that SolveCare refuses; a numerical failure is
/// summary.status.
LqrResult Lqr(const Eigen::Ref<const Eigen::MatrixXd>& A,
              const Eigen::Ref<const Eigen::MatrixXd>& B,
              const Eigen::Ref<const Eigen::MatrixXd>& Q,
              const Eigen::Ref<const Eigen::MatrixXd>& R, const CareOptions& options = {});

/// A fixed-gain law u = -K x.
class LinearController final : public Controller {
 public:
  /// @param design the CARE summary that produced K (reported by last_summary()).
  LinearController(Eigen::MatrixXd K, CareSummary design, std::string name = "loc");
  Eigen::Index state_dim() const override { return K_.cols(); }
  Eigen::Index input_dim() const override { return K_.rows(); }
  std::string name() const override { return name_; }
  bool Compute(const ConstVecRef& x, VecRef u) override;
  const Eigen::MatrixXd& gain() const override { return K_; }
  const CareSummary& last_summary() const override { return design_; }

 private:
  Eigen::MatrixXd K_;
  CareSummary design_;
  std::string name_;
};

}  // namespace nfoc
