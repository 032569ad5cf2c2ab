#pragma once
// The robot's stabilisation range: FindStabilisationLimit's probe for a TwrScenario, and the
// range repeated at halved steps until it converges.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "nfoc/experiments/range_search.hpp"
#include "nfoc/twr/run.hpp"
#include "nfoc/twr/scenario.hpp"

namespace nfoc {

/// The probe for a scenario: one TwrExperiment per worker, built on first use.
/// @p run carries dt, duration, integrator and criterion; its pitch is set per probe.
/// @p workers must be at least the search's WorkerCount(options.parallel); a call from a worker
/// beyond it throws InputError("workers", ...).
StabilityProbe MakeTwrProbe(const TwrScenario& scenario, const TwrRunOptions& run,
                            unsigned workers);

/// One search at one RK4 step @p dt on the calling thread (search.parallel is ignored): for
/// sweeps that run many searches side by side, each answer independent of the thread count.
RangeResult FindStabilisationLimitSerial(const TwrScenario& scenario, double dt,
                                         RangeSearchOptions search);

/// One rung of the step ladder.
struct RangeAtStep {
  double dt = 0.0;
  RangeResult range;
};

struct StepLadderOptions {
  double first_dt = 1e-3;
  double min_dt = 1.25e-5;  ///< stop halving here even if not converged
  /// RangeSearchOptions::on_probe with the rung's step [s]; it replaces the search's own.
  std::function<void(double dt, const RangeProbe&)> on_probe;
  /// A run already made at this step and pitch (an interrupted search's journal,
  /// range_journal.hpp): used, marked reused, instead of running it again; none: run it.
  std::function<std::optional<RangeProbe>(double dt, double pitch_deg)> known;

  /// False, and "field: what was expected" in *why (when given), unless both steps are finite
  /// and > 0 (first_dt reported as "dt"); Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  void Validate() const;
};

struct RangeLadderResult {
  std::vector<RangeAtStep> steps;  ///< in the order run, dt halving
  /// The last two answers differ by at most one grid step (the resolution).
  bool converged = false;
  /// The answer at the finest step run (the converged one when converged).
  const RangeAtStep& final_step() const { return steps.back(); }
};

/// Repeats the search at halved steps until the answer moves by less than the resolution.
/// @throws InputError for invalid options, and InputError("lo" / "hi") for a search end outside
/// the criterion's pitch range (StabilityCriterion::RequireInitialPitch).
RangeLadderResult FindStabilisationLimitOverSteps(const TwrScenario& scenario,
                                                  const TwrRunOptions& run,
                                                  const RangeSearchOptions& options,
                                                  const StepLadderOptions& ladder);

}  // namespace nfoc
