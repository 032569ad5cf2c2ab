#pragma once
// A number m 2^E kept as a double m and an exponent E, for the states SdcPlant's range extension
// lets leave double's range (the wound-up x6 passes 1e300 V). Exact: nothing is rounded beyond m.
#include <cmath>
#include <string>

namespace nfoc {

struct ScaledValue {
  double mantissa = 0.0;
  int exponent = 0;

  /// m 2^E, +-inf past double's range.
  double ToDouble() const { return std::ldexp(mantissa, exponent); }
  /// log10 |m 2^E|, finite whenever m is finite and non-zero (-inf for 0).
  double Log10Abs() const {
    return std::log10(std::abs(mantissa)) + exponent * 0.30102999566398119521;
  }
  /// |a| < |b| for finite mantissas, whatever the exponents.
  static bool AbsLess(const ScaledValue& a, const ScaledValue& b);
  /// In %.{digits}e form, e.g. "2.279e+300" or "-4.1e+1234", past double's range too; "nan",
  /// "inf" or "-inf" for a non-finite mantissa.
  std::string Format(int digits = 3) const;
};

}  // namespace nfoc
