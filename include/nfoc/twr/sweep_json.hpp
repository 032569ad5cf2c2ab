#pragma once
// The robot's sweeps as JSON, in the shape `nfoc range|basin --json` prints: the CLI prints it
// and the Python module turns it into a dict, so both give the same fields from one definition.
// Objects keep their keys sorted (nlohmann::json), so the bytes do not depend on build order.
#include <optional>

#include <nlohmann/json.hpp>

#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/experiments/range_search.hpp"
#include "nfoc/io/json.hpp"  // NumberOrNull, MatrixJson, VectorJson
#include "nfoc/sim/run_numerics.hpp"
#include "nfoc/twr/basin.hpp"
#include "nfoc/twr/range.hpp"
#include "nfoc/twr/run.hpp"
#include "nfoc/twr/scenario.hpp"
#include "nfoc/twr/sdc_search.hpp"

namespace nfoc {

/// {"double": N, "multiprecision": {"128": N, ...}, "max_bits": B}
nlohmann::json PrecisionCountsJson(const PrecisionCounts& c);

/// {"precision": PrecisionCountsJson, "peak_abs_x6": V, "max_x6_step": c,
/// "x6_step_reversals": N, "x6_step_resolved": c <= kResolvedX6Step}, each only when the runs
/// had it (NFOC runs count precisions; saturation-augmented plants have an x6): an object to
/// merge into another with update().
nlohmann::json RunNumericsJson(const RunNumerics& n);

/// One run's outcome, as `nfoc simulate --json` prints it under its flags: stable, verdict,
/// status, reason (when stopped), stop_time_s, control_updates, the peaks (V, deg/s, deg),
/// settling times (null when not settled), settling_band, final_state (SI, x6 null past double's
/// range), peak_abs_x6 and log10_peak_abs_x6 (augmented plants) and precision (NFOC).
nlohmann::json TwrRunResultJson(const TwrRunResult& r);

/// The lines `nfoc simulate` prints about the run: the verdict, peaks, settling times, final
/// theta and psi, and peak |x6| with the largest one-step change of x6 (augmented plants); each
/// starts with two spaces and ends with a newline. Non-finite values read "non-finite".
std::string TwrRunReport(const TwrRunResult& r);

/// "updates: N in double, N at B bits, ...; highest precision B bits".
std::string DescribePrecisionCounts(const PrecisionCounts& c);

/// RunNumericsJson as one line ("updates: ...; peak |x6| = ... V"), empty when the runs had
/// neither.
std::string DescribeRunNumerics(const RunNumerics& n);

/// One range search: last_stable_deg, first_unstable_deg (null when absent), failure_verdict,
/// stable_above_failure_deg, runs (the probes), and RunNumericsJson over the probes.
nlohmann::json RangeResultJson(const RangeResult& r);

/// The step ladder's answer, as `nfoc range --json`: RangeResultJson of the final step with its
/// dt, scenario, criterion, resolution_deg, duration_s, converged_in_dt, lo_deg, hi_deg, hint_deg
/// (null without), for NFOC precision_setting and (auto) precision_cap_bits, and steps (each
/// rung's RangeResultJson with its dt and probes: each run's pitch_deg, stable, verdict, reused
/// (taken from a journal) and RunNumericsJson, in the order run). @p run and @p search are what the
/// ladder was given.
nlohmann::json RangeLadderJson(const RangeLadderResult& r, const TwrScenario& scenario,
                               const TwrRunOptions& run, const RangeSearchOptions& search);

/// A basin map's summary, as `nfoc basin --json` without its process and file fields: scenario,
/// criterion, cells, stable, dt, duration_s, warm_fallbacks, paper_range_deg and
/// RunNumericsJson(@p numerics). @p numerics is the cells' total, passed in because a map
/// gathered from several processes carries its cells' outcomes but not their counts.
nlohmann::json BasinJson(const BasinMap& map, const RunNumerics& numerics);

/// The SDC search, as `nfoc sdc --json`: options, and per limit (saturation_V, null unlimited)
/// bound_deg, bound_is_lower_estimate, paper and best (each sdc, q_schedule, last_stable_deg,
/// first_unstable_deg, runs), gap_closed, and every candidate by stage.
nlohmann::json SdcSearchJson(const SdcSearch& search);

}  // namespace nfoc
