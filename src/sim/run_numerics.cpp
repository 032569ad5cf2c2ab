#include "nfoc/sim/run_numerics.hpp"

#include <algorithm>

namespace nfoc {

void RunNumerics::Add(const RunNumerics& other) {
  if (other.precision) {
    if (!precision) precision.emplace();
    precision->Add(*other.precision);
  }
  if (other.peak_abs_x6) peak_abs_x6 = std::max(peak_abs_x6.value_or(0.0), *other.peak_abs_x6);
}

}  // namespace nfoc
