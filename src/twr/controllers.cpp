#include "nfoc/twr/controllers.hpp"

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
                                     const TwrWeights& weights, const CareOptions& options) {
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
  auto nfoc = std::make_unique<NfocController>(model, Q, R, options);
  design.summary = nfoc->UpdateGain(Eigen::VectorXd::Zero(TwrModel::kStates));
  if (design.summary.IsUsable()) design.controller = std::move(nfoc);
  return design;
}

}  // namespace nfoc
