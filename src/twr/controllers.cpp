#include "nfoc/twr/controllers.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <utility>

#include <fmt/format.h>

#include "nfoc/control/lqr.hpp"
#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"

namespace nfoc {

bool TwrWeights::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    if (Q.size() != 5)
      return FieldError{"weights.Q", fmt::format("needs 5 entries, got {}", Q.size())};
    if (R.size() != 2)
      return FieldError{"weights.R", fmt::format("needs 2 entries, got {}", R.size())};
    for (Eigen::Index i = 0; i < Q.size(); ++i)
      if (FieldError e = internal::CheckNonNegative(fmt::format("weights.Q[{}]", i), Q(i)))
        return e;
    for (Eigen::Index i = 0; i < R.size(); ++i)
      if (FieldError e = internal::CheckPositive(fmt::format("weights.R[{}]", i), R(i))) return e;
    return {};
  };
  return internal::ReportValid(check(), why);
}

void TwrWeights::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

bool TwrQSchedule::IsValid(std::string* why) const {
  for (const auto& [name, gain] :
       {std::pair{"balance_gain", balance_gain}, {"wheel_gain", wheel_gain}}) {
    if (std::isfinite(gain) && gain >= kMinGain && gain <= kMaxGain) continue;
    if (why)
      *why = fmt::format("{}: must be within [{:.4f}, {:g}] per rad^2, got {}", name, kMinGain,
                         kMaxGain, gain);
    return false;
  }
  return true;
}

std::string TwrQSchedule::ToString() const {
  return IsConstant() ? "none" : fmt::format("{},{}", balance_gain, wheel_gain);
}

TwrQSchedule ParseTwrQSchedule(std::string_view text, std::string_view field) {
  if (text == "none") return {};
  const auto number = [&](std::string_view part) {
    double v = std::nan("");
    const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), v);
    if (part.empty() || ec != std::errc() || end != part.data() + part.size())
      throw InputError(std::string(field),
                       fmt::format("'{}' is not none, B or B,W (gains per rad^2)", text));
    return v;
  };
  TwrQSchedule s;
  const std::size_t comma = text.find(',');
  s.balance_gain = number(text.substr(0, comma));
  if (comma != std::string_view::npos) s.wheel_gain = number(text.substr(comma + 1));
  if (std::string why; !s.IsValid(&why)) throw InputError(std::string(field), why);
  return s;
}

WeightSchedule TwrWeightSchedule(const TwrQSchedule& schedule, const TwrWeights& weights,
                                 WeightSchedule then) {
  if (std::string why; !schedule.IsValid(&why)) throw InputError("q-schedule", why);
  if (schedule.IsConstant()) return then;
  const Eigen::VectorXd q = weights.Q;
  return [schedule, q, then = std::move(then)](const ConstVecRef& x, MatRef Q, MatRef R) {
    const double x3_sq = x(2) * x(2);
    const double balance = std::max(0.0, 1.0 + schedule.balance_gain * x3_sq);
    const double wheel = std::max(0.0, 1.0 + schedule.wheel_gain * x3_sq);
    for (Eigen::Index i : {0, 1, 4}) Q(i, i) = q(i) * wheel;
    for (Eigen::Index i : {2, 3}) Q(i, i) = q(i) * balance;
    if (then) then(x, Q, R);
  };
}

ControllerKind ParseControllerKind(std::string_view name) {
  if (name == "loc") return ControllerKind::kLoc;
  if (name == "nfoc") return ControllerKind::kNfoc;
  throw InputError("controller",
                   fmt::format("unknown controller '{}', expected loc or nfoc", name));
}

const char* ToString(ControllerKind kind) {
  switch (kind) {
    case ControllerKind::kLoc:
      return "loc";
    case ControllerKind::kNfoc:
      return "nfoc";
  }
  return "unknown";
}

ControllerDesign DesignTwrController(ControllerKind kind, const TwrModel& model,
                                     const TwrWeights& weights, const CareOptions& options,
                                     const TwrQSchedule& schedule) {
  weights.Validate();
  const Eigen::MatrixXd Q = weights.Q.asDiagonal();
  const Eigen::MatrixXd R = weights.R.asDiagonal();
  ControllerDesign design;
  if (kind == ControllerKind::kLoc) {
    Eigen::MatrixXd A, B;
    model.Linearised(A, B);
    LqrResult lqr = Lqr(A, B, Q, R, options);
    design.summary = lqr.summary;
    if (lqr.summary.IsUsable())
      design.controller = std::make_unique<LinearController>(lqr.K, lqr.summary, "loc");
    return design;
  }
  auto nfoc =
      std::make_unique<NfocController>(model, Q, R, options, TwrWeightSchedule(schedule, weights));
  design.summary = nfoc->UpdateGain(Eigen::VectorXd::Zero(TwrModel::kStates));
  if (design.summary.IsUsable()) design.controller = std::move(nfoc);
  return design;
}

}  // namespace nfoc
