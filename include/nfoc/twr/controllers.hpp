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

enum class ControllerKind { kLoc, kNfoc };
/// "loc" or "nfoc"; @throws InputError("controller", ...) otherwise.
ControllerKind ParseControllerKind(std::string_view name);
const char* ToString(ControllerKind kind);

struct ControllerDesign {
  std::unique_ptr<Controller> controller;  ///< null when the design failed
  CareSummary summary;                     ///< LOC: the design solve; NFOC: the solve at x = 0
};

/// LOC: LQR on the linearised model (Eq. 4). NFOC: the frozen-Riccati law on Eq. (3); its
/// design is checked by one solve at the upright equilibrium, so an unstabilisable robot
/// (say Kt = 0) is reported before any run.
ControllerDesign DesignTwrController(ControllerKind kind, const TwrModel& model,
                                     const TwrWeights& weights, const CareOptions& options = {});

}  // namespace nfoc
