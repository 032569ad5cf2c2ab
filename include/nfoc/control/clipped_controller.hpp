#pragma once
// Hard voltage limits on any controller: u = clip(inner(x), -lambda, lambda). The "clip" reading
// of LOC under saturation (reading-notes item 8b).
#include <memory>

#include "nfoc/control/controller.hpp"

namespace nfoc {

class ClippedController final : public Controller {
 public:
  ClippedController(std::unique_ptr<Controller> inner, double limit);
  Eigen::Index state_dim() const override { return inner_->state_dim(); }
  Eigen::Index input_dim() const override { return inner_->input_dim(); }
  std::string name() const override { return inner_->name() + "+clip"; }
  bool Compute(const ConstVecRef& x, VecRef u) override;
  void Reset() override { inner_->Reset(); }
  const Eigen::MatrixXd& gain() const override { return inner_->gain(); }
  const CareSummary& last_summary() const override { return inner_->last_summary(); }
  double limit() const { return limit_; }

 private:
  std::unique_ptr<Controller> inner_;
  double limit_;
};

}  // namespace nfoc
