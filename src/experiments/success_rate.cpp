#include "nfoc/experiments/success_rate.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "nfoc/error.hpp"

namespace nfoc {

Interval WilsonInterval(std::size_t successes, std::size_t n, double z) {
  if (n == 0) throw InputError("runs", "the Wilson interval needs at least one run");
  if (successes > n) throw InputError("successes", "exceed the number of runs");
  internal::RequirePositive("z", z);
  const double nn = static_cast<double>(n);
  const double p = static_cast<double>(successes) / nn;
  const double z2 = z * z;
  const double denom = 1.0 + z2 / nn;
  const double centre = (p + z2 / (2.0 * nn)) / denom;
  const double half = z / denom * std::sqrt(p * (1.0 - p) / nn + z2 / (4.0 * nn * nn));
  Interval ci{std::max(0.0, centre - half), std::min(1.0, centre + half)};
  // Exact ends where the formula only rounds to them.
  if (successes == 0) ci.lo = 0.0;
  if (successes == n) ci.hi = 1.0;
  return ci;
}

SuccessCount CountSuccesses(std::size_t runs,
                            const std::function<bool(std::size_t run, unsigned worker)>& trial,
                            const ParallelOptions& parallel, std::size_t allowed_failures,
                            std::size_t batch) {
  if (batch == 0) throw InputError("batch", "must be at least 1");
  SuccessCount count;
  std::vector<char> ok(std::min(batch, runs));
  for (std::size_t start = 0; start < runs; start += batch) {
    const std::size_t n = std::min(batch, runs - start);
    ParallelFor(
        n, [&](std::size_t k, unsigned worker) { ok[k] = trial(start + k, worker) ? 1 : 0; },
        parallel);
    for (std::size_t k = 0; k < n; ++k) count.successes += ok[k] ? 1 : 0;
    count.evaluated += n;
    if (count.evaluated - count.successes > allowed_failures) {
      count.stopped_early = count.evaluated < runs;
      return count;
    }
  }
  return count;
}

}  // namespace nfoc
