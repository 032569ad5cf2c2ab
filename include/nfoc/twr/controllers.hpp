#pragma once
// The paper's two controllers for the two-wheel robot, built from one set of weights.
#include <memory>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "nfoc/control/controller.hpp"
#include "nfoc/riccati/care.hpp"
#include "nfoc/twr/model.hpp"

namespace nfoc {

/// Diagonal weights. Defaults: Q = diag{20, 1, 1, 1, 5}, R = 10 I (Section 4.2).
struct TwrWeights {
  Eigen::VectorXd Q = (Eigen::VectorXd(5) << 20, 1, 1, 1, 5).finished();
  Eigen::VectorXd R = (Eigen::VectorXd(2) << 10, 10).finished();
  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range; Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  /// @throws InputError("weights.Q" / "weights.R", ...) on wrong length, negative Q, R <= 0.
  void Validate() const;
};

/// A state-dependent Q(x) for NFOC (issue 20), scheduled on the pitch x3 [rad]: the balance
/// weights (pitch, pitch rate) and the wheel weights (wheel angle, wheel rate, its integral)
/// scale separately,
///   q_ii(x) = Q[i] max(0, 1 + balance_gain x3^2),  i = 3, 4,
///   q_ii(x) = Q[i] max(0, 1 + wheel_gain x3^2),    i = 1, 2, 5.
/// At x3 = 0 it is Q itself, so the design at the origin (and LOC) are unchanged. A negative gain
/// lowers the weights with the pitch; down to -(4 / (3 pi))^2 they stay positive over the
/// stability criterion's +-135 deg, and are held at zero beyond.
struct TwrQSchedule {
  double balance_gain = 0.0;                               ///< [1/rad^2]
  double wheel_gain = 0.0;                                 ///< [1/rad^2]
  static constexpr double kMinGain = -0.1801265486974894;  ///< -(4 / (3 pi))^2
  static constexpr double kMaxGain = 1e4;

  bool IsConstant() const { return balance_gain == 0.0 && wheel_gain == 0.0; }
  /// Both gains finite and within [kMinGain, kMaxGain].
  bool IsValid(std::string* why) const;
  /// "none" or "B,W" (each printed to round-trip).
  std::string ToString() const;
};
/// "none", "B" (the balance gain alone) or "B,W". @throws InputError naming @p field.
TwrQSchedule ParseTwrQSchedule(std::string_view text, std::string_view field = "q-schedule");

/// The schedule as NfocController takes it, on the weights' Q; then @p then, if any (the
/// augmented model's q66). Empty when the schedule is constant and there is no @p then.
WeightSchedule TwrWeightSchedule(const TwrQSchedule& schedule, const TwrWeights& weights,
                                 WeightSchedule then = {});

enum class ControllerKind { kLoc, kNfoc };
/// "loc" or "nfoc"; @throws InputError("controller", ...) otherwise.
ControllerKind ParseControllerKind(std::string_view name);
const char* ToString(ControllerKind kind);

struct ControllerDesign {
  std::unique_ptr<Controller> controller;  ///< null when the design failed
  CareSummary summary;                     ///< LOC: the design solve; NFOC: the solve at x = 0
};

/// LOC: LQR on the linearised model (Eq. 4). NFOC: the frozen-Riccati law on Eq. (3) in the
/// model's SDC (TwrModel::sdc()), with Q(x) from @p schedule; its design is checked by one solve
/// at the upright equilibrium, so an unstabilisable robot (say Kt = 0) is reported before any run.
/// @throws InputError for invalid weights or schedule.
ControllerDesign DesignTwrController(ControllerKind kind, const TwrModel& model,
                                     const TwrWeights& weights, const CareOptions& options = {},
                                     const TwrQSchedule& schedule = {});

}  // namespace nfoc
