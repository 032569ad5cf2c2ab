#include "nfoc/twr/gains.hpp"

#include <cmath>
#include <utility>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"
#include "nfoc/io/care_json.hpp"
#include "nfoc/io/json.hpp"
#include "nfoc/io/matrix_format.hpp"
#include "nfoc/units.hpp"

namespace nfoc {

bool TwrGainOptions::IsValid(std::string* why) const {
  auto fail = [&](const char* field, std::string what) {
    if (why) *why = std::string(field) + ": " + std::move(what);
    return false;
  };
  if (!std::isfinite(pitch_deg))
    return fail("pitch_deg", fmt::format("must be finite, got {}", pitch_deg));
  if (!std::isfinite(pitch_rate_deg_s))
    return fail("pitch_rate_deg_s", fmt::format("must be finite, got {}", pitch_rate_deg_s));
  std::string inner;
  if (!sdc.IsValid(&inner)) return fail("sdc", inner);
  if (!q_schedule.IsValid(&inner)) return fail("q_schedule", inner);
  // The LOC design is LQR on Eq. (4): it has no SDC and no state to schedule Q on.
  if (controller != ControllerKind::kNfoc && !sdc.IsPaper())
    return fail("sdc", "applies to the NFOC controller only");
  if (controller != ControllerKind::kNfoc && !q_schedule.IsConstant())
    return fail("q_schedule", "applies to the NFOC controller only");
  return true;
}

void TwrGainOptions::Validate() const {
  std::string why;
  if (IsValid(&why)) return;
  const std::size_t colon = why.find(": ");
  throw InputError(why.substr(0, colon), why.substr(colon + 2));
}

TwrGainResult ComputeTwrGain(const RobotParameters& params, const TwrWeights& weights,
                             const TwrGainOptions& options) {
  options.Validate();
  const TwrModel model(params, options.sdc);
  ControllerDesign design =
      DesignTwrController(options.controller, model, weights, {}, options.q_schedule);
  TwrGainResult r;
  r.care = design.summary;
  if (design.controller && options.controller == ControllerKind::kNfoc) {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(5);
    x(2) = options.pitch_deg * kDegToRad;
    x(3) = options.pitch_rate_deg_s * kDegToRad;
    r.care = static_cast<NfocController&>(*design.controller).UpdateGain(x);
  }
  if (design.controller && r.care.IsUsable()) r.K = design.controller->gain();
  return r;
}

nlohmann::json TwrGainJson(const TwrGainOptions& options, const TwrGainResult& r) {
  nlohmann::json j;
  if (!r.ok()) {
    j["care"] = CareSummaryJson(r.care);
    return j;
  }
  const bool nfoc = options.controller == ControllerKind::kNfoc;
  j["controller"] = ToString(options.controller);
  if (nfoc) {
    j["sdc"] = options.sdc.ToString();
    j["q_schedule"] = options.q_schedule.ToString();
  }
  j["pitch_deg"] = options.pitch_deg;
  j["pitch_rate_deg_s"] = options.pitch_rate_deg_s;
  j["K"] = MatrixJson(r.K);
  j["state"] = {"theta", "theta_dot", "psi", "psi_dot", "theta_int"};
  j["care"] = CareSummaryJson(r.care);
  return j;
}

std::string TwrGainReport(const TwrGainOptions& options, const TwrGainResult& r) {
  if (!r.ok()) return "";
  const bool nfoc = options.controller == ControllerKind::kNfoc;
  return fmt::format(
             "K ({}{}), u = -K x; rows v1, v2; columns theta, theta_dot, psi, psi_dot, theta_int "
             "(SI)\n",
             ToString(options.controller),
             nfoc ? fmt::format(" frozen at x3 = {:g} deg, x4 = {:g} deg/s", options.pitch_deg,
                                options.pitch_rate_deg_s)
                  : std::string(", on the linearised model")) +
         FormatMatrix(r.K, 3) + r.care.BriefReport() + "\n";
}

}  // namespace nfoc
