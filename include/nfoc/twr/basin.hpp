#pragma once
// Region of attraction as a map: one closed-loop run per initial (pitch, pitch rate) on a grid,
// each judged by the stability criterion. The paper's single-angle ranges are the map's row at
// zero pitch rate.
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "nfoc/experiments/grid_map.hpp"
#include "nfoc/experiments/parallel.hpp"
#include "nfoc/sim/simulate.hpp"
#include "nfoc/twr/controllability_map.hpp"  // GridAxis, ParseGridAxis
#include "nfoc/twr/run.hpp"
#include "nfoc/twr/scenario.hpp"

namespace nfoc {

struct BasinOptions {
  TwrScenario scenario;
  /// Linear spacing only, within +-run.criterion.max_pitch_deg (every cell is a run's start).
  GridAxis pitch_deg = GridAxis::Linear(-90.0, 90.0, 61);
  GridAxis pitch_rate_deg_s = GridAxis::Linear(-600.0, 600.0, 61);  ///< linear spacing only
  TwrRunOptions run;  ///< pitch and pitch rate are set per cell; dt, duration, criterion used
  ParallelOptions parallel;

  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range; Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  /// @throws InputError naming the field.
  void Validate() const;
};

/// One run. Cells are stored pitch-fastest: index = rate_index * pitch.count + pitch_index.
struct BasinCell {
  bool stable = false;
  RunStatus status = RunStatus::kCompleted;
  double stop_time_s = 0.0;
  /// Last time |psi| was at or above the criterion's final-pitch band, plus one step: when the
  /// pitch entered the band for good. Only for stable runs.
  std::optional<double> settle_time_s;
  long fallbacks = 0;  ///< NFOC updates where the warm path fell back to the reference solve
  RunNumerics numerics;
};

struct BasinMap {
  BasinOptions options;
  std::vector<double> pitch_values, rate_values;  ///< the axes' grid values
  std::vector<BasinCell> cells;

  std::size_t size() const { return cells.size(); }
  double PitchDeg(std::size_t cell) const;
  double PitchRateDegS(std::size_t cell) const;
  std::size_t StableCount() const;
  /// Over the cells run (all, or a share's): precision counts, largest |x6|, highest precision.
  RunNumerics Numerics() const;
};

/// The cell indices a share of the grid owns: every `shares`-th cell from `share` (striding
/// spreads the expensive stable middle of the map evenly over the shares).
std::vector<std::size_t> BasinShare(std::size_t cells, int share, int shares);

/// Runs the cells listed (all when @p only is empty) on every core, through the core's MapGrid;
/// the rest stay default. Each run starts from a freshly reset controller, so a cell's result does
/// not depend on the thread, the share, or the order.
/// @throws InputError for invalid options or a design with no stabilising controller.
BasinMap MapBasin(const BasinOptions& options, const std::vector<std::size_t>& only = {});

/// Runs one cell (what MapBasin does per index), on @p experiment.
BasinCell RunBasinCell(TwrExperiment& experiment, const BasinOptions& options, double pitch_deg,
                       double pitch_rate_deg_s);

/// The CSV: a header, then one row per cell in index order, numbers at full precision, so two
/// maps are equal exactly when their CSVs are byte-identical.
std::string BasinCsv(const BasinMap& map);

/// The paper's single-angle range for this scenario (deg), if it states one: NFOC 87.2 and LOC
/// 65.7 unsaturated; at 48 V NFOC 88.0, LOC 56.3.
std::optional<double> PaperRangeDeg(const TwrScenario& scenario);

/// gnuplot's image data for the map: "pitch rate value" lines, scanlines along pitch, a blank
/// line between pitch-rate rows; the value is the settle time of a stable run, -1 otherwise.
std::string BasinGridDat(const BasinMap& map);

/// gnuplot's colour scale for BasinGridDat: settle time from 0 to the run's duration, grey for a
/// cell not stabilised.
std::string BasinColourScale(const BasinOptions& options);

/// Writes basin.csv, basin_grid.dat and the figure basin.png / basin.svg into @p dir. Returns
/// the figure's problem, if any (the data is written regardless).
/// @throws InputError("out", ...) when the directory cannot be created or written.
std::string WriteBasin(const BasinMap& map, const std::string& dir);

}  // namespace nfoc
