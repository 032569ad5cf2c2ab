#include "nfoc/sim/run_numerics.hpp"

#include <algorithm>

namespace nfoc {

void RunNumerics::Add(const RunNumerics& other) {
  if (other.precision) {
    if (!precision) precision.emplace();
    precision->Add(*other.precision);
  }
  if (other.peak_abs_x6 && (!peak_abs_x6 || ScaledValue::AbsLess(*peak_abs_x6, *other.peak_abs_x6)))
    peak_abs_x6 = other.peak_abs_x6;
  control_failures += other.control_failures;
  proved_falls += other.proved_falls;
}

}  // namespace nfoc
