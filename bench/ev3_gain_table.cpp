// The accuracy the EV3's gain table loses against a direct NFOC update (BENCHMARKS.md, "On the
// EV3"): the relative gain error ||K_table - K|| / ||K|| (Frobenius) at uniformly random
// (pitch, pitch rate) inside the table, and closed-loop runs at the 4 ms period from several
// initial pitches with the table and with the direct update.
//   ev3_gain_table [pitch_nodes rate_nodes]     (default 31 41, the runtime's)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/ev3/gain_table.hpp"
#include "nfoc/twr/run.hpp"
#include "nfoc/twr/scenario.hpp"

int main(int argc, char** argv) {
  nfoc::ev3::GainTableOptions o;
  if (argc > 2) o.pitch_nodes = std::atoi(argv[1]), o.rate_nodes = std::atoi(argv[2]);
  nfoc::TwrScenario scenario;
  scenario.control_period = 0.004;
  nfoc::CareSummary why;
  auto direct = nfoc::TwrExperiment::Build(scenario, &why);
  auto for_table = nfoc::TwrExperiment::Build(scenario, &why);
  std::string w;
  auto table = nfoc::ev3::GainTableController::Build(for_table->controller(), o, &w);
  if (!direct || !table) return 1;

  // Gain error at random states inside the table (a fixed LCG: the same points every run).
  std::vector<double> err;
  unsigned long long s = 12345;
  auto uniform = [&] {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(s >> 11) / 9007199254740992.0;
  };
  Eigen::VectorXd x = Eigen::VectorXd::Zero(5), u(2);
  for (int k = 0; k < 4000; ++k) {
    x(2) = (2 * uniform() - 1) * o.pitch_max_rad;
    x(3) = (2 * uniform() - 1) * o.rate_max_rad_s;
    direct->controller().Reset();  // a cold solve: the exact gain, not a warm path's
    if (!direct->controller().Compute(x, u) || !table->Compute(x, u)) return 1;
    err.push_back((table->gain() - direct->controller().gain()).norm() /
                  direct->controller().gain().norm());
  }
  std::sort(err.begin(), err.end());
  double mean = 0;
  for (double e : err) mean += e / err.size();
  std::printf(
      "table %d x %d over +-45 deg, +-400 deg/s: relative gain error median %.2e, mean "
      "%.2e, 99th %.2e, max %.2e (4000 random states)\n",
      o.pitch_nodes, o.rate_nodes, err[err.size() / 2], mean, err[err.size() * 99 / 100],
      err.back());

  for (double pitch : {10.0, 20.0, 30.0, 40.0}) {
    nfoc::TwrRunOptions run;
    run.pitch_deg = pitch;
    run.sim.control_period = 0.004;
    run.sim.record = nfoc::Record::kTrajectory;
    const nfoc::TwrRunResult a = RunTwr(direct->plant(), direct->controller(), run);
    const nfoc::TwrRunResult b = RunTwr(direct->plant(), *table, run);
    double dpsi = 0, du = 0;
    const Eigen::Index n = std::min(a.sim.trajectory.x.cols(), b.sim.trajectory.x.cols());
    for (Eigen::Index k = 0; k < n; ++k) {
      dpsi = std::max(dpsi, std::abs(a.sim.trajectory.x(2, k) - b.sim.trajectory.x(2, k)));
      du = std::max(du,
                    (a.sim.trajectory.u.col(k) - b.sim.trajectory.u.col(k)).cwiseAbs().maxCoeff());
    }
    auto settle = [](const nfoc::TwrRunResult& r) {
      return r.metrics.pitch_settling_time_s ? *r.metrics.pitch_settling_time_s : -1.0;
    };
    std::printf(
        "from %2.0f deg: direct %s, peak %.3f deg, settles %.3f s; table %s, peak %.3f deg, "
        "settles %.3f s; max |psi difference| %.4f deg, max |u difference| %.4f V\n",
        pitch, a.stable ? "stable" : "unstable", a.metrics.peak_pitch_deg, settle(a),
        b.stable ? "stable" : "unstable", b.metrics.peak_pitch_deg, settle(b),
        dpsi * 57.29577951308232, du);
  }
  return 0;
}
