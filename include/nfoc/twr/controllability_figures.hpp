#pragma once
// A controllability map of the paper drawn end to end: the grid (Figures 2, 15-18), optionally a
// closed-loop run on top (Figures 5, 7, 9, 10), the CSV and plot data, the gnuplot figures and the
// numbers a report quotes from them. `nfoc ctrb` and `nfoc reproduce` are both front ends to it.
#include <array>
#include <cmath>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "nfoc/twr/controllability_map.hpp"
#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/parameters.hpp"
#include "nfoc/twr/run.hpp"

namespace nfoc {

/// The closed-loop run drawn on a map.
struct ControllabilityRunSpec {
  ControllerKind controller = ControllerKind::kNfoc;
  double pitch_deg = 0.0;  ///< initial x3
  double dt = 1e-3;        ///< RK4 step [s]
  double duration = 10.0;  ///< [s]
};

struct ControllabilityFigureSpec {
  /// Voltage limit lambda of the augmented model (Eq. 17); the 5-state model (Eq. 3) when absent.
  std::optional<double> saturation_V;
  RobotSpec robot = Ev3Spec();
  TwrSdc sdc;          ///< the factorisation mapped, and the run's NFOC design
  TwrWeights weights;  ///< of the controller of the run
  /// Axes (GridAxis::Fixed for a cross-section; x6 only with saturation_V), the relative rank
  /// tolerance and the workers.
  ControllabilityMapSpec map;
  /// Rank rule the figure shows: MATLAB's rank() or rank_rel (map.analysis.relative_tolerance).
  bool matlab_rule = true;
  std::optional<ControllabilityRunSpec> run;
  /// Files are <output_base>_map.csv, _map.dat, _trajectory.csv, _trajectory.dat, the rank figure
  /// <output_base><rank_suffix>.{gp,png,svg} and, on a 2-D map with heat_maps, _scaled and _pbh.
  std::string output_base = "ctrb";
  std::string rank_suffix = "_rank";
  bool plot = true;       ///< false: the CSV files only
  bool heat_maps = true;  ///< also the equilibrated-ratio and PBH heat maps (2-D maps only)
  /// Appended to the figure's title (e.g. "Figure 2: "); the model and section follow it.
  std::string title_prefix;
  int width = 900, height = 700;  ///< figure size [px]
};

/// Where one rank rule finds the Kalman matrix deficient.
struct ControllabilityRuleStats {
  std::size_t deficient = 0;
  std::size_t points = 0;
  /// Bounding box of the deficient points: x3 [deg], x4 [deg/s], x6.
  std::array<double, 3> lo{HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi{-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
  double full_fraction() const {
    return points ? 1.0 - static_cast<double>(deficient) / static_cast<double>(points) : 0.0;
  }
};

/// Along x6 on each (x3, x4) row, going out from 0 on one side: the first grid value at which
/// the MATLAB rank drops, nearest to 0 over all rows, the last full-rank value before it, and the
/// row it is on; and the farthest such first drop (by then every row is deficient).
struct X6Edge {
  std::optional<double> nearest_deficient, last_full, farthest_deficient;
  double at_x3 = 0.0, at_x4 = 0.0;
};

/// The edges of X6Edge on both sides of 0 ([0]: x6 < 0, [1]: x6 > 0); empty without x6.
std::array<X6Edge, 2> X6MatlabEdges(const ControllabilityMap& map);

struct ControllabilityFigureResult {
  std::string model_name;  ///< "Eq. (3), 5 states" / "augmented Eq. (17), 8.3 V, 6 states"
  ControllabilityMap map;
  ControllabilityRuleStats matlab, relative, scaled;  ///< scaled: MATLAB's rule, equilibrated
  double scaled_min = HUGE_VAL, scaled_max = 0.0, pbh_min = HUGE_VAL, pbh_max = 0.0;
  std::optional<ControllabilityPoint> scaled_argmin;
  /// The full-rank point closest to MATLAB's tolerance: sigma_min / tol there (> 1).
  double matlab_margin = HUGE_VAL;
  std::optional<ControllabilityPoint> margin_argmin;
  std::array<X6Edge, 2> x6_edges;  ///< [0]: x6 < 0, [1]: x6 > 0; empty without x6

  /// Set when a run was asked for and its controller could not be designed: then nothing after
  /// the map CSV is written and the fields below are empty.
  std::optional<std::string> design_error;
  std::optional<TwrRunResult> run;
  std::optional<TrajectoryControllability> trajectory;
  std::size_t trajectory_deficient = 0;  ///< samples deficient under the figure's rule
  std::size_t trajectory_outside = 0;    ///< samples outside the free axes' ranges
  std::optional<double> trajectory_first_deficient_t;
  double trajectory_scaled_min = HUGE_VAL, trajectory_pbh_min = HUGE_VAL;

  std::string map_csv, trajectory_csv;     ///< paths written (trajectory_csv empty without a run)
  std::vector<std::string> figures;        ///< figure paths written (png, svg)
  std::vector<std::string> figure_errors;  ///< gnuplot failures, one line each
};

/// Computes, writes and draws. The directory of output_base must exist.
/// @throws InputError for an invalid spec (fields of ControllabilityMapSpec / GridAxis as
/// ComputeControllabilityMap names them; "dt", "duration" for the run) or an unwritable file.
ControllabilityFigureResult MakeControllabilityFigure(const ControllabilityFigureSpec& spec);

/// Returns `nfoc ctrb --json`'s object for @p r, made by MakeControllabilityFigure(@p spec): model,
/// states, saturation_V, grid sizes, figure_rule, relative_tolerance, sdc; per rank rule
/// (matlab, relative, scaled_matlab) deficient_points and, when there are any, their bounding
/// box; sigma_ratio_scaled and pbh_margin ranges with where they are least; the full-rank point
/// closest to MATLAB's tolerance; with x6 the edges along it; with a run, the trajectory's
/// figures; files (the CSV files, then the figures) and figure_errors when gnuplot failed.
/// Not for a result with design_error (it has no run to describe).
nlohmann::json ControllabilityFigureJson(const ControllabilityFigureSpec& spec,
                                         const ControllabilityFigureResult& r);

/// Returns `nfoc ctrb`'s text for the same: the grid, a line per rank rule, the ranges of the
/// scale-aware measures, the closest full-rank point, the x6 edges, the run, and the files
/// written, each line ending in '\n'.
std::string ControllabilityFigureReport(const ControllabilityFigureSpec& spec,
                                        const ControllabilityFigureResult& r);

}  // namespace nfoc
