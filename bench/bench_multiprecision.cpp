// One multiprecision NFOC update of the saturation-augmented robot (Eq. 16-17, 48 V, Q_c printed)
// at x6 = 10^k, at the least working precision (a multiple of 64 bits) that certifies it: the
// CARE warm-started from the solution at a state one step earlier along the windup (x6 smaller
// by a factor 1.1), as NfocController does it, plus the gain applied in that precision.
// The 60 deg run's state at 0.06 s stands in for the plant states.
#include <cmath>
#include <stdexcept>

#include <benchmark/benchmark.h>
#include <Eigen/Core>

#include "nfoc/model/saturation.hpp"
#include "nfoc/riccati/care_multiprecision.hpp"
#include "nfoc/twr/fall_certificate.hpp"
#include "nfoc/twr/model.hpp"
#include "nfoc/twr/parameters.hpp"

namespace {

struct Problem {
  Eigen::MatrixXd A{6, 6}, B{6, 1}, Q = Eigen::MatrixXd::Zero(6, 6), R{1, 1};
};

Problem At(const nfoc::SaturationAugmentedPlant& plant, double x6) {
  Problem p;
  Eigen::VectorXd x(6);
  x << 0.4, 40.0, 0.52, -8.0, 0.02, x6;
  plant.Factorise(x, p.A, p.B);
  p.Q.diagonal() << 20, 1, 1, 1, 5,
      nfoc::AugmentedQ66(plant.saturation(), x6, 10.0, nfoc::QcReading::kPrinted);
  p.R(0, 0) = 1e-3;
  return p;
}

// arg: log10 x6.
void BM_MultiprecisionUpdate(benchmark::State& state) {
  const double x6 = std::pow(10.0, static_cast<double>(state.range(0)));
  const nfoc::TwrModel model(nfoc::Ev3Spec().Resolve());
  const nfoc::SaturationAugmentedPlant plant(model, 48.0, Eigen::Vector2d(1.0, 1.0));
  const Problem before = At(plant, x6 / 1.1), now = At(plant, x6);
  nfoc::MultiprecisionCareSolver mp(6, 1);
  nfoc::MultiprecisionCareOptions o;
  for (o.bits = 64;; o.bits += 64) {  // the least precision that certifies both, found once
    mp.Reset();
    if (mp.Solve(before.A, before.B, before.Q, before.R, o).IsUsable() &&
        mp.Solve(now.A, now.B, now.Q, now.R, o).IsUsable())
      break;
    if (o.bits >= nfoc::MultiprecisionCareOptions::kMaxBits)
      throw std::runtime_error("no precision certifies the benchmark's problem");
  }
  Eigen::VectorXd x(6), u(1);
  x << 0.4, 40.0, 0.52, -8.0, 0.02, x6;
  long steps = 0;
  for (auto _ : state) {
    state.PauseTiming();
    mp.Reset();
    mp.Solve(before.A, before.B, before.Q, before.R, o);  // the warm start, untimed
    state.ResumeTiming();
    const nfoc::MultiprecisionCareSummary& s = mp.Solve(now.A, now.B, now.Q, now.R, o);
    mp.ApplyGain(x, u);
    steps += s.newton_steps;
    benchmark::DoNotOptimize(u.data());
  }
  state.counters["bits"] = o.bits;
  state.counters["newton_steps"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_MultiprecisionUpdate)->Arg(6)->Arg(20)->Arg(70)->Unit(benchmark::kMicrosecond);

// arg: the working precision [bits]. The x6 = 1e70 update at more precision than it needs: how
// an update's cost grows with the precision, which a run past double's range keeps raising
// (BENCHMARKS.md section 4).
void BM_MultiprecisionUpdateAtBits(benchmark::State& state) {
  const nfoc::TwrModel model(nfoc::Ev3Spec().Resolve());
  const nfoc::SaturationAugmentedPlant plant(model, 48.0, Eigen::Vector2d(1.0, 1.0));
  const Problem before = At(plant, 1e70 / 1.1), now = At(plant, 1e70);
  nfoc::MultiprecisionCareSolver mp(6, 1);
  nfoc::MultiprecisionCareOptions o;
  o.bits = static_cast<int>(state.range(0));
  Eigen::VectorXd x(6), u(1);
  x << 0.4, 40.0, 0.52, -8.0, 0.02, 1e70;
  long steps = 0;
  for (auto _ : state) {
    state.PauseTiming();
    mp.Reset();
    if (!mp.Solve(before.A, before.B, before.Q, before.R, o).IsUsable())
      throw std::runtime_error("the warm start did not certify");
    state.ResumeTiming();
    const nfoc::MultiprecisionCareSummary& s = mp.Solve(now.A, now.B, now.Q, now.R, o);
    if (!s.IsUsable()) throw std::runtime_error("the update did not certify");
    mp.ApplyGain(x, u);
    steps += s.newton_steps;
    benchmark::DoNotOptimize(u.data());
  }
  state.counters["newton_steps"] =
      benchmark::Counter(static_cast<double>(steps), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_MultiprecisionUpdateAtBits)
    ->Arg(512)
    ->Arg(1024)
    ->Arg(2048)
    ->Arg(4096)
    ->Arg(8192)
    ->Arg(16384)
    ->Unit(benchmark::kMillisecond);

// The fall certificate a stopped run gets (twr/fall_certificate.hpp). arg 0: from where the
// 16384-bit cap stopped the 70.2 deg run (proved by the enclosure); arg 1: from 10 deg at rest
// (a constant voltage holds the robot: rejected before any enclosure).
void BM_CertifyFall(benchmark::State& state) {
  const nfoc::TwrModel model(nfoc::Ev3Spec().Resolve());
  const Eigen::Vector3d z0 =
      state.range(0) == 0
          ? Eigen::Vector3d(31.19751588508279, -2.135521546013573, -12.835478705385766)
          : Eigen::Vector3d(0.0, 0.17453292519943295, 0.0);
  int steps = 0;
  for (auto _ : state) {
    const nfoc::FallCertificate c =
        nfoc::CertifyFall(model, 48.0, z0, nfoc::FallCertificateOptions{});
    if (c.falls != (state.range(0) == 0)) throw std::runtime_error("unexpected certificate");
    steps = c.steps;
    benchmark::DoNotOptimize(c.by_s);
  }
  state.counters["enclosure_steps"] = steps;
}
BENCHMARK(BM_CertifyFall)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
