// The two-wheel robot of the paper driven from C++ rather than the command line: LOC and NFOC
// from the same 70 deg initial pitch, unsaturated, on the EV3 robot (what `nfoc simulate
// --controller loc|nfoc --pitch 70` runs).
#include <cstdio>
#include <memory>

#include <nfoc/twr/run.hpp>
#include <nfoc/twr/scenario.hpp>

int main() {
  for (nfoc::ControllerKind kind : {nfoc::ControllerKind::kLoc, nfoc::ControllerKind::kNfoc}) {
    nfoc::TwrScenario scenario;  // EV3 robot, the paper's weights, no voltage limit
    scenario.controller = kind;
    nfoc::CareSummary why;
    const std::unique_ptr<nfoc::TwrExperiment> experiment =
        nfoc::TwrExperiment::Build(scenario, &why);
    if (!experiment) {
      std::printf("%s: no design: %s\n", nfoc::ToString(kind), why.BriefReport().c_str());
      return 1;
    }
    nfoc::TwrRunOptions run;
    run.pitch_deg = 70.0;
    run.sim.dt = 1e-3;
    run.sim.duration = 10.0;
    run.sim.record = nfoc::Record::kSummary;  // metrics and verdict only, no trajectory
    const nfoc::TwrRunResult r = experiment->Run(run);
    std::printf("%s: %s (%s); peak %.1f V, peak pitch %.1f deg\n", nfoc::ToString(kind),
                r.stable ? "stable" : "unstable", r.verdict.c_str(), r.metrics.peak_voltage_V,
                r.metrics.peak_pitch_deg);
  }
  return 0;
}
