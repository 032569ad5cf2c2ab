#include "nfoc/experiments/grid_axis.hpp"

#include <charconv>
#include <cmath>
#include <string>
#include <system_error>

#include <fmt/format.h>

#include "nfoc/error.hpp"

namespace nfoc {

GridAxis GridAxis::Linear(double lo, double hi, std::size_t count) {
  return GridAxis{lo, hi, count, Spacing::kLinear};
}

GridAxis GridAxis::LogSymmetric(double lo, double hi, std::size_t count) {
  return GridAxis{lo, hi, count, Spacing::kLogSymmetric};
}

GridAxis GridAxis::Fixed(double value) {
  return GridAxis{value, value, 1, Spacing::kLinear};
}

FieldError GridAxis::Check(std::string_view field) const {
  if (FieldError e = internal::CheckFinite(field, lo)) return e;
  if (FieldError e = internal::CheckFinite(field, hi)) return e;
  if (fixed()) return {};
  const std::string f(field);
  if (count < 2) return {f, fmt::format("needs N >= 2 points, got {}", count)};
  if (count > kMaxGridAxisCount)
    return {f, fmt::format("N = {} is above the limit of {}", count, kMaxGridAxisCount)};
  if (!(lo < hi)) return {f, fmt::format("needs A < B, got {:g}:{:g}", lo, hi)};
  if (spacing == Spacing::kLogSymmetric && !(lo > 0.0))
    return {f, fmt::format("a log-symmetric range spans the magnitudes A..B and needs 0 < A, got "
                           "A = {:g}",
                           lo)};
  return {};
}

void GridAxis::Validate(std::string_view field) const {
  internal::ThrowIfInvalid(Check(field));
}

std::vector<double> GridAxis::Values() const {
  if (fixed()) return {lo};
  std::vector<double> v;
  const double last = static_cast<double>(count - 1);
  if (spacing == Spacing::kLinear) {
    v.reserve(count);
    // (hi - lo) * i / last rather than a running sum: symmetric ranges hit 0 exactly.
    for (std::size_t i = 0; i < count; ++i)
      v.push_back(i + 1 == count ? hi : lo + (hi - lo) * static_cast<double>(i) / last);
    return v;
  }
  const double a = std::log10(lo), b = std::log10(hi);
  std::vector<double> mag(count);
  for (std::size_t i = 0; i < count; ++i)
    mag[i] = i == 0 ? lo : i + 1 == count ? hi : std::pow(10.0, a + (b - a) * i / last);
  v.reserve(2 * count);
  for (std::size_t i = count; i-- > 0;) v.push_back(-mag[i]);
  for (double m : mag) v.push_back(m);
  return v;
}

GridAxis ParseGridAxis(std::string_view text, std::string_view field, GridAxis::Spacing spacing) {
  const std::string shown(text);
  const auto first = text.find(':');
  const auto second = first == std::string_view::npos ? first : text.find(':', first + 1);
  if (second == std::string_view::npos || text.find(':', second + 1) != std::string_view::npos)
    throw InputError(field, fmt::format("expected A:B:N, got '{}'", shown));
  auto number = [&](std::string_view part, const char* what) {
    if (!part.empty() && part.front() == '+') part.remove_prefix(1);
    double value = 0.0;
    const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), value);
    if (part.empty() || ec != std::errc() || end != part.data() + part.size() ||
        !std::isfinite(value))
      throw InputError(field, fmt::format("{} in '{}' is not a finite number", what, shown));
    return value;
  };
  const double lo = number(text.substr(0, first), "A");
  const double hi = number(text.substr(first + 1, second - first - 1), "B");
  const std::string_view n_text = text.substr(second + 1);
  unsigned long long n = 0;
  const auto [end, ec] = std::from_chars(n_text.data(), n_text.data() + n_text.size(), n);
  if (n_text.empty() || ec != std::errc() || end != n_text.data() + n_text.size())
    throw InputError(field, fmt::format("N in '{}' is not a whole number", shown));
  if (n < 2) throw InputError(field, fmt::format("needs N >= 2 points, got {}", n));
  if (n > kMaxGridAxisCount)
    throw InputError(field, fmt::format("N = {} is above the limit of {}", n, kMaxGridAxisCount));
  GridAxis axis{lo, hi, static_cast<std::size_t>(n), spacing};
  axis.Validate(field);
  return axis;
}

}  // namespace nfoc
