// A fixed number of NFOC gain updates along a stored run, for instruction counting under callgrind
// (scripts/count-instructions.sh). Google Benchmark picks its own iteration counts, and this
// machine's VM exposes no hardware counters, so changes to the warm path are compared by
// instructions per update: deterministic where the shared machine's timings are not.
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/model/saturation.hpp"
#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/model.hpp"
#include "nfoc/twr/run.hpp"
#include "nfoc/twr/scenario.hpp"

namespace {

using nfoc::NfocController;

std::vector<Eigen::VectorXd> Samples(const nfoc::TwrRunResult& r) {
  std::vector<Eigen::VectorXd> xs;
  for (Eigen::Index k = 0; k < r.sim.trajectory.x.cols(); ++k)
    xs.push_back(r.sim.trajectory.x.col(k));
  return xs;
}

// The counted region (callgrind --toggle-collect='CountedUpdates*'): @p n updates at the next
// states of @p xs, wrapping round at the end.
__attribute__((noinline)) double CountedUpdates(NfocController& c,
                                                const std::vector<Eigen::VectorXd>& xs, long n) {
  Eigen::VectorXd u(c.input_dim());
  double sum = 0.0;
  std::size_t k = 0;
  for (long i = 0; i < n; ++i) {
    if (!c.Compute(xs[k], u)) return -1.0;
    sum += u(0);
    if (++k == xs.size()) k = 0;
  }
  return sum;
}

void Report(const char* what, NfocController& c, const std::vector<Eigen::VectorXd>& xs, long n) {
  CountedUpdates(c, xs, 200);  // the first (reference) solve and the predictor's history
  const long solves0 = c.stats().warm_solves, fallbacks0 = c.stats().warm_fallbacks;
  const long steps0 = c.stats().warm_steps, inversions0 = c.stats().warm_factorisations;
  const double sum = CountedUpdates(c, xs, n);
  std::printf(
      "%s: %ld updates, sum of u1 %.9g, warm %ld, fallbacks %ld, steps %ld, inversions %ld\n", what,
      n, sum, c.stats().warm_solves - solves0, c.stats().warm_fallbacks - fallbacks0,
      c.stats().warm_steps - steps0, c.stats().warm_factorisations - inversions0);
}

}  // namespace

int main(int argc, char** argv) {
  const std::string which = argc > 1 ? argv[1] : "";
  const long n = argc > 2 ? std::atol(argv[2]) : 20000;
  if ((which != "5-1ms" && which != "5-0.1ms" && which != "6-48V") || n < 0) {
    std::fprintf(stderr, "usage: update_instructions 5-1ms|5-0.1ms|6-48V [updates >= 0]\n");
    return 2;
  }
  using namespace nfoc;
  const TwrModel model(Ev3Spec().Resolve());
  if (which != "6-48V") {
    // The states of a reference 10 s NFOC run from 60 deg (2 s at 0.1 ms, to keep callgrind
    // quick), as BM_NfocUpdate5AlongRun uses.
    ControllerDesign d = DesignTwrController(ControllerKind::kNfoc, model, TwrWeights{});
    dynamic_cast<NfocController&>(*d.controller).set_warm_start(WarmStartOptions{.enabled = false});
    TwrRunOptions o;
    o.pitch_deg = 60.0;
    o.sim.dt = which == "5-1ms" ? 1e-3 : 1e-4;
    if (which == "5-0.1ms") o.sim.duration = 2.0;
    const std::vector<Eigen::VectorXd> xs = Samples(RunTwr(model, *d.controller, o));
    NfocController c(model, TwrWeights{}.Q.asDiagonal(), TwrWeights{}.R.asDiagonal());
    Report(which.c_str(), c, xs, n);
  } else {
    // The 48 V saturation-augmented run from 20 deg at 1 ms, as BM_NfocUpdate6SaturatedAlongRun.
    TwrScenario s;
    s.saturation_V = kMaxonEc60Volts;
    CareSummary why;
    auto reference = TwrExperiment::Build(s, &why);
    dynamic_cast<NfocController&>(reference->controller())
        .set_warm_start(WarmStartOptions{.enabled = false});
    TwrRunOptions o;
    o.pitch_deg = 20.0;
    o.sim.dt = 1e-3;
    const std::vector<Eigen::VectorXd> xs = Samples(reference->Run(o));
    auto e = TwrExperiment::Build(s, &why);
    Report(which.c_str(), dynamic_cast<NfocController&>(e->controller()), xs, n);
  }
  return 0;
}
