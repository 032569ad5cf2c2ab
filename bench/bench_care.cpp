// One CARE solve on the robot's 5-state model (Eq. 3, default weights Q = diag{20,1,1,1,5},
// R = 10 I), as the NFOC controller does it every step: one workspace and one summary reused, so
// what is timed is the solver, not allocation. Upright (x = 0) and leaning (x3 = 60 deg).
#include <numbers>

#include <benchmark/benchmark.h>
#include <Eigen/Core>

#include "nfoc/riccati/care.hpp"
#include "nfoc/twr/model.hpp"
#include "nfoc/twr/parameters.hpp"

namespace {

using nfoc::CareMethod;

// args: method (0 Schur, 1 SLICOT), x3 in degrees, refinement: 0 none, 1 the default (adaptive),
// 2 one forced Newton-Kleinman step (what the adaptive refinement costs when it triggers).
void BM_CareRobot(benchmark::State& state) {
  const auto method =
      state.range(0) == 0 ? CareMethod::kHamiltonianSchur : CareMethod::kSlicotSb02od;
  const double x3 = static_cast<double>(state.range(1)) * std::numbers::pi / 180.0;
  const nfoc::TwrModel model(nfoc::Ev3Spec().Resolve());
  Eigen::MatrixXd A(5, 5), B(5, 2);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(5);
  x(2) = x3;
  model.Factorise(x, A, B);
  const Eigen::MatrixXd Q = (Eigen::VectorXd(5) << 20, 1, 1, 1, 5).finished().asDiagonal();
  const Eigen::MatrixXd R = 10.0 * Eigen::MatrixXd::Identity(2, 2);
  nfoc::CareOptions options;
  options.method = method;
  if (state.range(2) != 1) options.max_adaptive_refinement_steps = 0;
  if (state.range(2) == 2) options.refinement_steps = 1;
  nfoc::CareWorkspace ws(5, 2);
  nfoc::CareSummary summary;
  for (auto _ : state) {
    nfoc::SolveCare(A, B, Q, R, options, ws, summary);
    benchmark::DoNotOptimize(ws.P.data());
    benchmark::ClobberMemory();
  }
  if (!summary.IsUsable()) state.SkipWithError(summary.BriefReport().c_str());
  state.counters["residual"] = summary.relative_residual;
  state.counters["refinement_steps"] = summary.refinement_steps_done;
}

BENCHMARK(BM_CareRobot)
    ->ArgNames({"method", "x3_deg", "refine"})
    ->Args({0, 0, 1})
    ->Args({0, 60, 1})
    ->Args({1, 0, 1})
    ->Args({1, 60, 1})
    ->Args({0, 0, 0})
    ->Args({0, 60, 0})
    ->Args({1, 0, 0})
    ->Args({1, 60, 0})
    ->Args({0, 0, 2})
    ->Args({0, 60, 2})
    ->Unit(benchmark::kMicrosecond);

}  // namespace
