#pragma once
// The discrete SDRE: NFOC for a controller sampled at period T. At each sample the SDC pair
// A(x), B(x) is frozen, discretised with a zero-order hold over T and the DARE solved
// (DiscreteLqr), where NfocController solves the continuous CARE. Run it in a sampled loop
// (SimulationOptions::control_period = T); it holds no warm start and no multiprecision path.
#include <string>

#include <Eigen/Core>

#include "nfoc/control/controller.hpp"
#include "nfoc/model/plant.hpp"
#include "nfoc/riccati/dare.hpp"

namespace nfoc {

class DiscreteSdreController final : public Controller {
 public:
  /// @param Q n x n, @param R m x m: the continuous weights (DiscreteLqr scales them by T).
  /// @param period T [s]. @param schedule when set, rewrites Q and R at each sample from x
  /// before the DARE (as NfocController's; the saturation-augmented weight Q_66(x6)).
  /// @throws InputError for wrong sizes or T not finite and > 0.
  DiscreteSdreController(const SdcPlant& plant, Eigen::MatrixXd Q, Eigen::MatrixXd R, double period,
                         DareOptions options = {}, WeightSchedule schedule = {});
  Eigen::Index state_dim() const override { return plant_.state_dim(); }
  Eigen::Index input_dim() const override { return plant_.input_dim(); }
  std::string name() const override { return "nfoc-discrete"; }
  /// u = -K(x) x with K(x) the discrete LQR gain of the ZOH model of (A(x), B(x)); false when
  /// the DARE has no usable solution (last_summary() says why).
  bool Compute(const ConstVecRef& x, VecRef u) override;
  const Eigen::MatrixXd& gain() const override { return K_; }
  /// The last DARE's summary in CareSummary form (AsCareSummary).
  const CareSummary& last_summary() const override { return summary_; }
  const DareSummary& last_dare_summary() const { return dare_; }

 private:
  const SdcPlant& plant_;
  Eigen::MatrixXd Q_, R_, A_, B_, K_;
  double T_;
  DareOptions options_;
  WeightSchedule schedule_;
  Eigen::MatrixXd Qx_, Rx_;  // the scheduled weights at the current sample
  DareSummary dare_;
  CareSummary summary_;
};

}  // namespace nfoc
