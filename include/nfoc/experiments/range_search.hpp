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
#include "nfoc/experiments/twr_scenario.hpp"

namespace nfoc {

struct RangeSearchOptions {
  double lo_deg = 0.0;   ///< the scan starts here (and must be stable for a bracket)
  double hi_deg = 90.0;  ///< and ends here
  double resolution_deg = 0.01;
  double scan_step_deg = 2.5;
  ParallelOptions parallel;
  /// A previous answer (say at twice the step): skip the full scan and bracket around it,
  /// widening the bracket until its ends really are stable and unstable.
  std::optional<double> hint_deg;
  /// @throws InputError naming the field.
  void Validate() const;
};

struct RangeProbe {
  double pitch_deg = 0.0;
  bool stable = false;
  std::string verdict;
};

struct RangeResult {
  std::optional<double> last_stable_deg;     ///< none when lo_deg itself fails
  std::optional<double> first_unstable_deg;  ///< none when every scan point is stable
  std::vector<RangeProbe> probes;            ///< scan then search, in evaluation order
  std::vector<double> stable_above_failure;  ///< scan points stable beyond the first failure
  /// The verdict at first_unstable_deg, i.e. why the range ends there.
  std::string failure_verdict;
};

/// A probe: is the run from this pitch stable? Called concurrently with distinct workers.
using StabilityProbe = std::function<RangeProbe(double pitch_deg, unsigned worker)>;

RangeResult FindStabilisationLimit(const StabilityProbe& probe, const RangeSearchOptions& options);

/// The probe for a scenario: one TwrExperiment per worker, built on first use.
/// @p run carries dt, duration, integrator and criterion; its pitch is set per probe.
/// @p workers must be at least the search's WorkerCount(options.parallel); a call from a worker
/// beyond it throws InputError("workers", ...).
StabilityProbe MakeTwrProbe(const TwrScenario& scenario, const TwrRunOptions& run,
                            unsigned workers);

/// One rung of the step ladder.
struct RangeAtStep {
  double dt = 0.0;
  RangeResult range;
};

struct StepLadderOptions {
  double first_dt = 1e-3;
  double min_dt = 1.25e-5;  ///< stop halving here even if not converged
};

struct RangeLadderResult {
  std::vector<RangeAtStep> steps;  ///< in the order run, dt halving
  /// The last two answers differ by at most one grid step (the resolution).
  bool converged = false;
  /// The answer at the finest step run (the converged one when converged).
  const RangeAtStep& final_step() const { return steps.back(); }
};

/// Repeats the search at halved steps until the answer moves by less than the resolution.
/// @throws InputError for invalid options.
RangeLadderResult FindStabilisationLimitOverSteps(const TwrScenario& scenario,
                                                  const TwrRunOptions& run,
                                                  const RangeSearchOptions& options,
                                                  const StepLadderOptions& ladder);

}  // namespace nfoc
