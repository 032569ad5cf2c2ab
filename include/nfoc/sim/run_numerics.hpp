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
  /// Runs the controller stopped (it could not form a control: the precision cap, a Riccati
  /// equation without a certified solution), and of those the runs whose fall from the stop was
  /// proved, so that their end is the plant's and not the solver's.
  long control_failures = 0;
  long proved_falls = 0;
  /// Counts summed, maxima kept; absent parts stay absent.
  void Add(const RunNumerics& other);
};

}  // namespace nfoc
