#include "nfoc/twr/recorded_ranges.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nfoc/error.hpp"

namespace nfoc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// Typed reads of one file's fields, each failure an InputError naming the file and the field's
// path ("range.dt": the key "dt" of the object "range").
class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void Fail(const std::string& path, const std::string& what) const {
    throw InputError(fmt::format("{}: {}", file_, path), what);
  }
  const json& Get(const json& obj, const std::string& path) const {
    const auto it = obj.find(path.substr(path.rfind('.') + 1));
    if (it == obj.end()) Fail(path, "missing");
    return *it;
  }
  std::string String(const json& obj, const std::string& path) const {
    const json& v = Get(obj, path);
    if (!v.is_string()) Fail(path, "must be a string");
    return v.get<std::string>();
  }
  double Number(const json& obj, const std::string& path) const {
    const json& v = Get(obj, path);
    if (!v.is_number()) Fail(path, "must be a number");
    const double x = v.get<double>();
    if (!std::isfinite(x)) Fail(path, "must be finite");
    return x;
  }
  double Positive(const json& obj, const std::string& path) const {
    const double x = Number(obj, path);
    if (!(x > 0.0)) Fail(path, fmt::format("must be > 0, got {:g}", x));
    return x;
  }
  long Count(const json& obj, const std::string& path) const {
    const json& v = Get(obj, path);
    if (!v.is_number_integer() || v.get<long>() < 0) Fail(path, "must be a whole number >= 0");
    return v.get<long>();
  }
  std::optional<double> Angle(const json& obj, const std::string& path) const {
    if (Get(obj, path).is_null()) return std::nullopt;
    return Number(obj, path);
  }

 private:
  std::string file_;
};

std::string Deg(const std::optional<double>& v) {
  return v ? fmt::format("{:.1f}", *v) : std::string("none");
}

// A run the controller stopped (a precision cap) whose fall was not proved: the verdict says
// where the solver gave up, not the robot's fate (TwrExperiment::Run writes "unstable: falls:"
// where it proved the fall).
bool SolverStop(const std::string& verdict) {
  return verdict.find("could not form a control") != std::string::npos &&
         verdict.rfind("unstable: falls: ", 0) != 0;
}

// Two searches of one rung (a second one over points the first did not reach) as one: its
// stable end the higher, its failure the lower, which must stay above it. Where both fail at
// the same pitch, a verdict of the robot's fate is kept over a solver's stop (a search run
// again with a higher precision cap), whatever order the files are read in.
void Merge(RecordedRange& into, const RecordedRange& r) {
  const auto higher = [](std::optional<double> a, std::optional<double> b) {
    return a && b ? std::optional(std::max(*a, *b)) : a ? a : b;
  };
  // An --ascend walk's pitches are sums of steps (66.69999999999999 for 66.7): pitches this
  // close are one pitch.
  constexpr double kSamePitchDeg = 1e-6;
  std::optional<double> failure = into.first_unstable_deg;
  std::string verdict = into.failure_verdict;
  const bool same =
      r.first_unstable_deg && failure && std::abs(*r.first_unstable_deg - *failure) < kSamePitchDeg;
  const bool same_and_physical = same && SolverStop(verdict) && !SolverStop(r.failure_verdict);
  if (same_and_physical ||
      (r.first_unstable_deg && !same && (!failure || *r.first_unstable_deg < *failure))) {
    failure = r.first_unstable_deg;
    verdict = r.failure_verdict;
  }
  const std::optional<double> stable = higher(into.last_stable_deg, r.last_stable_deg);
  if (stable && failure && !(*stable < *failure))
    throw InputError(fmt::format("{}: range.last_stable_deg", r.file),
                     fmt::format("{:g} deg is stable at dt {:g} s where {} has it fail ({:g} deg)",
                                 *stable, r.dt, into.file, *failure));
  into.file += " + " + r.file;
  ++into.searches;
  if (into.commit.find(r.commit) == std::string::npos) into.commit += ", " + r.commit;
  if (into.machine.find(r.machine) == std::string::npos) into.machine += "; " + r.machine;
  into.wall_s += r.wall_s;
  into.progress.insert(into.progress.end(), r.progress.begin(), r.progress.end());
  into.last_stable_deg = stable;
  into.first_unstable_deg = failure;
  into.failure_verdict = verdict;
  into.runs += r.runs;
  if (r.max_bits) into.max_bits = std::max(into.max_bits.value_or(0), *r.max_bits);
  into.control_failures += r.control_failures;
  into.proved_falls += r.proved_falls;
}

}  // namespace

std::string HoldText(const std::string& hold) {
  if (hold == "rate") return "x6's input held as a rate";
  if (hold == "stage") return "the law at every RK4 stage";
  return "the control held per step";
}

RecordedRange ReadRecordedRange(const std::string& path) {
  RecordedRange r;
  r.file = fs::path(path).filename().string();
  const Reader in(r.file);
  std::ifstream f(path);
  if (!f) in.Fail("file", "cannot be read");
  std::stringstream text;
  text << f.rdbuf();
  json j;
  try {
    j = json::parse(text.str());
  } catch (const json::parse_error& e) {
    in.Fail("file", fmt::format("not JSON ({})", e.what()));
  }
  if (!j.is_object()) in.Fail("file", "must hold one JSON object");
  r.claim = in.String(j, "claim");
  r.command = in.String(j, "command");
  r.commit = in.String(j, "commit");
  r.machine = in.String(j, "machine");
  r.wall_s = in.Positive(j, "wall_s");
  if (const auto p = j.find("progress"); p != j.end()) {
    if (!p->is_array()) in.Fail("progress", "must be a list of lines");
    for (const json& line : *p) {
      if (!line.is_string()) in.Fail("progress", "must be a list of lines");
      r.progress.push_back(line.get<std::string>());
    }
  }
  const json& range = in.Get(j, "range");
  if (!range.is_object()) in.Fail("range", "must be `nfoc range --json`'s object");
  r.scenario = in.String(range, "range.scenario");
  r.hold = in.String(range, "range.hold");
  if (r.hold != "control" && r.hold != "rate" && r.hold != "stage")
    in.Fail("range.hold", fmt::format("must be control, rate or stage, got '{}'", r.hold));
  r.dt = in.Positive(range, "range.dt");
  r.resolution_deg = in.Positive(range, "range.resolution_deg");
  r.last_stable_deg = in.Angle(range, "range.last_stable_deg");
  r.first_unstable_deg = in.Angle(range, "range.first_unstable_deg");
  if (r.last_stable_deg && r.first_unstable_deg && !(*r.last_stable_deg < *r.first_unstable_deg))
    in.Fail("range.last_stable_deg", fmt::format("must be below first_unstable_deg ({:g} >= {:g})",
                                                 *r.last_stable_deg, *r.first_unstable_deg));
  r.failure_verdict = in.String(range, "range.failure_verdict");
  r.runs = in.Count(range, "range.runs");
  if (r.runs == 0) in.Fail("range.runs", "must be at least 1");
  // The runs it made: those a resumed search took from its journal were counted where made.
  if (const auto steps = range.find("steps"); steps != range.end() && steps->is_array()) {
    long made = 0;
    bool listed = false;
    for (const json& step : *steps) {
      const auto probes = step.find("probes");
      if (probes == step.end() || !probes->is_array()) continue;
      listed = true;
      for (const json& p : *probes)
        if (!p.is_object() || !p.value("reused", false)) ++made;
    }
    if (listed) r.runs = made;
  }
  if (const auto p = range.find("precision"); p != range.end())
    r.max_bits = static_cast<int>(in.Count(*p, "range.precision.max_bits"));
  if (range.contains("control_failures"))
    r.control_failures = in.Count(range, "range.control_failures");
  if (range.contains("proved_falls")) r.proved_falls = in.Count(range, "range.proved_falls");
  return r;
}

std::vector<RecordedRange> ReadRecordedRanges(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw InputError("recorded_dir", fmt::format("'{}' is not a directory", dir));
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".json") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  std::vector<RecordedRange> out;
  for (const std::string& f : files) out.push_back(ReadRecordedRange(f));
  return out;
}

std::vector<RecordedLadder> GroupRecordedLadders(const std::vector<RecordedRange>& ranges) {
  std::vector<RecordedLadder> out;
  for (const RecordedRange& r : ranges) {
    auto it = std::find_if(out.begin(), out.end(), [&](const RecordedLadder& l) {
      return l.claim == r.claim && l.scenario == r.scenario && l.hold == r.hold &&
             l.resolution_deg == r.resolution_deg;
    });
    if (it == out.end()) {
      out.push_back({r.claim, r.scenario, r.hold, r.resolution_deg, {}, false});
      it = out.end() - 1;
    }
    const auto same = std::find_if(it->rungs.begin(), it->rungs.end(),
                                   [&](const RecordedRange& o) { return o.dt == r.dt; });
    if (same == it->rungs.end())
      it->rungs.push_back(r);
    else
      Merge(*same, r);
  }
  for (RecordedLadder& l : out) {
    std::sort(l.rungs.begin(), l.rungs.end(),
              [](const RecordedRange& a, const RecordedRange& b) { return a.dt > b.dt; });
    const std::size_t n = l.rungs.size();
    if (n >= 2) {
      const RecordedRange &a = l.rungs[n - 2], &b = l.rungs[n - 1];
      const bool brackets =
          a.last_stable_deg && a.first_unstable_deg && b.last_stable_deg && b.first_unstable_deg;
      l.converged = brackets && std::abs(*a.last_stable_deg - *b.last_stable_deg) <
                                    l.resolution_deg * (1 + 1e-9);
    }
  }
  return out;
}

std::string RecordedLadder::Describe() const {
  std::vector<std::string> answers, steps;
  for (const RecordedRange& r : rungs) {
    // An unbracketed rung is a bound: every run up to its top held, or even its bottom failed.
    answers.push_back(!r.first_unstable_deg ? ">= " + Deg(r.last_stable_deg)
                      : !r.last_stable_deg  ? "< " + Deg(r.first_unstable_deg)
                                            : Deg(r.last_stable_deg));
    steps.push_back(fmt::format("{:g}", r.dt));
  }
  std::string out =
      fmt::format("{} deg at dt {} s", fmt::join(answers, ", "), fmt::join(steps, ", "));
  if (converged) return out + fmt::format(": converged at {:g} deg", resolution_deg);
  if (rungs.size() < 2) return out + ": one rung, so not shown converged";
  const RecordedRange &a = rungs[rungs.size() - 2], &b = rungs.back();
  if (!a.last_stable_deg || !b.last_stable_deg || !a.first_unstable_deg || !b.first_unstable_deg)
    return out + ": not converged (a finest rung is not bracketed)";
  return out + fmt::format(
                   ": not converged (the last halving moved it by {:+.1f} deg, more than "
                   "the {:g} deg resolution)",
                   *b.last_stable_deg - *a.last_stable_deg, resolution_deg);
}

std::optional<double> RecordedLadder::ConvergedDeg() const {
  if (!converged || rungs.empty()) return std::nullopt;
  return rungs.back().last_stable_deg;
}

bool RecordedLadder::FirstFailureIsTheRobots() const {
  return !rungs.empty() && rungs.back().first_unstable_deg &&
         !SolverStop(rungs.back().failure_verdict);
}

ReportTable RecordedLaddersTable(const std::vector<RecordedLadder>& ladders,
                                 const std::string& source) {
  ReportTable t;
  t.id = "recorded-ranges";
  t.title = kRecordedLaddersTitle;
  std::vector<std::string> summaries;
  for (const RecordedLadder& l : ladders)
    summaries.push_back(
        fmt::format("{} ({}, {}): {}", l.claim, l.scenario, HoldText(l.hold), l.Describe()));
  t.note = fmt::format(
      "Each rung is one `nfoc range --json` search, run once on the commit and machine shown and "
      "read here from {}; `nfoc reproduce` does not re-run them (through the 48 V windup a rung "
      "takes hours on two cores) and its own claims above are measured within its budget. "
      "A ladder is converged, as `nfoc range` without --dt decides it, when its two finest rungs "
      "agree within the resolution. {}",
      source,
      summaries.empty() ? "None recorded." : fmt::format("{}.", fmt::join(summaries, "; ")));
  t.header = {"claim", "hold", "dt",   "last stable", "first failure and why",
              "runs",  "bits", "wall", "commit",      "command"};
  for (const RecordedLadder& l : ladders)
    for (const RecordedRange& r : l.rungs)
      t.rows.push_back(
          {r.claim, r.hold, fmt::format("{:g} s", r.dt),
           r.last_stable_deg ? Deg(r.last_stable_deg) + " deg" : "none",
           r.first_unstable_deg
               ? fmt::format("{} deg: {}", Deg(r.first_unstable_deg), r.failure_verdict)
               : "none",
           fmt::format("{}", r.runs), r.max_bits ? fmt::format("{}", *r.max_bits) : "-",
           fmt::format("{:.0f} min", r.wall_s / 60.0), r.commit,
           r.searches == 1 ? fmt::format("{} ({})", r.command, r.machine)
                           : fmt::format("{} and {} more searches of this step, files {} ({})",
                                         r.command, r.searches - 1, r.file, r.machine)});
  return t;
}

}  // namespace nfoc
