#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <vector>

#include <fmt/format.h>

#include "commands.hpp"
#include "common.hpp"
#include "nfoc/error.hpp"
#include "nfoc/twr/bound.hpp"
#include "scenario_options.hpp"

namespace nfoc::cli {

nlohmann::json ToJson(const TwrBoundResult& r, const TwrBoundOptions& o) {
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
  return j;
}

Command AddBound(CLI::App& app) {
  struct Opts {
    RobotOptions robot;
    std::string saturation;
    std::vector<double> box;
    TwrBoundOptions bound;
    std::string out;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "bound",
      "the largest initial pitch from which ANY voltage history |v| <= lambda recovers the robot "
      "(the physical bound on every controller's range), by IPOPT on a direct transcription");
  o->robot.Add(*sub);
  sub->add_option("--saturation", o->saturation,
                  "voltage limit lambda: ev3 (8.3 V), maxon (48 V) or volts; omitted: unlimited");
  sub->add_option("--box", o->box,
                  "upright box half-widths WHEEL_RATE,PITCH,PITCH_RATE [deg/s, deg, deg/s] "
                  "(default 10,1,5)")
      ->delimiter(',')
      ->check(RealNumber());
  sub->add_flag("--linearised", o->bound.linearised,
                "the linearised model (Eq. 4), where the bound is Hu and Lin's slab");
  sub->add_option("--resolution", o->bound.resolution_deg, "bisection resolution [deg]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--hi", o->bound.hi_deg, "highest pitch searched [deg]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--horizon", o->bound.horizon_s, "time allowed to reach the box [s]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--intervals", o->bound.intervals, "transcription intervals")
      ->capture_default_str();
  sub->add_option("--out", o->out, "directory for bound.csv and bound.png/svg")->check(NonEmpty());
  sub->add_flag("--json", o->json, "print the result as JSON");
  return [o]() {
    const TwrConfig cfg = o->robot.Load();
    TwrBoundOptions b = o->bound;
    if (!o->saturation.empty()) b.saturation_V = ParseSaturationVolts(o->saturation);
    if (!o->box.empty()) {
      if (o->box.size() != 3)
        throw InputError("--box", fmt::format("expected 3 half-widths, got {}", o->box.size()));
      b.box.wheel_rate_deg_s = o->box[0];
      b.box.pitch_deg = o->box[1];
      b.box.pitch_rate_deg_s = o->box[2];
    }
    try {
      b.Validate();
    } catch (const InputError& e) {
      // The library names its fields; the user needs the flag to change.
      static const std::map<std::string, std::string> flags = {
          {"box", "--box"},         {"resolution", "--resolution"}, {"hi", "--hi"},
          {"horizon", "--horizon"}, {"intervals", "--intervals"},   {"saturation", "--saturation"}};
      const auto it = flags.find(e.field());
      if (it == flags.end()) throw;
      AsFlag(e.field(), it->second, [&] { throw e; });
    }
    if (!o->out.empty())
      if (std::error_code ec; !std::filesystem::create_directories(o->out, ec) && ec)
        throw InputError("--out", fmt::format("cannot create '{}': {}", o->out, ec.message()));
    const TwrBoundResult r = ComputeTwrBound(cfg.robot.Resolve(), cfg.weights, b);
    std::string figure_problem;
    if (!o->out.empty() && r.ok())
      figure_problem = AsFlag("out", "--out", [&] { return WriteTwrBound(r, b, o->out); });
    if (o->json) {
      nlohmann::json j = ToJson(r, b);
      if (!o->out.empty() && r.ok()) {
        j["csv"] = (std::filesystem::path(o->out) / "bound.csv").string();
        j["figure_problem"] = figure_problem;
      }
      std::cout << j.dump(2) << "\n";
    } else {
      const std::string limit =
          b.saturation_V ? fmt::format("|v1| = |v2| <= {:g} V", *b.saturation_V) : "unlimited";
      std::cout << fmt::format(
          "recovery bound, {} model, {}; box |x2| <= {:g} deg/s, |x3| <= {:g} "
          "deg, |x4| <= {:g} deg/s (LQR-certified: {})\n",
          b.linearised ? "linearised" : "nonlinear", limit, b.box.wheel_rate_deg_s, b.box.pitch_deg,
          b.box.pitch_rate_deg_s, r.certificate.certified ? "yes" : "NO");
      if (!r.ok()) {
        std::cout << fmt::format("  no bound: {}", ToString(r.search.status));
        if (r.search.failed_at)
          std::cout << fmt::format(" at {:.4f} deg: {}", *r.search.failed_at,
                                   r.search.failure_reason);
        std::cout << "\n";
      } else {
        if (r.search.status == RecoveryBoundStatus::kAllRecoverable)
          std::cout << fmt::format(
              "  bound: at least {:.2f} deg (recoverable at the search's end)\n", *r.bound_deg);
        else
          std::cout << fmt::format("  bound: {:.4f} deg (first unrecoverable {:.4f} deg)\n",
                                   *r.bound_deg, *r.first_unrecoverable_deg);
        if (r.slab_deg)
          std::cout << fmt::format("  linearised closed form (Hu-Lin slab): {:.4f} deg\n",
                                   *r.slab_deg);
        if (!b.saturation_V) {
          std::cout << "  minimum time: none (unlimited voltage recovers as fast as the NLP's "
                       "floor allows)\n";
        } else if (r.search.minimum_time) {
          const RecoverySolution& s = *r.search.minimum_time;
          if (s.status == RecoveryStatus::kRecoverable)
            std::cout << fmt::format(
                "  minimum recovery time from there: {:.4f} s (max defect "
                "{:.2g})\n",
                s.time, s.max_defect);
          else
            std::cout << fmt::format("  minimum time: {} ({})\n", ToString(s.status),
                                     s.solver_status);
        }
        if (r.replay && r.replay_fine)
          std::cout << fmt::format(
              "  replayed in RK4: end at {:.3g} x the box at the NLP step, {:.3g} x at 1/{} of "
              "it\n",
              r.replay->end_ratio, r.replay_fine->end_ratio,
              r.replay_fine->substeps / r.replay->substeps);
      }
      std::cout << fmt::format("  {} NLP solves\n", r.search.probes.size());
      if (!o->out.empty() && r.ok())
        std::cout << fmt::format(
            "  wrote {}/bound.csv{}\n", o->out,
            figure_problem.empty() ? " and bound.png/svg" : "; no figure: " + figure_problem);
    }
    return r.ok() ? 0 : kExitNumerical;
  };
}

}  // namespace nfoc::cli
