// The bound's JSON and text, next to its result type (twr/bound.hpp).
#include <filesystem>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nfoc/io/json.hpp"
#include "nfoc/twr/bound.hpp"

namespace nfoc {

nlohmann::json TwrBoundJson(const TwrBoundResult& r, const TwrBoundOptions& o,
                            const TwrBoundFiles* files) {
  nlohmann::json j;
  j["status"] = ToString(r.search.status);
  j["saturation_V"] = NumberOrNull(o.saturation_V);
  j["model"] = o.linearised ? "linearised (Eq. 4)" : "nonlinear (Eq. 3)";
  j["bound_deg"] = NumberOrNull(r.bound_deg);
  j["first_unrecoverable_deg"] = NumberOrNull(r.first_unrecoverable_deg);
  j["resolution_deg"] = o.resolution_deg;
  j["search_hi_deg"] = o.hi_deg;
  j["slab_deg"] = NumberOrNull(r.slab_deg);
  j["box"] = {{"wheel_rate_deg_s", o.box.wheel_rate_deg_s},
              {"pitch_deg", o.box.pitch_deg},
              {"pitch_rate_deg_s", o.box.pitch_rate_deg_s},
              {"lqr_certified", r.certificate.certified},
              {"lqr_level_ratio", r.certificate.level_ratio}};
  j["horizon_s"] = o.horizon_s;
  j["intervals"] = o.intervals;
  if (r.search.failed_at) {
    j["failed_at_deg"] = *r.search.failed_at;
    j["failure_reason"] = r.search.failure_reason;
  }
  if (r.search.minimum_time) {
    const RecoverySolution& s = *r.search.minimum_time;
    j["minimum_time"] = {{"status", ToString(s.status)},
                         {"solver_status", s.solver_status},
                         {"time_s", s.time},
                         {"max_defect", s.max_defect},
                         {"iterations", s.iterations},
                         {"attempts", r.search.minimum_time_attempts}};
  }
  if (const RecoverySolution* h = TwrBoundHistory(r))
    j["history"] = h == &*r.search.minimum_time ? "minimum time" : "feasible, not minimum time";
  if (r.replay) j["replay_end_ratio"] = r.replay->end_ratio;
  if (r.replay_fine) {
    j["replay_fine_end_ratio"] = r.replay_fine->end_ratio;
    j["replay_fine_substeps"] = r.replay_fine->substeps;
    j["replay_substeps"] = r.replay->substeps;
  }
  nlohmann::json probes = nlohmann::json::array();
  for (const RecoveryProbe& p : r.search.probes)
    probes.push_back({{"pitch_deg", p.value},
                      {"status", ToString(p.status)},
                      {"solver_status", p.solver_status},
                      {"shortfall", p.shortfall},
                      {"iterations", p.iterations}});
  j["probes"] = probes;
  // Nothing is written without a bound (WriteTwrBound needs its history).
  if (files && r.ok()) {
    j["csv"] = (std::filesystem::path(files->dir) / "bound.csv").string();
    j["figure_problem"] = files->figure_problem;
  }
  return j;
}

std::string TwrBoundReport(const TwrBoundResult& r, const TwrBoundOptions& b,
                           const TwrBoundFiles* files) {
  const std::string limit =
      b.saturation_V ? fmt::format("|v1| = |v2| <= {:g} V", *b.saturation_V) : "unlimited";
  std::string out = fmt::format(
      "recovery bound, {} model, {}; box |x2| <= {:g} deg/s, |x3| <= {:g} "
      "deg, |x4| <= {:g} deg/s (LQR-certified: {})\n",
      b.linearised ? "linearised" : "nonlinear", limit, b.box.wheel_rate_deg_s, b.box.pitch_deg,
      b.box.pitch_rate_deg_s, r.certificate.certified ? "yes" : "NO");
  if (!r.ok()) {
    out += fmt::format("  no bound: {}", ToString(r.search.status));
    if (r.search.failed_at)
      out += fmt::format(" at {:.4f} deg: {}", *r.search.failed_at, r.search.failure_reason);
    out += "\n";
  } else {
    if (r.search.status == RecoveryBoundStatus::kAllRecoverable)
      out += fmt::format("  bound: at least {:.2f} deg (recoverable at the search's end)\n",
                         *r.bound_deg);
    else
      out += fmt::format("  bound: {:.4f} deg (first unrecoverable {:.4f} deg)\n", *r.bound_deg,
                         *r.first_unrecoverable_deg);
    if (r.slab_deg)
      out += fmt::format("  linearised closed form (Hu-Lin slab): {:.4f} deg\n", *r.slab_deg);
    if (!b.saturation_V) {
      out +=
          "  minimum time: none (unlimited voltage recovers as fast as the NLP's floor allows)\n";
    } else if (r.search.minimum_time) {
      const RecoverySolution& s = *r.search.minimum_time;
      if (s.status == RecoveryStatus::kRecoverable)
        out += fmt::format("  minimum recovery time from there: {:.4f} s (max defect {:.2g})\n",
                           s.time, s.max_defect);
      else
        out += fmt::format("  minimum time: {} ({})\n", ToString(s.status), s.solver_status);
    }
    if (r.replay && r.replay_fine)
      out += fmt::format(
          "  replayed in RK4: end at {:.3g} x the box at the NLP step, {:.3g} x at 1/{} of it\n",
          r.replay->end_ratio, r.replay_fine->end_ratio,
          r.replay_fine->substeps / r.replay->substeps);
  }
  out += fmt::format("  {} NLP solves\n", r.search.probes.size());
  if (files && r.ok())
    out += fmt::format("  wrote {}/bound.csv{}\n", files->dir,
                       files->figure_problem.empty() ? " and bound.png/svg"
                                                     : "; no figure: " + files->figure_problem);
  return out;
}

}  // namespace nfoc
