#pragma once
// Controllability maps of the two-wheel robot (Figures 2, 15-18) and controllability along a
// simulated run (the red asterisks of Figures 5, 7, 9, 10).
//
// A(x), B(x) of Eq. (3) depend on x3 = psi and x4 = psi_dot only; the augmented model of Eq. (17)
// also on x6. A map therefore sweeps (x3, x4) for the 5-state model and (x3, x4, x6) for the
// 6-state one, every other state 0. Angles in degrees at this interface, x6 as is (the
// augmented state carries volts before saturation, so its scale is the paper's 1e15).
#include <cstddef>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "nfoc/analysis/controllability.hpp"
#include "nfoc/experiments/grid_axis.hpp"
#include "nfoc/experiments/parallel.hpp"
#include "nfoc/model/plant.hpp"

namespace nfoc {

/// The rank tests at one state.
struct ControllabilityPoint {
  double x3_deg = 0.0;
  double x4_deg_s = 0.0;
  double x6 = 0.0;  ///< 0 (and not written) for the 5-state model
  int rank_matlab = 0;
  int rank_rel = 0;
  int rank_scaled = 0;
  double sigma_ratio = 0.0;
  double matlab_tolerance_ratio = 0.0;
  double sigma_ratio_scaled = 0.0;
  double pbh_margin = 0.0;
};

/// Fills a point from an analysis.
ControllabilityPoint ToPoint(const ControllabilityResult& r, double x3_deg, double x4_deg_s,
                             double x6);

/// A new plant per worker thread: plants may keep scratch (SaturationAugmentedPlant does), so
/// each worker factorises with its own.
using PlantFactory = std::function<std::unique_ptr<SdcPlant>()>;

struct ControllabilityMapSpec {
  GridAxis x3_deg = GridAxis::Linear(-90.0, 90.0, 181);
  GridAxis x4_deg_s = GridAxis::Linear(-12000.0, 12000.0, 241);
  /// Required for the 6-state augmented plant (state index 5), absent for the 5-state one.
  std::optional<GridAxis> x6;
  ControllabilityOptions analysis;
  ParallelOptions parallel;
};

struct ControllabilityMap {
  Eigen::Index state_dim = 0;                ///< 5 or 6: full rank is rank == state_dim
  std::vector<double> x3_deg, x4_deg_s, x6;  ///< axis values; x6 empty for the 5-state model
  /// Row-major: x3 slowest, x6 fastest; see index().
  std::vector<ControllabilityPoint> points;

  bool has_x6() const { return !x6.empty(); }
  std::size_t index(std::size_t i3, std::size_t i4, std::size_t i6 = 0) const {
    return (i3 * x4_deg_s.size() + i4) * std::max<std::size_t>(1, x6.size()) + i6;
  }
};

/// Analyses every grid point on ParallelFor's workers. The result does not depend on the number
/// of threads (each point is computed by one call, stored by index).
/// @throws InputError for an invalid spec, a plant that is neither 5-state without x6 nor
/// 6-state with x6, or a non-finite A(x), B(x) at a grid point (naming the point).
ControllabilityMap ComputeControllabilityMap(const PlantFactory& make_plant,
                                             const ControllabilityMapSpec& spec);

/// The tests along a run: the red asterisks of Figures 5, 7, 9, 10.
struct TrajectoryControllability {
  bool has_x6 = false;
  Eigen::Index state_dim = 0;
  std::vector<double> t;  ///< sample time of each point
  std::vector<ControllabilityPoint> points;
  /// Samples left out: a non-finite state (a diverged run's last sample) or a non-finite A(x),
  /// B(x) there.
  std::size_t skipped = 0;
};

/// The tests at each column of @p x (states x samples, SI units, as TwrRunResult::sim.trajectory
/// holds them: x3 = x(2), x4 = x(3), x6 = x(5) when the plant has 6 states) at times @p t.
/// @throws InputError when x has another number of rows than the plant has states, t another
/// number of entries than x has columns, or the plant is not 5- or 6-state.
TrajectoryControllability ControllabilityAlongTrajectory(
    const SdcPlant& plant, const Eigen::VectorXd& t, const Eigen::MatrixXd& x,
    const ControllabilityOptions& options = {});

/// CSV, one row per grid point in index() order:
///   x3_deg,x4_deg_s[,x6],rank_matlab,rank_rel,sigma_ratio_scaled,pbh_margin
std::string ControllabilityMapCsv(const ControllabilityMap& map);

/// CSV, one row per point: t,x3_deg,x4_deg_s[,x6],rank_matlab,rank_rel,sigma_ratio_scaled,
/// pbh_margin.
std::string TrajectoryControllabilityCsv(const TrajectoryControllability& trajectory);

}  // namespace nfoc
