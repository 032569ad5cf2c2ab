#pragma once
#include <optional>

#include "nfoc/control/nfoc_controller.hpp"

namespace nfoc {

/// What following runs took and how far their augmented state wound up: one run's, or a sweep's
/// total over its runs (a range search's probes, a basin's cells, a Monte Carlo's plants).
struct RunNumerics {
  std::optional<PrecisionCounts> precision;  ///< NFOC runs only
  std::optional<double> peak_abs_x6;         ///< saturation-augmented plants only: max |x6| [V]
  /// Counts summed, maxima kept; absent parts stay absent.
  void Add(const RunNumerics& other);
};

}  // namespace nfoc
