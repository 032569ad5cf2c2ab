#include "nfoc/model/scaled_value.hpp"

#include <fmt/format.h>

namespace nfoc {

bool ScaledValue::AbsLess(const ScaledValue& a, const ScaledValue& b) {
  if (a.mantissa == 0.0 || b.mantissa == 0.0) return std::abs(a.mantissa) < std::abs(b.mantissa);
  int ea = 0, eb = 0;
  const double fa = std::frexp(std::abs(a.mantissa), &ea),
               fb = std::frexp(std::abs(b.mantissa), &eb);
  const long ta = static_cast<long>(ea) + a.exponent, tb = static_cast<long>(eb) + b.exponent;
  return ta != tb ? ta < tb : fa < fb;
}

std::string ScaledValue::Format(int digits) const {
  if (!std::isfinite(mantissa)) return fmt::format("{}", mantissa);
  const double v = ToDouble();
  if (std::isfinite(v) && v != 0.0 && std::abs(v) >= 1e-300)
    return fmt::format("{:.{}e}", v, digits);
  if (mantissa == 0.0) return fmt::format("{:.{}e}", 0.0, digits);
  // log10 |v| = d + f with d whole: the decimal exponent and 10^f in [1, 10), rounded to the
  // digits asked, carried when the rounding reaches 10.
  const double l = Log10Abs();
  double d = std::floor(l);
  double lead = std::pow(10.0, l - d);
  const double unit = std::pow(10.0, digits);
  lead = std::round(lead * unit) / unit;
  if (lead >= 10.0) {
    lead /= 10.0;
    d += 1.0;
  }
  return fmt::format("{}{:.{}f}e{}{}", mantissa < 0 ? "-" : "", lead, digits, d < 0 ? "-" : "+",
                     static_cast<long>(std::abs(d)));
}

}  // namespace nfoc
