#pragma once
// Monte Carlo success rates for any experiment: independent trials (each seeded by its own index,
// so the count does not depend on the thread count or order), counted in batches that can stop
// early once the failures exceed what a pass allows, with the Wilson score interval.
#include <cstddef>
#include <functional>
#include <limits>

#include "nfoc/experiments/parallel.hpp"

namespace nfoc {

struct Interval {
  double lo = 0.0, hi = 0.0;
};
/// Wilson score interval for @p successes out of @p n at z (1.959964: 95 %).
/// @throws InputError for n == 0 or successes > n.
Interval WilsonInterval(std::size_t successes, std::size_t n, double z = 1.959963984540054);

struct SuccessCount {
  std::size_t evaluated = 0;  ///< trials run: all of them, or up to the batch that stopped it
  std::size_t successes = 0;
  bool stopped_early = false;  ///< the failures exceeded allowed_failures before the last trial
};

/// Runs @p trial(run, worker) for run = 0 .. runs - 1 in batches of @p batch trials (each batch on
/// every core, concurrently with distinct workers) and stops after the first batch in which the
/// failures exceed @p allowed_failures. Batches are whole: which trials ran depends on the batch
/// size only, never on the threads. @throws InputError("batch", ...) for a zero batch.
SuccessCount CountSuccesses(std::size_t runs,
                            const std::function<bool(std::size_t run, unsigned worker)>& trial,
                            const ParallelOptions& parallel = {},
                            std::size_t allowed_failures = std::numeric_limits<std::size_t>::max(),
                            std::size_t batch = 32);

}  // namespace nfoc
