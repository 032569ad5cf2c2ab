#include "nfoc/twr/range.hpp"

#include <cmath>
#include <memory>

#include <fmt/format.h>

#include "nfoc/error.hpp"

namespace nfoc {

StabilityProbe MakeTwrProbe(const TwrScenario& scenario, const TwrRunOptions& run,
                            unsigned workers) {
  scenario.Validate();
  auto pool = std::make_shared<std::vector<std::unique_ptr<TwrExperiment>>>(workers);
  // Building once up front reports a failed design before any sweep starts.
  CareSummary why;
  (*pool)[0] = TwrExperiment::Build(scenario, &why);
  if (!(*pool)[0]) throw InputError("design", "no stabilising controller: " + why.BriefReport());
  return [pool, scenario, run](double pitch_deg, unsigned worker) {
    // A search with more workers than the pool would index past it (found by ASan).
    if (worker >= pool->size())
      throw InputError("workers", fmt::format("probe built for {} workers, called from worker {}",
                                              pool->size(), worker));
    auto& e = (*pool)[worker];
    if (!e) e = TwrExperiment::Build(scenario, nullptr);
    TwrRunOptions o = run;
    o.pitch_deg = pitch_deg;
    o.sim.record = Record::kSummary;  // the verdict is all a probe needs
    const TwrRunResult r = e->Run(o);
    return RangeProbe{pitch_deg, r.stable, r.verdict, r.numerics()};
  };
}

RangeResult FindStabilisationLimitSerial(const TwrScenario& scenario, double dt,
                                         RangeSearchOptions search) {
  search.parallel.threads = 1;
  TwrRunOptions run;
  run.sim.dt = dt;
  return FindStabilisationLimit(MakeTwrProbe(scenario, run, 1), search);
}

bool StepLadderOptions::IsValid(std::string* why) const {
  FieldError e = internal::CheckPositive("dt", first_dt);
  if (!e) e = internal::CheckPositive("min_dt", min_dt);
  return internal::ReportValid(e, why);
}

void StepLadderOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

RangeLadderResult FindStabilisationLimitOverSteps(const TwrScenario& scenario,
                                                  const TwrRunOptions& run,
                                                  const RangeSearchOptions& options,
                                                  const StepLadderOptions& ladder) {
  ladder.Validate();
  options.Validate();
  run.criterion.Validate();
  // Every pitch searched is a run's start.
  run.criterion.RequireInitialPitch(options.lo_deg, "lo");
  run.criterion.RequireInitialPitch(options.hi_deg, "hi");
  RangeLadderResult out;
  const unsigned workers = WorkerCount(options.parallel);
  for (double dt = ladder.first_dt; dt >= ladder.min_dt * (1 - 1e-12); dt /= 2) {
    TwrRunOptions r = run;
    r.sim.dt = dt;
    RangeSearchOptions o = options;
    if (!o.parallel.progress_label.empty())
      o.parallel.progress_label = fmt::format("{} dt={:g}", options.parallel.progress_label, dt);
    if (ladder.on_probe)
      o.on_probe = [&ladder, dt](const RangeProbe& p) { ladder.on_probe(dt, p); };
    // Finer steps start from the previous answer; the first step scans the whole interval (an
    // ascending search walks up from lo at every step).
    if (!o.ascend && !out.steps.empty() && out.steps.back().range.last_stable_deg)
      o.hint_deg = out.steps.back().range.last_stable_deg;
    // The every-step loop's sensors sample at each rung's own step.
    TwrScenario sc = scenario;
    if (sc.sensing && r.sim.control_period == 0.0) sc.sensing->period_s = dt;
    StabilityProbe probe = MakeTwrProbe(sc, r, workers);
    if (ladder.known)
      probe = [run = std::move(probe), &ladder, dt](double pitch_deg, unsigned worker) {
        if (std::optional<RangeProbe> k = ladder.known(dt, pitch_deg)) {
          k->reused = true;
          return *k;
        }
        return run(pitch_deg, worker);
      };
    out.steps.push_back({dt, FindStabilisationLimit(probe, o)});
    const auto n = out.steps.size();
    if (n >= 2) {
      const auto& a = out.steps[n - 2].range.last_stable_deg;
      const auto& b = out.steps[n - 1].range.last_stable_deg;
      if (a && b && std::abs(*a - *b) < options.resolution_deg * (1 + 1e-9)) {
        out.converged = true;
        break;
      }
    }
  }
  return out;
}

}  // namespace nfoc
