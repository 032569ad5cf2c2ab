#include "nfoc/error.hpp"

#include <cmath>

#include <fmt/format.h>

namespace nfoc {

InputError::InputError(std::string_view field, std::string_view what)
    : std::invalid_argument(fmt::format("{}: {}", field, what)), field_(field) {}

namespace internal {

FieldError CheckFinite(std::string_view field, double value) {
  if (std::isfinite(value)) return {};
  return {std::string(field), fmt::format("must be finite, got {}", value)};
}

FieldError CheckPositive(std::string_view field, double value) {
  if (FieldError e = CheckFinite(field, value)) return e;
  if (value > 0.0) return {};
  return {std::string(field), fmt::format("must be > 0, got {}", value)};
}

FieldError CheckNonNegative(std::string_view field, double value) {
  if (FieldError e = CheckFinite(field, value)) return e;
  if (!(value < 0.0)) return {};
  return {std::string(field), fmt::format("must be >= 0, got {}", value)};
}

bool ReportValid(const FieldError& e, std::string* why) {
  if (!e) return true;
  if (why) *why = e.field + ": " + e.what;
  return false;
}

void ThrowIfInvalid(const FieldError& e) {
  if (e) throw InputError(e.field, e.what);
}

FieldError SplitWhy(const std::string& why) {
  const auto colon = why.find(": ");
  if (colon == std::string::npos) return {why, "is invalid"};
  return {why.substr(0, colon), why.substr(colon + 2)};
}

void RequireFinite(std::string_view field, double value) {
  ThrowIfInvalid(CheckFinite(field, value));
}

void RequirePositive(std::string_view field, double value) {
  ThrowIfInvalid(CheckPositive(field, value));
}

void RequireNonNegative(std::string_view field, double value) {
  ThrowIfInvalid(CheckNonNegative(field, value));
}

void RequireSize(std::string_view field, const Eigen::Ref<const Eigen::MatrixXd>& m,
                 Eigen::Index rows, Eigen::Index cols) {
  if (m.rows() == rows && m.cols() == cols) return;
  throw InputError(field,
                   fmt::format("has size {}x{}, expected {}x{}", m.rows(), m.cols(), rows, cols));
}

void RequireAllFinite(std::string_view field, const Eigen::Ref<const Eigen::MatrixXd>& m) {
  if (m.allFinite()) return;
  throw InputError(field, "contains a non-finite entry (NaN or Inf)");
}

}  // namespace internal
}  // namespace nfoc
