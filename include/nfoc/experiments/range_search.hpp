#pragma once
// The largest initial pitch from which a controller stabilises the robot (Section 4.2-4.3:
// NFOC 87.2 deg, LOC 65.7 deg; at 48 V NFOC 88.0, LOC 56.3).
//
// The search never assumes more than it checks: a coarse scan over the whole interval first
// (in parallel), then a search on the grid of the resolution inside the first stable ->
// unstable bracket. The bracket is cut in three per round (two probes at once) whatever the
// number of threads, so the answer does not depend on it. Stable probes above the first failure
// in the scan are reported: they mean the stable set is not an interval.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "nfoc/experiments/parallel.hpp"
#include "nfoc/sim/run_numerics.hpp"

namespace nfoc {

struct RangeProbe;

struct RangeSearchOptions {
  double lo_deg = 0.0;   ///< the scan starts here (and must be stable for a bracket)
  double hi_deg = 90.0;  ///< and ends here
  double resolution_deg = 0.01;
  double scan_step_deg = 2.5;
  ParallelOptions parallel;
  /// A previous answer (say at twice the step): skip the full scan and bracket around it,
  /// widening the bracket until its ends really are stable and unstable.
  std::optional<double> hint_deg;
  /// Instead of scanning and bisecting: walk up the grid from lo_deg, two points at a time
  /// whatever the number of threads, until the first failure. Where a failing run costs far more
  /// than a stable one (through the 48 V windup a fall costs tens of balances, BENCHMARKS.md
  /// section 4), this spends one or two failures where a bisection spends several. Not with a hint.
  bool ascend = false;
  /// Called with each probe as it finishes, one call at a time, before the search moves on: a
  /// log for searches that run for hours (the result lists every probe only at the end).
  std::function<void(const RangeProbe&)> on_probe;
  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range; Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  /// @throws InputError naming the field.
  void Validate() const;
};

struct RangeProbe {
  double pitch_deg = 0.0;
  bool stable = false;
  std::string verdict;
  RunNumerics numerics;
  /// Not run by this search: taken from an earlier one's journal (StepLadderOptions::known).
  bool reused = false;
};

struct RangeResult {
  std::optional<double> last_stable_deg;     ///< none when lo_deg itself fails
  std::optional<double> first_unstable_deg;  ///< none when every scan point is stable
  std::vector<RangeProbe> probes;            ///< scan then search, in evaluation order
  std::vector<double> stable_above_failure;  ///< scan points stable beyond the first failure
  /// The verdict at first_unstable_deg, i.e. why the range ends there.
  std::string failure_verdict;
  /// Over every probe: updates by precision, the largest |x6| and the highest precision reached.
  RunNumerics numerics;
};

/// A probe: is the run from this pitch stable? Called concurrently with distinct workers.
using StabilityProbe = std::function<RangeProbe(double pitch_deg, unsigned worker)>;

RangeResult FindStabilisationLimit(const StabilityProbe& probe, const RangeSearchOptions& options);

}  // namespace nfoc
