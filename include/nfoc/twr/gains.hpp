#pragma once
// The robot's gain at one state, as `nfoc gains` prints it: LOC's LQR gain on the linearised
// model (Eq. 4), or NFOC's frozen-Riccati gain with A(x), B(x) frozen at a pitch and pitch rate.
#include <string>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "nfoc/riccati/care.hpp"
#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/model.hpp"
#include "nfoc/twr/parameters.hpp"

namespace nfoc {

struct TwrGainOptions {
  ControllerKind controller = ControllerKind::kNfoc;
  double pitch_deg = 0.0;         ///< x3 at which NFOC freezes A(x), B(x) [deg]; LOC ignores it
  double pitch_rate_deg_s = 0.0;  ///< x4 [deg/s]; LOC ignores it
  TwrSdc sdc;                     ///< NFOC's factorisation (LOC: the paper's only)
  TwrQSchedule q_schedule;        ///< NFOC's Q(x) (LOC: constant only)
  /// False, and "field: what was expected" in *why (when given), for the first bad field:
  /// pitch_deg or pitch_rate_deg_s not finite; sdc or q_schedule invalid, or not the default
  /// for LOC ("applies to the NFOC controller only").
  bool IsValid(std::string* why) const;
  /// @throws InputError(field, what) when !IsValid.
  void Validate() const;
};

struct TwrGainResult {
  /// LOC: the design solve. NFOC: the solve at the frozen state, or the design's at x = 0 when
  /// that failed (then no state was frozen).
  CareSummary care;
  /// The 2 x 5 gain, u = -K x (SI; rows v1, v2; columns theta, theta_dot, psi, psi_dot,
  /// theta_int); empty unless ok().
  Eigen::MatrixXd K;
  bool ok() const { return care.IsUsable() && K.size() > 0; }
};

/// Designs the controller on @p params and @p weights and, for NFOC, solves at (pitch,
/// pitch rate) with the other states zero. A failed solve is reported in the result, not thrown.
/// @throws InputError for invalid options, weights or schedule.
TwrGainResult ComputeTwrGain(const RobotParameters& params, const TwrWeights& weights,
                             const TwrGainOptions& options);

/// Returns `nfoc gains --json`'s object: when r.ok(), controller, sdc and q_schedule (NFOC
/// only), pitch_deg, pitch_rate_deg_s, K (MatrixJson), state (the column names) and care
/// (CareSummaryJson); otherwise {"care": CareSummaryJson} alone.
nlohmann::json TwrGainJson(const TwrGainOptions& options, const TwrGainResult& r);

/// Returns `nfoc gains`' text when r.ok(): a header naming the controller and the state frozen,
/// K to 3 decimals and the CARE's BriefReport, each line ending in '\n'; "" otherwise.
std::string TwrGainReport(const TwrGainOptions& options, const TwrGainResult& r);

}  // namespace nfoc
