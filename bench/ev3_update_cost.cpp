// The brick's per-sample computation (nfoc::ev3::BalanceStep: gyro estimator, controller,
// heading hold, duty cycles; no file access) for counting instructions under qemu-arm, where
// the EV3's soft-float library calls are instructions like any other (BENCHMARKS.md, "On the
// EV3"). The readings are those of a simulated balance from 10 deg at the 4 ms period (gyro in
// whole deg/s, encoders in whole counts), replayed in order.
//   ev3_update_cost nfoc|table|loc N    N samples after the set-up; count N and 0, take the
//                                       difference
// table: NFOC through the gain table (nfoc-ev3's default), here 5 x 5 nodes over the default
// ranges so that its set-up is short to trace; a sample's cost does not depend on the size.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>
#include <vector>

#include "nfoc/ev3/gain_table.hpp"
#include "nfoc/ev3/runtime.hpp"
#include "nfoc/twr/run.hpp"
#include "nfoc/twr/scenario.hpp"

namespace {

struct Reading {
  double gyro, wheel;
};

// Out of line, so that a trace can be cut at its calls.
__attribute__((noinline)) double CountedSamples(nfoc::ev3::BalanceStep& step,
                                                const std::vector<Reading>& r, long n) {
  double sum = 0.0;
  for (long k = 0; k < n; ++k) {
    const Reading& q = r[static_cast<std::size_t>(k) % r.size()];
    if (!step.Update(q.gyro, q.wheel, q.wheel, 8.3)) return -1.0;
    sum += step.duty_left;
  }
  return sum;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string which = argc > 1 ? argv[1] : "";
  const long n = argc > 2 ? std::atol(argv[2]) : 500;
  if ((which != "nfoc" && which != "table" && which != "loc") || n < 0) {
    std::fprintf(stderr, "usage: ev3_update_cost nfoc|table|loc [samples >= 0]\n");
    return 2;
  }
  nfoc::TwrScenario scenario;
  scenario.controller = which == "loc" ? nfoc::ControllerKind::kLoc : nfoc::ControllerKind::kNfoc;
  scenario.control_period = 0.004;
  nfoc::CareSummary why;
  auto e = nfoc::TwrExperiment::Build(scenario, &why);
  if (!e) {
    std::fprintf(stderr, "design failed: %s\n", why.BriefReport().c_str());
    return 1;
  }
  nfoc::TwrRunOptions run;
  run.pitch_deg = 10.0;
  run.sim.dt = 1e-3;
  run.sim.control_period = 0.004;
  run.sim.duration = 2.0;
  run.sim.record = nfoc::Record::kTrajectory;
  const nfoc::TwrRunResult r = e->Run(run);
  const double deg = 0.017453292519943295, count = 2 * std::numbers::pi / 360;
  std::vector<Reading> readings;
  for (Eigen::Index k = 0; k < r.sim.trajectory.x.cols(); k += 4) {
    const auto x = r.sim.trajectory.x.col(k);
    readings.push_back({std::round(x(3) / deg) * deg, std::floor((x(0) - x(2)) / count) * count});
  }
  nfoc::ev3::RuntimeOptions o;
  o.initial_pitch_rad = 10.0 * deg;
  nfoc::Controller* controller = &e->controller();
  std::unique_ptr<nfoc::ev3::GainTableController> table;
  if (which == "table") {
    nfoc::ev3::GainTableOptions t;
    t.pitch_nodes = t.rate_nodes = 5;
    std::string w;
    table = nfoc::ev3::GainTableController::Build(e->controller(), t, &w);
    if (!table) return 1;
    controller = table.get();
  }
  nfoc::ev3::BalanceStep step(*controller, o);
  for (int k = 0; k < 10; ++k) step.Calibrate(0.0);
  step.Start();
  const double sum = CountedSamples(step, readings, n);
  std::printf("%s: %ld samples, sum of left duty %.9g\n", which.c_str(), n, sum);
  return sum == -1.0 ? 1 : 0;
}
