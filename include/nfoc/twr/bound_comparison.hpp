#pragma once
// Every controller against the recovery bound (issue 20): for each voltage limit lambda, the
// largest pitch any voltage history recovers (experiments/twr_bound.hpp) beside the ranges of
// NFOC (Q_c printed and energy readings) and LOC (augmented and clipped readings), and each
// one's share of the bound. Unlimited: the bound is the search's end (every pitch below it is
// recoverable), beside unsaturated NFOC and LOC.
#include <optional>
#include <string>
#include <vector>

#include "nfoc/experiments/range_search.hpp"
#include "nfoc/twr/bound.hpp"
#include "nfoc/twr/scenario.hpp"

namespace nfoc {

struct BoundComparisonOptions {
  /// The limits [V]; nullopt: unlimited.
  std::vector<std::optional<double>> limits_V = {6.5, 8.3, 12.0, 24.0, 48.0, std::nullopt};
  double bound_resolution_deg = 0.05;
  double range_resolution_deg = 0.1;
  double range_scan_step_deg = 2.5;
  double range_hi_deg = 90.0;  ///< the controllers' search end (the paper's ranges are below it)
  /// Where the bound was found (not merely a lower estimate), the controllers' scan ends this
  /// far past it instead, if that is lower: no controller is stable beyond the physical bound,
  /// and the margin still shows one that beats a wrong one (an NLP's local optimum). The runs
  /// above a low limit's bound are most of a search's cost (each winds x6 up to the cap).
  double range_margin_deg = 10.0;
  double dt = 1e-3;                   ///< RK4 step of LOC and unsaturated NFOC runs [s]
  double saturated_nfoc_dt = 2.5e-4;  ///< of saturated NFOC (its x6 is stiff) [s]
  /// Cap on the saturated NFOC's multiprecision Riccati updates (the printed reading's windup).
  int nfoc_max_bits = 256;
  unsigned threads = 0;
  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range; Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  /// @throws InputError naming the field.
  void Validate() const;
};

struct BoundComparisonEntry {
  std::string controller;  ///< "NFOC, Q_c printed", "LOC, clipped", ...
  TwrScenario scenario;
  double dt = 0.0;
  double hi_deg = 0.0;  ///< where its scan ended (range_hi_deg, or the bound + range_margin_deg)
  RangeResult range;
  /// range / bound; none without either.
  std::optional<double> share;
};

struct BoundComparisonRow {
  std::optional<double> lambda_V;
  std::optional<double> bound_deg;       ///< the last recoverable pitch
  bool bound_is_lower_estimate = false;  ///< recoverable at the search's end: at least bound_deg
  std::string bound_status;              ///< RecoveryBoundStatus, and where/why the solver failed
  std::optional<double> minimum_time_s;
  std::vector<BoundComparisonEntry> entries;
};

struct BoundComparison {
  BoundComparisonOptions options;
  TwrBoundOptions bound_options;  ///< for the first row (saturation_V varies by row)
  std::vector<BoundComparisonRow> rows;
  /// Entries whose range exceeds the bound by more than the two bisections' resolutions together:
  /// a wrong bound (a local NLP optimum) or a controller exceeding the limit; empty when sound.
  std::vector<std::string> beats_bound;
};

/// @throws InputError for invalid options.
BoundComparison CompareWithBound(const BoundComparisonOptions& options);

/// lambda_V,bound_deg,controller,range_deg,share (one row per entry; lambda empty = unlimited).
std::string BoundComparisonCsv(const BoundComparison& c);

/// Writes bound_comparison.csv and bound_comparison.png/svg (ranges and bound against lambda)
/// into @p dir; returns "" or why there is no figure. @throws InputError("out", ...).
std::string WriteBoundComparison(const BoundComparison& c, const std::string& dir);

}  // namespace nfoc
