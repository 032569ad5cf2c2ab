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
  if (other.max_x6_step && (!max_x6_step || *max_x6_step < *other.max_x6_step))
    max_x6_step = other.max_x6_step;
  x6_step_reversals += other.x6_step_reversals;
  control_failures += other.control_failures;
  proved_falls += other.proved_falls;
}

}  // namespace nfoc
