// The core's sweep machinery on plants that are not the robot: a grid map (basin) with a
// closed-form answer, and Monte Carlo success counting with its early stop.
#include <algorithm>
#include <cmath>

#include <gtest/gtest.h>

#include "nfoc/error.hpp"
#include "nfoc/experiments/grid_map.hpp"
#include "nfoc/experiments/success_rate.hpp"

namespace nfoc {
namespace {

// x' = a x + b sat(u), u = -k x, |u| <= 1: the saturated input beats the instability exactly
// while b > a |x|, so the basin is |x0| < b / a (Hu and Lin's null-controllable set, which
// high-gain saturated feedback attains). Integrated by RK4 here: the plant is the caller's.
bool ScalarStabilised(double x0) {
  const double a = 2.0, b = 3.0, k = 50.0, dt = 1e-3;
  const auto f = [&](double x) { return a * x + b * std::clamp(-k * x, -1.0, 1.0); };
  double x = x0;
  for (int i = 0; i < 10000 && std::abs(x) < 1e3; ++i) {
    const double k1 = f(x), k2 = f(x + 0.5 * dt * k1), k3 = f(x + 0.5 * dt * k2),
                 k4 = f(x + dt * k3);
    x += dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  return std::abs(x) < 1e-3;
}

TEST(MapGrid, FindsTheClosedFormBasinInIndexOrder) {
  // 40 points over [-3, 3]: none on the boundary +-1.5, where the flow is at rest.
  const GridAxis x0 = GridAxis::Linear(-3.0, 3.0, 40), other = GridAxis::Linear(0.0, 1.0, 3);
  auto run = [](double first, double second, unsigned) -> char {
    return ScalarStabilised(first) && second >= 0.0;
  };
  ParallelOptions one, three;
  one.threads = 1;
  three.threads = 3;
  const GridMap<char> m1 = MapGrid<char>(x0, other, run, one);
  const GridMap<char> m3 = MapGrid<char>(x0, other, run, three);
  ASSERT_EQ(m1.cells.size(), 120u);
  EXPECT_EQ(m1.cells, m3.cells);  // the thread count changes nothing
  for (std::size_t c = 0; c < m1.cells.size(); ++c) {
    EXPECT_EQ(m1.First(c), m1.first_values[c % 40]);
    EXPECT_EQ(m1.cells[c] != 0, std::abs(m1.First(c)) < 1.5) << "x0 = " << m1.First(c);
  }
  EXPECT_EQ(m1.Index(5, 2), 85u);
  EXPECT_EQ(m1.Second(85), 1.0);
}

TEST(MapGrid, RunsOnlyTheCellsListedAndRefusesOthers) {
  const GridAxis a = GridAxis::Linear(0.0, 1.0, 4), b = GridAxis::Linear(0.0, 1.0, 2);
  int calls = 0;
  auto count = [&](double, double, unsigned) -> int { return ++calls; };
  ParallelOptions one;
  one.threads = 1;
  const GridMap<int> m = MapGrid<int>(a, b, count, one, {1, 6});
  EXPECT_EQ(calls, 2);
  EXPECT_EQ(std::count(m.cells.begin(), m.cells.end(), 0), 6);
  EXPECT_NE(m.cells[1], 0);
  EXPECT_NE(m.cells[6], 0);
  try {
    MapGrid<int>(a, b, count, one, {8});
    ADD_FAILURE() << "a cell outside the grid was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "cells");
  }
  EXPECT_THROW(MapGrid<int>(GridAxis::Linear(1.0, 0.0, 3), b, count), InputError);
}

TEST(CountSuccesses, CountsEveryTrialOrStopsAtTheBatchThatFails) {
  auto trial = [](std::size_t run, unsigned) { return run % 4 != 0; };
  ParallelOptions one, three;
  one.threads = 1;
  three.threads = 3;
  const SuccessCount all = CountSuccesses(100, trial, three);
  EXPECT_EQ(all.evaluated, 100u);
  EXPECT_EQ(all.successes, 75u);
  EXPECT_FALSE(all.stopped_early);
  // 8 failures per batch of 32: past 10 allowed in the second batch, whatever the threads.
  for (const ParallelOptions& p : {one, three}) {
    const SuccessCount early = CountSuccesses(100, trial, p, 10, 32);
    EXPECT_EQ(early.evaluated, 64u);
    EXPECT_EQ(early.successes, 48u);
    EXPECT_TRUE(early.stopped_early);
  }
  // Failures exceeding the allowance only in the last batch: every trial ran.
  const SuccessCount last = CountSuccesses(40, trial, one, 9, 32);
  EXPECT_EQ(last.evaluated, 40u);
  EXPECT_FALSE(last.stopped_early);
  try {
    CountSuccesses(10, trial, one, 0, 0);
    ADD_FAILURE() << "a zero batch was accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "batch");
  }
  // With the Wilson interval: 75 of 100 lies inside its own 95 % interval, which excludes 0.5.
  const Interval ci = WilsonInterval(all.successes, all.evaluated);
  EXPECT_LT(ci.lo, 0.75);
  EXPECT_GT(ci.hi, 0.75);
  EXPECT_GT(ci.lo, 0.5);
}

}  // namespace
}  // namespace nfoc
