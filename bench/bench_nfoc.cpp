// The control loop's cost: one NFOC gain update (freeze A(x), B(x), solve the CARE, form K) for
// the 5-state robot and the 6-state saturated one, and whole 10 s closed-loop runs. The first
// benchmarks pin the reference path (warm start off) so they measure what BENCHMARKS.md's first
// section measured; the warm-started ones compare both paths in one run.
#include <cmath>
#include <vector>

#include <benchmark/benchmark.h>

#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/model/saturation.hpp"
#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/model.hpp"
#include "nfoc/twr/run.hpp"
#include "nfoc/twr/scenario.hpp"

namespace nfoc {
namespace {

void BM_NfocUpdate5(benchmark::State& state) {
  const TwrModel model(Ev3Spec().Resolve());
  NfocController c(model, TwrWeights{}.Q.asDiagonal(), TwrWeights{}.R.asDiagonal());
  c.set_warm_start(WarmStartOptions{.enabled = false});  // one fixed state: the reference solve
  Eigen::VectorXd x(5), u(2);
  x << 0.1, 0.2, static_cast<double>(state.range(0)) * kDegToRad, 1.0, 0.0;
  for (auto _ : state) {
    c.Compute(x, u);
    benchmark::DoNotOptimize(u.data());
  }
}
BENCHMARK(BM_NfocUpdate5)->Arg(0)->Arg(60)->Unit(benchmark::kMicrosecond);

void BM_NfocUpdate6Saturated(benchmark::State& state) {
  TwrScenario s;
  s.saturation_V = 48.0;
  CareSummary why;
  auto e = TwrExperiment::Build(s, &why);
  if (auto* c = dynamic_cast<NfocController*>(&e->controller()))
    c->set_warm_start(WarmStartOptions{.enabled = false});
  Eigen::VectorXd x(6), u(1);
  x << 0.1, 0.2, 60 * kDegToRad, 1.0, 0.0, static_cast<double>(state.range(0));
  for (auto _ : state) {
    e->controller().Compute(x, u);
    benchmark::DoNotOptimize(u.data());
  }
}
BENCHMARK(BM_NfocUpdate6Saturated)->Arg(10)->Arg(1000)->Unit(benchmark::kMicrosecond);

void BM_Run10s(benchmark::State& state) {
  const auto kind = state.range(0) ? ControllerKind::kNfoc : ControllerKind::kLoc;
  const TwrModel model(Ev3Spec().Resolve());
  ControllerDesign d = DesignTwrController(kind, model, TwrWeights{});
  if (auto* c = dynamic_cast<NfocController*>(d.controller.get()))
    c->set_warm_start(WarmStartOptions{.enabled = false});
  TwrRunOptions o;
  o.pitch_deg = 60.0;
  o.sim.dt = 1e-3;
  for (auto _ : state) {
    const TwrRunResult r = RunTwr(model, *d.controller, o);
    benchmark::DoNotOptimize(r.stable);
  }
  state.SetLabel(kind == ControllerKind::kNfoc ? "nfoc 60 deg dt 1 ms" : "loc 60 deg dt 1 ms");
}
BENCHMARK(BM_Run10s)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// --- Warm-started Newton-Kleinman path vs the reference path ---------------------------------

void SetWarm(Controller& c, bool on) {
  dynamic_cast<NfocController&>(c).set_warm_start(WarmStartOptions{.enabled = on});
}

// The run's state samples, in order.
std::vector<Eigen::VectorXd> Samples(const TwrRunResult& r) {
  std::vector<Eigen::VectorXd> xs;
  for (Eigen::Index k = 0; k < r.sim.trajectory.x.cols(); ++k)
    xs.push_back(r.sim.trajectory.x.col(k));
  return xs;
}

// The states of a reference 10 s NFOC run from 60 deg at dt = 10^-dt_exp s, in order, so each
// update's warm start is the previous sample's P, as in the control loop.
const std::vector<Eigen::VectorXd>& RunStates(int dt_exp) {
  static std::vector<Eigen::VectorXd> by_exp[5];
  std::vector<Eigen::VectorXd>& xs = by_exp[dt_exp];
  if (xs.empty()) {
    const TwrModel model(Ev3Spec().Resolve());
    ControllerDesign d = DesignTwrController(ControllerKind::kNfoc, model, TwrWeights{});
    SetWarm(*d.controller, false);
    TwrRunOptions o;
    o.pitch_deg = 60.0;
    o.sim.dt = std::pow(10.0, -dt_exp);
    xs = Samples(RunTwr(model, *d.controller, o));
  }
  return xs;
}

void ReportFallbacks(benchmark::State& state, const NfocController& c) {
  const double tried = static_cast<double>(c.stats().warm_solves + c.stats().warm_fallbacks);
  state.counters["fallback_rate"] = tried > 0 ? c.stats().warm_fallbacks / tried : 0.0;
  state.counters["steps_per_update"] = tried > 0 ? c.stats().warm_steps / tried : 0.0;
  state.counters["factorisations_per_update"] =
      tried > 0 ? c.stats().warm_factorisations / tried : 0.0;
}

// One iteration is one update at the next of @p xs (wrapping round at the end).
void UpdateAlong(benchmark::State& state, NfocController& c, const std::vector<Eigen::VectorXd>& xs,
                 bool warm) {
  Eigen::VectorXd u(c.input_dim());
  std::size_t k = 0;
  for (auto _ : state) {
    c.Compute(xs[k], u);
    benchmark::DoNotOptimize(u.data());
    if (++k == xs.size()) k = 0;
  }
  ReportFallbacks(state, c);
  state.SetLabel(warm ? "warm" : "reference");
}

// The method's floor: the warm path updating at one fixed state, the same every time, so the
// prediction is exact, the operator never goes stale and no correction step is taken. What is
// left is the least an update can cost with this method (A(x), B(x), one residual, one operator
// product, the certificate, K), to set against the reference path at the same state
// (BM_NfocUpdate5/60, BM_NfocUpdate6Saturated/10) in the same run.
void BM_NfocUpdate5Stationary(benchmark::State& state) {
  const TwrModel model(Ev3Spec().Resolve());
  NfocController c(model, TwrWeights{}.Q.asDiagonal(), TwrWeights{}.R.asDiagonal());
  c.set_warm_start(WarmStartOptions{.enabled = true});
  const std::vector<Eigen::VectorXd> xs{
      (Eigen::VectorXd(5) << 0.1, 0.2, 60 * kDegToRad, 1.0, 0.0).finished()};
  UpdateAlong(state, c, xs, true);
}
BENCHMARK(BM_NfocUpdate5Stationary)->Unit(benchmark::kMicrosecond);

void BM_NfocUpdate6SaturatedStationary(benchmark::State& state) {
  TwrScenario s;
  s.saturation_V = 48.0;
  CareSummary why;
  auto e = TwrExperiment::Build(s, &why);
  auto& c = dynamic_cast<NfocController&>(e->controller());
  c.set_warm_start(WarmStartOptions{.enabled = true});
  const std::vector<Eigen::VectorXd> xs{
      (Eigen::VectorXd(6) << 0.1, 0.2, 60 * kDegToRad, 1.0, 0.0, 10.0).finished()};
  UpdateAlong(state, c, xs, true);
}
BENCHMARK(BM_NfocUpdate6SaturatedStationary)->Unit(benchmark::kMicrosecond);

// Args: dt = 10^-dt_exp s, warm start on (1) or reference (0). One iteration is one update at the
// next state along the run (wrapping round at the end: one far jump per run, a fallback).
void BM_NfocUpdate5AlongRun(benchmark::State& state) {
  const bool warm = state.range(1) != 0;
  const auto& xs = RunStates(static_cast<int>(state.range(0)));
  const TwrModel model(Ev3Spec().Resolve());
  NfocController c(model, TwrWeights{}.Q.asDiagonal(), TwrWeights{}.R.asDiagonal());
  c.set_warm_start(WarmStartOptions{.enabled = warm});
  UpdateAlong(state, c, xs, warm);
}
BENCHMARK(BM_NfocUpdate5AlongRun)
    ->ArgNames({"dt_exp", "warm"})
    ->Args({3, 0})
    ->Args({3, 1})
    ->Args({4, 0})
    ->Args({4, 1})
    ->Unit(benchmark::kMicrosecond);

// The 6-state saturation-augmented model at 48 V (Section 4.3): the states of a reference 10 s
// run from 20 deg at dt = 1 ms, in order. Arg: warm start on (1) or reference (0).
void BM_NfocUpdate6SaturatedAlongRun(benchmark::State& state) {
  const bool warm = state.range(0) != 0;
  TwrScenario s;
  s.saturation_V = kMaxonEc60Volts;
  CareSummary why;
  static const std::vector<Eigen::VectorXd> xs = [&] {
    auto e = TwrExperiment::Build(s, &why);
    SetWarm(e->controller(), false);
    TwrRunOptions o;
    o.pitch_deg = 20.0;
    o.sim.dt = 1e-3;
    return Samples(e->Run(o));
  }();
  auto e = TwrExperiment::Build(s, &why);
  auto& c = dynamic_cast<NfocController&>(e->controller());
  c.set_warm_start(WarmStartOptions{.enabled = warm});
  UpdateAlong(state, c, xs, warm);
}
BENCHMARK(BM_NfocUpdate6SaturatedAlongRun)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

// Args: dt = 10^-exponent s, warm start on (1) or off (0). 10 s from 60 deg.
void BM_Run10sNfoc(benchmark::State& state) {
  const double dt = state.range(0) == 3 ? 1e-3 : 1e-4;
  const bool warm = state.range(1) != 0;
  const TwrModel model(Ev3Spec().Resolve());
  TwrRunOptions o;
  o.pitch_deg = 60.0;
  o.sim.dt = dt;
  long warm_solves = 0, fallbacks = 0;
  for (auto _ : state) {
    state.PauseTiming();  // a fresh controller per run, so every run starts from the x = 0 design
    ControllerDesign d = DesignTwrController(ControllerKind::kNfoc, model, TwrWeights{});
    SetWarm(*d.controller, warm);
    state.ResumeTiming();
    const TwrRunResult r = RunTwr(model, *d.controller, o);
    benchmark::DoNotOptimize(r.stable);
    const auto& c = dynamic_cast<const NfocController&>(*d.controller);
    warm_solves += c.stats().warm_solves;
    fallbacks += c.stats().warm_fallbacks;
  }
  const double tried = static_cast<double>(warm_solves + fallbacks);
  state.counters["fallback_rate"] = tried > 0 ? fallbacks / tried : 0.0;
  state.SetLabel(warm ? "warm" : "reference");
}
BENCHMARK(BM_Run10sNfoc)
    ->ArgNames({"dt_exp", "warm"})
    ->Args({3, 0})
    ->Args({3, 1})
    ->Args({4, 0})
    ->Args({4, 1})
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace nfoc
