#pragma once
// The freedom SDRE has and LQR has not (issue 20): the choice of A(x) (TwrSdc's alpha blend of the
// two factorisations of Eq. (3)) and a state-dependent Q(x) (TwrQSchedule), searched for the
// largest stabilised pitch at each voltage limit, against the recovery bound.
//
// Two stages per limit: the range for every alpha with Q constant; then, at the best alpha, every
// Q(x) schedule offered. Best = the largest last stable pitch, the paper's choice (alpha = 1,
// Q constant) kept on a tie. The share of the gap closed is (best - paper) / (bound - paper).
#include <optional>
#include <string>
#include <vector>

#include "nfoc/experiments/range_search.hpp"
#include "nfoc/twr/basin.hpp"
#include "nfoc/twr/bound_comparison.hpp"
#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/model.hpp"

namespace nfoc {

struct SdcSearchOptions {
  /// The limits [V]; nullopt: unlimited.
  std::vector<std::optional<double>> limits_V = {std::nullopt, 48.0, 8.3};
  std::vector<double> alphas = {0.0, 0.25, 0.5, 0.75, 1.0};  ///< each in [0, 1]; 1 is added
  /// Tried at each limit's best alpha, beside the constant Q.
  std::vector<TwrQSchedule> q_schedules = {
      {-0.18, 0.0}, {10.0, 0.0}, {100.0, 0.0}, {0.0, -0.18}, {0.0, 10.0}};
  /// Q_c's reading under a limit. The energy reading by default: the printed one winds x6 up
  /// (issue 15) into multiprecision updates, which a search of many candidates cannot afford
  /// (BENCHMARKS.md has the cost); nfoc range --qc printed --sdc ... runs any single candidate.
  QcReading qc = QcReading::kEnergy;
  double range_resolution_deg = 0.1;
  double range_scan_step_deg = 2.5;
  double range_hi_deg = 134.0;  ///< below the criterion's 135 deg, where SDCs can take NFOC
  double dt = 1e-3;             ///< RK4 step [s]
  int nfoc_max_bits = 256;      ///< cap on the multiprecision updates of the saturated runs
  /// The basin maps of the paper's choice and the best, at the limit where the best gains most
  /// (unlimited when nothing gains); 0 points: no maps.
  std::size_t basin_pitch_points = 41, basin_rate_points = 41;
  double basin_rate_deg_s = 600.0;  ///< the maps' pitch-rate axis is +-this
  unsigned threads = 0;

  /// false and a message naming the field when a value is out of range.
  bool IsValid(std::string* why) const;
  /// @throws InputError naming the field.
  void Validate() const;
};

struct SdcCandidate {
  TwrSdc sdc;
  TwrQSchedule q_schedule;
  RangeResult range;
  /// "alpha 0.25, Q constant", "paper's (alpha 1), Q(x) 10,0".
  std::string Describe() const;
};

struct SdcSearchRow {
  std::optional<double> lambda_V;
  std::vector<SdcCandidate> alphas;     ///< Q constant, in SdcSearchOptions::alphas' order
  std::vector<SdcCandidate> schedules;  ///< at the best alpha, in q_schedules' order
  SdcCandidate paper, best;
  std::optional<double> bound_deg;
  bool bound_is_lower_estimate = false;  ///< every pitch searched recoverable: at least bound_deg
  /// (best - paper) / (bound - paper); none without a bound or when the paper's range is at it.
  std::optional<double> gap_closed;
};

struct SdcSearch {
  SdcSearchOptions options;
  std::vector<SdcSearchRow> rows;
  /// The basin maps of the paper's choice and of the best at basin_row's limit (empty without).
  std::optional<std::size_t> basin_row;
  std::optional<BasinMap> paper_basin, best_basin;
};

/// Runs the search. The bound at each limit is taken from @p bounds where a row has the same
/// limit (nfoc reproduce passes its bound comparison), else computed (ComputeTwrBound).
/// @throws InputError for invalid options.
SdcSearch SearchSdcFamilies(const SdcSearchOptions& options,
                            const std::vector<BoundComparisonRow>& bounds = {});

/// lambda_V,stage,alpha,balance_gain,wheel_gain,range_deg,bound_deg (one row per candidate).
std::string SdcSearchCsv(const SdcSearch& search);

/// Writes sdc_search.csv, sdc_search.png/svg (range against alpha per limit, the bound beside)
/// and, with basins, sdc_basins.png/svg (the paper's and the best side by side) into @p dir.
/// Returns "" or what went wrong with the figures. @throws InputError("out", ...).
std::string WriteSdcSearch(const SdcSearch& search, const std::string& dir);

}  // namespace nfoc
