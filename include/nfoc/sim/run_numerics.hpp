#pragma once
#include <optional>

#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/model/scaled_value.hpp"

namespace nfoc {

/// What following runs took and how far their augmented state wound up: one run's, or a sweep's
/// total over its runs (a range search's probes, a basin's cells, a Monte Carlo's plants).
struct RunNumerics {
  std::optional<PrecisionCounts> precision;  ///< NFOC runs only
  /// Saturation-augmented plants only: max |x6| [V], exact past double's range.
  std::optional<ScaledValue> peak_abs_x6;
  /// Counts summed, maxima kept; absent parts stay absent.
  void Add(const RunNumerics& other);
};

}  // namespace nfoc
