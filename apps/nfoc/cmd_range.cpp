#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "build_commit.hpp"
#include "commands.hpp"
#include "common.hpp"
#include "nfoc/error.hpp"
#include "nfoc/twr/range.hpp"
#include "nfoc/twr/range_journal.hpp"
#include "nfoc/twr/recorded_ranges.hpp"
#include "nfoc/twr/sweep_json.hpp"
#include "nfoc/version.hpp"
#include "scenario_options.hpp"

namespace nfoc::cli {

namespace {

// What identifies the search's runs: the version and every option given, less those that only
// steer the search (where it looks, its step, threads and output), in CLI11's config form. The
// precision cap decides where a run through the windup stops, so it is there given or not: a
// journal made under another default cap is another search.
nlohmann::json JournalSearchKey(const CLI::App& sub) {
  static const std::set<std::string> kSearchOnly = {"lo",      "hi",      "resolution", "scan-step",
                                                    "hint",    "threads", "progress",   "json",
                                                    "journal", "dt",      "min-dt",     "ascend"};
  std::set<std::string> given;
  std::istringstream given_lines(sub.config_to_str(false, false));
  for (std::string line; std::getline(given_lines, line);) given.insert(line);
  nlohmann::json options = nlohmann::json::array();
  std::istringstream lines(sub.config_to_str(true, false));  // in the order given ones come
  for (std::string line; std::getline(lines, line);) {
    const std::string key = line.substr(0, line.find('='));
    if (!line.empty() && !kSearchOnly.count(key) && (given.count(line) || key == "max-precision"))
      options.push_back(line);
  }
  return {{"nfoc", kVersion}, {"options", options}};
}

// The journal of one search: read once, then appended to a line per run, each line flushed so
// that a kill loses at most the run in progress.
class RangeJournalFile {
 public:
  RangeJournalFile(std::string path, nlohmann::json key)
      : path_(std::move(path)), key_(std::move(key)) {
    journal_ = AsFlag("journal", "--journal", [&] { return ReadRangeJournal(path_, key_); });
    out_.open(path_, std::ios::app);
    if (!out_) throw InputError("--journal", fmt::format("cannot append to '{}'", path_));
  }
  std::optional<RangeProbe> Find(double dt, double pitch_deg) const {
    return journal_.Find(dt, pitch_deg);
  }
  void Append(double dt, const RangeProbe& p) {
    out_ << RangeJournalLine(key_, dt, p) << '\n';
    out_.flush();
  }
  std::size_t reusable() const { return journal_.runs.size(); }
  long other_lines() const { return journal_.other_lines; }

 private:
  std::string path_;
  nlohmann::json key_;
  RangeJournal journal_;
  std::ofstream out_;
};

}  // namespace

Command AddRange(CLI::App& app) {
  struct Opts {
    ScenarioOptions scenario;
    SamplingOptions sampling;
    double dt = 0.0, duration = 10.0, resolution = 0.01, lo = 0.0, hi = 90.0, scan_step = 2.5;
    double min_dt = 1.25e-5;
    std::optional<double> hint;
    unsigned threads = 0;
    bool json = false, progress = false, ascend = false;
    std::string hold = "control";
    std::string journal;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "range", "largest initial pitch (other states zero) from which the robot is stabilised");
  o->scenario.Add(*sub);
  o->sampling.Add(*sub);
  sub->add_option("--dt", o->dt,
                  "step [s]; without it the search repeats at halved steps from 1e-3 s until the "
                  "answer moves by at most the resolution");
  sub->add_option("--min-dt", o->min_dt, "smallest step the halving may reach [s]")
      ->capture_default_str();
  sub->add_option("--duration", o->duration, "length of each run [s]")->capture_default_str();
  sub->add_option("--resolution", o->resolution, "answer resolution [deg]")->capture_default_str();
  sub->add_option("--scan-step", o->scan_step, "coarse scan spacing [deg]")->capture_default_str();
  sub->add_option("--lo", o->lo, "lowest pitch searched [deg]")->capture_default_str();
  sub->add_option("--hi", o->hi, "highest pitch searched [deg]")->capture_default_str();
  sub->add_option("--hint", o->hint,
                  "a previous answer [deg] (say at twice the step): the first step brackets around "
                  "it, widening until its ends are stable and unstable, instead of scanning --lo "
                  "to --hi");
  sub->add_flag("--ascend", o->ascend,
                "walk up from --lo one grid step at a time (two runs at once) until the first "
                "failure, instead of scanning and bisecting: fewer failing runs, for searches "
                "where those cost most (the 48 V windup's falls); --lo must be stable");
  AddHoldOption(*sub, o->hold);
  sub->add_option("--threads", o->threads, "worker threads (0: every core)")->capture_default_str();
  sub->add_flag("--json", o->json, "print the result as JSON");
  sub->add_flag("--progress", o->progress,
                "print each run's step, pitch and verdict to stderr as it ends (a search at a "
                "fine step can take hours; the result still comes at the end, on stdout)");
  sub->add_option("--journal", o->journal,
                  "file of the search's runs, one JSON line appended as each ends; runs already "
                  "in it under the same options, step and pitch are taken from it, not run again, "
                  "so a search stopped before its end resumes there (options are compared as "
                  "given: a changed file they name is not noticed)");
  return [o, sub]() {
    TwrScenario scenario = o->scenario.Build();
    TwrRunOptions run;
    run.sim.duration = o->duration;
    RangeSearchOptions search;
    search.lo_deg = o->lo;
    search.hi_deg = o->hi;
    search.resolution_deg = o->resolution;
    search.scan_step_deg = o->scan_step;
    search.parallel.threads = o->threads;
    search.hint_deg = o->hint;
    search.ascend = o->ascend;
    search.parallel.progress_label = "range";
    // The library names lo and hi; a search outside the criterion's pitch range is refused
    // before any run.
    const auto flagged = [](auto&& f) {
      return AsFlags({{"lo", "--lo"}, {"hi", "--hi"}, {"hint", "--hint"}}, f);
    };
    flagged([&] { search.Validate(); });
    StepLadderOptions ladder;
    if (o->dt != 0.0) {
      RequirePositiveFlag("--dt", o->dt);
      ladder.first_dt = ladder.min_dt = o->dt;
    } else {
      RequirePositiveFlag("--min-dt", o->min_dt);
      ladder.min_dt = o->min_dt;
    }
    if (o->progress) {
      // One short line per run: the precision histogram waits for the result.
      const auto start = std::chrono::steady_clock::now();
      ladder.on_probe = [start](double dt, const RangeProbe& p) {
        std::string line = p.verdict;
        if (p.reused) line += " (from the journal)";
        const RunNumerics& n = p.numerics;
        if (n.precision && n.precision->multiprecision_updates() > 0)
          line += fmt::format("; {} multiprecision updates, up to {} bits",
                              n.precision->multiprecision_updates(), n.precision->max_bits);
        if (n.peak_abs_x6) line += fmt::format("; peak |x6| = {} V", n.peak_abs_x6->Format(3));
        if (n.max_x6_step)
          line += fmt::format("; largest x6 step {:.2g} of itself", *n.max_x6_step);
        if (n.control_failures > 0)
          line += n.proved_falls > 0 ? "; stopped by the controller, the fall proved"
                                     : "; stopped by the controller";
        const std::chrono::duration<double> since = std::chrono::steady_clock::now() - start;
        fmt::print(stderr, "range: dt = {:g} s, {:g} deg: {} [{:.0f} s into the search]\n", dt,
                   p.pitch_deg, line, since.count());
        std::fflush(stderr);
      };
    }
    std::shared_ptr<RangeJournalFile> journal;
    if (!o->journal.empty()) {
      journal = std::make_shared<RangeJournalFile>(o->journal, JournalSearchKey(*sub));
      ladder.known = [journal](double dt, double pitch_deg) {
        return journal->Find(dt, pitch_deg);
      };
      const auto logged = ladder.on_probe;
      ladder.on_probe = [journal, logged](double dt, const RangeProbe& p) {
        if (!p.reused) journal->Append(dt, p);
        if (logged) logged(dt, p);
      };
      if (o->progress)
        fmt::print(stderr, "range: journal {}: {} runs of this search to reuse, {} of others\n",
                   o->journal, journal->reusable(), journal->other_lines());
    }
    run.sim.dt = ladder.first_dt;
    o->sampling.Apply(o->scenario, scenario, run.sim);
    ApplyHold(o->hold, run.sim);
    // Every rung's dt must divide the period too (checked again per rung).
    const RangeLadderResult r = flagged([&] {
      return AsFlag("control_period", "--period",
                    [&] { return FindStabilisationLimitOverSteps(scenario, run, search, ladder); });
    });
    const RangeAtStep& fin = r.final_step();
    if (o->json) {
      nlohmann::json j = RangeLadderJson(r, scenario, run, search);
      j["build"] = {{"version", kVersion}, {"commit", BuildCommit()}};
      std::cout << j.dump(2) << "\n";
    } else {
      std::cout << fmt::format(
          "{}{}; criterion: {}\n", scenario.Describe(),
          run.sim.hold == ControlHold::kControl
              ? ""
              : fmt::format("; {} (--hold {})", HoldText(ToString(run.sim.hold)),
                            ToString(run.sim.hold)),
          run.criterion.Describe());
      for (const auto& s : r.steps)
        std::cout << fmt::format(
            "  dt = {:<9g} last stable {:>8} deg, first unstable {:>8} deg ({} runs)\n", s.dt,
            s.range.last_stable_deg ? fmt::format("{:.2f}", *s.range.last_stable_deg) : "none",
            s.range.first_unstable_deg ? fmt::format("{:.2f}", *s.range.first_unstable_deg)
                                       : "none",
            s.range.probes.size());
      std::cout << fmt::format("  {}: dt = {:g}\n",
                               r.steps.size() == 1 ? "fixed step"
                               : r.converged       ? "converged"
                                                   : "NOT converged in dt, finest",
                               fin.dt);
      if (!fin.range.failure_verdict.empty())
        std::cout << "  at the first unstable angle: " << fin.range.failure_verdict << "\n";
      if (const std::string n = DescribeRunNumerics(fin.range.numerics); !n.empty())
        std::cout << "  over the search's runs at this step: " << n << "\n";
      if (!fin.range.stable_above_failure.empty())
        std::cout << fmt::format(
            "  note: stable again above the failure at {} deg (not an interval)\n",
            fmt::join(fin.range.stable_above_failure, ", "));
    }
    return 0;
  };
}

}  // namespace nfoc::cli
