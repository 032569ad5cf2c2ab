#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <vector>

#include <fmt/format.h>

#include "commands.hpp"
#include "common.hpp"
#include "nfoc/error.hpp"
#include "nfoc/twr/sdc_search.hpp"
#include "nfoc/twr/sweep_json.hpp"
#include "scenario_options.hpp"

namespace nfoc::cli {

Command AddSdc(CLI::App& app) {
  struct Opts {
    std::vector<std::string> limits = {"none", "48", "8.3"};
    std::vector<double> alphas = SdcSearchOptions{}.alphas;
    std::vector<std::string> schedules;
    std::string qc = "energy";
    SdcSearchOptions search;
    bool no_basins = false;
    std::string out;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "sdc",
      "search NFOC's SDC blend alpha (and a Q(x) schedule at the best alpha) for the largest "
      "stabilised pitch at each voltage limit, against the recovery bound");
  sub->add_option("--limits", o->limits,
                  "voltage limits: none (unlimited), ev3, maxon or volts, comma-separated")
      ->delimiter(',')
      ->capture_default_str();
  sub->add_option("--alphas", o->alphas, "alphas tried with Q constant, each in [0, 1]")
      ->delimiter(',')
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--q-schedules", o->schedules,
                  "Q(x) schedules B,W tried at the best alpha, separated by ';' "
                  "(default -0.18,0;10,0;100,0;0,-0.18;0,10)")
      ->delimiter(';');
  sub->add_option("--qc", o->qc, "Q_c's reading under a limit: energy or printed")
      ->capture_default_str();
  sub->add_option("--dt", o->search.dt, "RK4 step [s]")->check(RealNumber())->capture_default_str();
  sub->add_option("--resolution", o->search.range_resolution_deg, "range resolution [deg]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--scan-step", o->search.range_scan_step_deg, "coarse scan spacing [deg]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--hi", o->search.range_hi_deg, "highest pitch searched [deg]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_flag("--no-basins", o->no_basins, "skip the two basin maps");
  sub->add_option("--threads", o->search.threads, "worker threads (0: every core)")
      ->capture_default_str();
  sub->add_option("--out", o->out, "directory for sdc_search.csv and the figures")
      ->check(NonEmpty());
  sub->add_flag("--json", o->json, "print the result as JSON");
  return [o]() {
    SdcSearchOptions s = o->search;
    s.limits_V.clear();
    for (const std::string& l : o->limits)
      s.limits_V.push_back(l == "none"
                               ? std::nullopt
                               : std::optional<double>(AsFlag("--saturation", "--limits", [&] {
                                   return ParseSaturationVolts(l);
                                 })));
    s.alphas = o->alphas;
    if (!o->schedules.empty()) {
      s.q_schedules.clear();
      for (const std::string& q : o->schedules)
        s.q_schedules.push_back(ParseTwrQSchedule(q, "--q-schedules"));
    }
    s.qc = AsFlag("qc", "--qc", [&] { return ParseQcReading(o->qc); });
    if (o->no_basins) s.basin_pitch_points = s.basin_rate_points = 0;
    if (std::string why; !s.IsValid(&why)) {
      static const std::map<std::string, std::string> flags = {
          {"limits_V", "--limits"},
          {"alphas", "--alphas"},
          {"q_schedules", "--q-schedules"},
          {"range_resolution_deg", "--resolution"},
          {"range_scan_step_deg", "--scan-step"},
          {"range_hi_deg", "--hi"},
          {"dt", "--dt"}};
      const std::size_t colon = why.find(": ");
      const auto it = flags.find(why.substr(0, colon));
      throw InputError(it == flags.end() ? why.substr(0, colon) : it->second,
                       why.substr(colon + 2));
    }
    TwrRunOptions{}.criterion.RequireInitialPitch(s.range_hi_deg, "--hi");
    if (!o->out.empty())
      if (std::error_code ec; !std::filesystem::create_directories(o->out, ec) && ec)
        throw InputError("--out", fmt::format("cannot create '{}': {}", o->out, ec.message()));
    if (o->out.empty()) s.basin_pitch_points = s.basin_rate_points = 0;  // nowhere to draw them
    const SdcSearch r = SearchSdcFamilies(s);
    std::string figure_problem;
    if (!o->out.empty())
      figure_problem = AsFlag("out", "--out", [&] { return WriteSdcSearch(r, o->out); });
    if (o->json) {
      nlohmann::json j = SdcSearchJson(r);
      if (!o->out.empty()) j["figure_problem"] = figure_problem;
      std::cout << j.dump(2) << "\n";
      return 0;
    }
    for (const SdcSearchRow& row : r.rows) {
      const std::string limit = row.lambda_V
                                    ? fmt::format("{:g} V (Q_c {})", *row.lambda_V, ToString(s.qc))
                                    : "unlimited";
      auto deg = [](std::optional<double> v) {
        return v ? fmt::format("{:.2f} deg", *v) : std::string("none");
      };
      std::cout << fmt::format("{}: bound {}{}\n", limit, row.bound_is_lower_estimate ? ">= " : "",
                               deg(row.bound_deg));
      for (const auto* stage : {&row.alphas, &row.schedules})
        for (const SdcCandidate& c : *stage)
          std::cout << fmt::format("  {:<45} {}\n", c.Describe(), deg(c.range.last_stable_deg));
      std::cout << fmt::format(
          "  best: {} at {} (paper's {}){}\n", row.best.Describe(),
          deg(row.best.range.last_stable_deg), deg(row.paper.range.last_stable_deg),
          row.gap_closed
              ? fmt::format("; closes {}{:.0f} % of the gap",
                            row.bound_is_lower_estimate ? "<= " : "", 100.0 * *row.gap_closed)
              : std::string());
    }
    if (!o->out.empty())
      std::cout << fmt::format(
          "wrote {}/sdc_search.csv{}\n", o->out,
          figure_problem.empty() ? " and the figures" : "; figures: " + figure_problem);
    return 0;
  };
}

}  // namespace nfoc::cli
