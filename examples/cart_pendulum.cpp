// An inverted pendulum on a cart, pushed by a force limited to +-30 N: a plant of our own as an
// nfoc::SdcPlant, the limit embedded by nfoc's saturation augmentation, balanced by NFOC from a
// large angle, then a small basin of attraction over initial angles and rates.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include <nfoc/control/nfoc_controller.hpp>
#include <nfoc/experiments/grid_map.hpp>
#include <nfoc/model/saturation.hpp>
#include <nfoc/sim/simulate.hpp>

#include "cart_pendulum.hpp"

int main() {
  // Holding the pole still at 60 deg takes (M + m) g tan(60 deg) = 22 N.
  const double deg = std::numbers::pi / 180.0, force_limit = 30.0;  // N
  CartPendulum cart;
  // State 5 is the saturation's argument s, the force is phi(s); NFOC drives w = s'.
  nfoc::SaturationAugmentedPlant plant(cart, force_limit, Eigen::VectorXd::Ones(1));
  const Eigen::MatrixXd Q = Eigen::Vector<double, 5>(1, 1, 10, 1, 0).asDiagonal();
  const Eigen::MatrixXd R = Eigen::MatrixXd::Constant(1, 1, 1e-3);  // on w
  // Q's last entry is set at each update to 2 phi(s)^2 R_F, R_F = 0.01 / N^2 the force's weight.
  const nfoc::WeightSchedule schedule =
      nfoc::AugmentedWeightSchedule(plant.saturation(), 0.01, nfoc::QcReading::kPrinted);
  nfoc::NfocController nfoc(plant, Q, R, {}, schedule);
  nfoc::SimulationOptions sim;
  sim.duration = 10.0;
  sim.divergence_bounds = {{2, 90 * deg, "|theta| > 90 deg (fallen)"}};
  auto stabilised = [&](double theta0, double rate0, double* peak_force) {
    const Eigen::Vector<double, 5> x0(0.0, 0.0, theta0 * deg, rate0 * deg, 0.0);
    const nfoc::SimulationResult r = nfoc::Simulate(plant, nfoc, x0, sim);
    const Eigen::VectorXd x = r.trajectory.x.rightCols(1);
    if (peak_force) *peak_force = r.trajectory.v.cwiseAbs().maxCoeff();
    return r.status == nfoc::RunStatus::kCompleted && std::abs(x(2)) < 1 * deg &&
           std::abs(x(3)) < 5 * deg && std::abs(x(0)) < 0.1;
  };
  double peak = 0.0;
  const bool large = stabilised(60.0, 0.0, &peak);
  std::printf("from 60 deg: %s, peak |F| = %.2f N (limit %.0f N)\n",
              large ? "stabilised" : "NOT stabilised", peak, force_limit);
  // The basin through nfoc's grid sweep, on one thread: there is one controller (give each
  // worker its own to use every core).
  nfoc::ParallelOptions one_thread;
  one_thread.threads = 1;
  const nfoc::GridMap<char> basin = nfoc::MapGrid<char>(
      nfoc::GridAxis::Linear(-75.0, 75.0, 7), nfoc::GridAxis::Linear(-200.0, 200.0, 5),
      [&](double theta0, double rate0, unsigned) -> char {
        return stabilised(theta0, rate0, nullptr);
      },
      one_thread);
  const auto stable = std::count(basin.cells.begin(), basin.cells.end(), 1);
  std::printf("basin: %d of %d initial (angle, rate) stabilised\n", static_cast<int>(stable),
              static_cast<int>(basin.cells.size()));
  return large ? 0 : 1;
}
