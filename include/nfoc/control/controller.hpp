#pragma once
// A state-feedback law u = -K(x) x for any SdcPlant. Controllers own their scratch space, so one
// controller object serves one simulation at a time; make one per thread.
#include <string>

#include <Eigen/Core>

#include "nfoc/model/plant.hpp"
#include "nfoc/riccati/care.hpp"

namespace nfoc {

class Controller {
 public:
  virtual ~Controller() = default;
  virtual Eigen::Index state_dim() const = 0;
  virtual Eigen::Index input_dim() const = 0;
  virtual std::string name() const = 0;

  /// Writes u for state @p x. Returns false when no control could be formed (for NFOC: the
  /// frozen Riccati equation had no usable solution); last_summary() then says why.
  virtual bool Compute(const ConstVecRef& x, VecRef u) = 0;

  /// The range extension (SdcPlant::extended_state): true when ComputeScaled follows the plant
  /// in its scaled coordinates at every exponent. Simulate rescales a run's state only then.
  virtual bool follows_scaled_state() const { return false; }
  /// u_s = 2^-E u(D s) for the scaled state @p s at exponent @p exponent (SdcPlant's
  /// coordinates); with exponent 0 it is Compute(). Returns false as Compute() does.
  virtual bool ComputeScaled(const ConstVecRef& s, int exponent, VecRef u) {
    return exponent == 0 && Compute(s, u);
  }

  /// Forgets whatever one Compute() carries to the next (NFOC's warm start), so the next run
  /// depends on its own inputs only, whatever ran before on this controller. Simulate calls it
  /// first. Wrappers forward it.
  virtual void Reset() {}

  /// The gain used by the last Compute() (for LOC, the fixed gain).
  virtual const Eigen::MatrixXd& gain() const = 0;
  /// The Riccati summary behind gain(): per update for NFOC, the design solve for LOC.
  virtual const CareSummary& last_summary() const = 0;
};

/// A controller around another (measurement noise, sensors, a trace): forwards everything but
/// Compute() and the range extension (a wrapper that changes Compute cannot know what it means
/// in scaled coordinates; one that does forwards both). @p inner must outlive the wrapper.
class ControllerWrapper : public Controller {
 public:
  explicit ControllerWrapper(Controller& inner) : inner_(inner) {}
  Eigen::Index state_dim() const override { return inner_.state_dim(); }
  Eigen::Index input_dim() const override { return inner_.input_dim(); }
  std::string name() const override { return inner_.name(); }
  void Reset() override { inner_.Reset(); }
  const Eigen::MatrixXd& gain() const override { return inner_.gain(); }
  const CareSummary& last_summary() const override { return inner_.last_summary(); }

 protected:
  Controller& inner_;
};

}  // namespace nfoc
