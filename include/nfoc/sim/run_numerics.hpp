#pragma once
#include <optional>

#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/model/scaled_value.hpp"

namespace nfoc {

/// The largest one-step relative change of x6 that nfoc calls resolved. The held step's factor
/// 1 + c against the continuous loop's exp(c) puts an error of about |c| / 2 of the step's log
/// change into each step: 5 % at 0.1, 19 % at 0.5 while x6 winds up (log 1.5 = 0.405 against
/// 0.5) and 39 % at 0.5 while it unwinds (log 0.5 = -0.69 against -0.5).
inline constexpr double kResolvedX6Step = 0.1;

/// What following runs took and how far their augmented state wound up: one run's, or a sweep's
/// total over its runs (a range search's probes, a basin's cells, a Monte Carlo's plants).
struct RunNumerics {
  std::optional<PrecisionCounts> precision;  ///< NFOC runs only
  /// Saturation-augmented plants only: max |x6| [V], exact past double's range.
  std::optional<ScaledValue> peak_abs_x6;
  /// With peak_abs_x6: the largest relative change of x6 over one step while |x6| > lambda, and
  /// the steps that reversed its sign from there (SimulationResult's extended-step measures).
  /// Up to kResolvedX6Step the step resolves the windup; towards 1 the run's path, and so its
  /// outcome, is the step's.
  std::optional<double> max_x6_step;
  long x6_step_reversals = 0;
  /// Runs the controller stopped (it could not form a control: the precision cap, a Riccati
  /// equation without a certified solution), and of those the runs whose fall from the stop was
  /// proved, so that their end is the plant's and not the solver's.
  long control_failures = 0;
  long proved_falls = 0;
  /// Counts summed, maxima kept; absent parts stay absent.
  void Add(const RunNumerics& other);
};

}  // namespace nfoc
