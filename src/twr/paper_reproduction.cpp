#include "nfoc/twr/paper_reproduction.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>

#include <fmt/format.h>

#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"
#include "nfoc/io/csv.hpp"
#include "nfoc/io/gnuplot.hpp"
#include "nfoc/twr/bound_comparison.hpp"
#include "nfoc/twr/monte_carlo.hpp"
#include "nfoc/twr/range.hpp"
#include "nfoc/twr/recorded_ranges.hpp"
#include "nfoc/twr/report.hpp"
#include "nfoc/twr/scenario.hpp"
#include "nfoc/twr/sdc_search.hpp"
#include "real_ev3.hpp"

namespace nfoc {
namespace {

namespace fs = std::filesystem;

TwrScenario Scenario(ControllerKind kind, std::optional<double> volts = std::nullopt,
                     SaturationModel model = SaturationModel::kAugmented,
                     QcReading qc = QcReading::kPrinted, bool uncertain = false) {
  TwrScenario s;
  s.controller = kind;
  s.saturation_V = volts;
  s.saturation_model = model;
  s.qc = qc;
  if (uncertain) s.plant = UncertainSpec(s.design);
  return s;
}

TwrRunResult RunOne(const TwrScenario& s, double pitch_deg, double dt, double reference_deg = 0.0) {
  CareSummary why;
  auto e = TwrExperiment::Build(s, &why);
  if (!e) throw InputError("design", why.BriefReport());
  TwrRunOptions o;
  o.pitch_deg = pitch_deg;
  o.reference_deg = reference_deg;
  o.sim.dt = dt;
  return e->Run(o);
}

// Forwards to the experiment's NFOC controller and keeps, per update, the working precision that
// certified its Riccati solution (53 for double, 0 where none was found).
class PrecisionTrace final : public ControllerWrapper {
 public:
  explicit PrecisionTrace(Controller& inner) : ControllerWrapper(inner) {}
  bool Compute(const ConstVecRef& x, VecRef u) override { return Keep(inner_.Compute(x, u)); }
  bool follows_scaled_state() const override { return inner_.follows_scaled_state(); }
  bool ComputeScaled(const ConstVecRef& s, int exponent, VecRef u) override {
    return Keep(inner_.ComputeScaled(s, exponent, u));
  }
  void Reset() override {
    inner_.Reset();
    bits.clear();
  }
  std::vector<int> bits;

 private:
  bool Keep(bool ok) {
    bits.push_back(ok ? inner_.last_summary().precision_bits : 0);
    return ok;
  }
};

// t, log10|x6| and the working precision of each update of a saturated NFOC run.
std::string WindupCsv(const TwrRunResult& r, const std::vector<int>& bits) {
  const Trajectory& tr = r.sim.trajectory;
  std::string out = "# t_s,log10_abs_x6,bits\n";
  const Eigen::Index n = std::min<Eigen::Index>(tr.size(), static_cast<Eigen::Index>(bits.size()));
  for (Eigen::Index k = 0; k < n; ++k)
    out += fmt::format("{:.5f},{:.4f},{}\n", tr.t(k), std::max(tr.StateAt(5, k).Log10Abs(), -300.0),
                       bits[static_cast<std::size_t>(k)]);
  return out;
}

// One row per sample, angles in degrees as in the paper's figures; '#' header for gnuplot.
std::string DegreesCsv(const TwrRunResult& r) {
  const Trajectory& tr = r.sim.trajectory;
  std::string out = "# t_s,theta_deg,theta_dot_deg_s,psi_deg,psi_dot_deg_s,theta_int_deg_s,v1_V\n";
  const Eigen::Index stride = std::max<Eigen::Index>(1, tr.size() / 4000);
  for (Eigen::Index k = 0; k < tr.size(); k += stride)
    out += fmt::format("{:.5f},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g},{:.6g}\n", tr.t(k),
                       (tr.x(0, k) + r.reference_rad) * kRadToDeg, tr.x(1, k) * kRadToDeg,
                       tr.x(2, k) * kRadToDeg, tr.x(3, k) * kRadToDeg, tr.x(4, k) * kRadToDeg,
                       tr.v(0, k));
  return out;
}

struct Series {
  std::string label;
  TwrRunResult run;
};

// A legend entry that says how the run ended, so a figure never passes a failed run off as one
// of the paper's stable ones.
std::string Legend(const Series& s) {
  if (s.run.stable) return s.label + " (stable)";
  if (s.run.fall && s.run.fall->falls)
    return fmt::format("{} (falls: beyond recovery where the solver stopped, {:.3g} s)", s.label,
                       s.run.sim.stop_time);
  if (s.run.sim.status != RunStatus::kCompleted) {
    const bool x6 = s.run.sim.reason.rfind("|x6|", 0) == 0;
    const bool cap = s.run.sim.reason.find("precision_exhausted") != std::string::npos;
    return fmt::format("{} (stopped at {:.3g} s: {})", s.label, s.run.sim.stop_time,
                       x6                                              ? "x6 past double's range"
                       : cap                                           ? "precision cap reached"
                       : s.run.sim.status == RunStatus::kControlFailed ? "no Riccati solution"
                                                                       : "diverged");
  }
  return s.label + " (not settled at the end)";
}

class FigureWriter {
 public:
  FigureWriter(std::string dir, ReproduceReport& report) : dir_(std::move(dir)), report_(report) {}

  // The paper's six panels: x1..x5 in degrees and the motor voltage.
  void TimeSeries(const std::string& name, const std::string& title, const std::vector<Series>& s) {
    std::vector<std::string> files;
    for (std::size_t i = 0; i < s.size(); ++i) {
      files.push_back(fmt::format("{}_{}.csv", name, i));
      WriteFileAtomically((fs::path(dir_) / files.back()).string(), DegreesCsv(s[i].run), "figure");
    }
    static const char* ylabels[] = {
        "x_1 wheel angle [deg]",  "x_2 wheel rate [deg/s]",      "x_3 pitch [deg]",
        "x_4 pitch rate [deg/s]", "x_5 integral of x_1 [deg s]", "v_1 = v_2 [V]"};
    std::string body = "set datafile separator ','\nset grid\nset key top right\n";
    body += fmt::format("set multiplot layout 3,2 title {}\n", GnuplotQuote(title));
    for (int panel = 0; panel < 6; ++panel) {
      body += fmt::format("set xlabel 't [s]'\nset ylabel {}\nplot ", GnuplotQuote(ylabels[panel]));
      for (std::size_t i = 0; i < s.size(); ++i)
        body += fmt::format("{}{} using 1:{} with lines lw 1.5 title {}", i ? ", " : "",
                            GnuplotQuote(files[i]), panel + 2, GnuplotQuote(Legend(s[i])));
      body += "\n";
    }
    body += "unset multiplot\n";
    Render(body, name, 1100, 900);
  }

  void Single(const std::string& name, const std::string& title, const std::string& ylabel,
              int column, const std::vector<Series>& s) {
    std::string body = "set datafile separator ','\nset grid\n";
    body += fmt::format("set title {}\nset xlabel 't [s]'\nset ylabel {}\nplot ",
                        GnuplotQuote(title), GnuplotQuote(ylabel));
    for (std::size_t i = 0; i < s.size(); ++i) {
      const std::string f = fmt::format("{}_{}.csv", name, i);
      WriteFileAtomically((fs::path(dir_) / f).string(), DegreesCsv(s[i].run), "figure");
      body += fmt::format("{}{} using 1:{} with lines lw 1.5 title {}", i ? ", " : "",
                          GnuplotQuote(f), column, GnuplotQuote(Legend(s[i])));
    }
    body += "\n";
    Render(body, name, 900, 600);
  }

  /// Writes @p contents next to the figures (data for a hand-written body).
  void Data(const std::string& file, const std::string& contents) {
    WriteFileAtomically((fs::path(dir_) / file).string(), contents, "figure");
  }
  void Render(const std::string& body, const std::string& name, int w, int h) {
    GnuplotOptions go;
    go.width = w;
    go.height = h;
    const GnuplotResult g = RenderGnuplot(body, (fs::path(dir_) / name).string(), go);
    if (!g.ok()) {
      report_.warnings.push_back(fmt::format("{}: {}", name, g.message));
      return;
    }
    for (const auto& f : g.outputs) report_.figures.push_back(fs::path(f).filename().string());
  }

 private:
  std::string dir_;
  ReproduceReport& report_;
};

std::string Deg(std::optional<double> v) {
  return v ? fmt::format("{:.2f} deg", *v) : std::string("none");
}

struct RangeClaim {
  std::string id, section, claim;
  double paper_deg;
  TwrScenario scenario;
  double first_dt;
  std::string note;  // what we know about why it may differ
  // One rung only: the runs through the windup cost seconds to minutes each in multiprecision,
  // so the step ladder is left to a documented command (README).
  bool one_step = false;
};

// The figures that show a range claim's edge (the paper's runs at and past it), by claim id.
std::vector<std::string> RangeFigures(const std::string& id) {
  if (id == "range-nfoc") return {"fig06", "fig08"};
  if (id == "range-loc") return {"fig12", "fig13"};
  if (id == "range-nfoc-48") return {"fig19"};
  if (id == "range-loc-48") return {"fig20"};
  if (id == "range-loc-48-uncertain") return {"fig21"};
  if (id == "range-nfoc-48-uncertain") return {"fig22"};
  return {};
}

// Each recorded ladder's answer after its claim's verdict, where it ran the claim's scenario; a
// ladder that names no range claim, or another scenario, is a warning and stays in its table.
// In the summary's line (the reason) converged ladders lead, as the claim's answer past the
// budget's cap, and the others follow the run's own search.
void AttachRecordedLadders(const std::vector<RangeClaim>& ranges, std::vector<Claim>& claims,
                           const std::vector<RecordedLadder>& ladders,
                           std::vector<std::string>& warnings) {
  std::map<std::string, std::vector<std::string>> leading, trailing;  // by claim id
  for (const RecordedLadder& l : ladders) {
    const auto rc = std::find_if(ranges.begin(), ranges.end(),
                                 [&](const RangeClaim& r) { return r.id == l.claim; });
    const auto c =
        std::find_if(claims.begin(), claims.end(), [&](const Claim& x) { return x.id == l.claim; });
    if (rc == ranges.end() || c == claims.end()) {
      warnings.push_back(
          fmt::format("recorded ladder {}: no range claim '{}'", l.rungs.front().file, l.claim));
      continue;
    }
    if (rc->scenario.Describe() != l.scenario) {
      warnings.push_back(fmt::format("recorded ladder {}: ran '{}', the claim's scenario is '{}'",
                                     l.rungs.front().file, l.scenario, rc->scenario.Describe()));
      continue;
    }
    const std::string line = fmt::format("recorded ladder, {}: {}", HoldText(l.hold), l.Describe());
    c->verdict +=
        fmt::format(". Not re-run here (section '{}'), the {}", kRecordedLaddersTitle, line);
    if (const std::optional<double> deg = l.ConvergedDeg())
      leading[l.claim].push_back(fmt::format(
          "converged in dt ({}, recorded): {:.1f} deg against the paper's {:.1f} deg ({:+.1f} "
          "deg), its first failure {}",
          HoldText(l.hold), *deg, rc->paper_deg, *deg - rc->paper_deg,
          l.FirstFailureIsTheRobots() ? "the robot's" : "a precision cap's stop"));
    else
      trailing[l.claim].push_back(line);
  }
  for (Claim& c : claims) {
    if (c.reason.empty()) continue;
    if (const auto t = trailing.find(c.id); t != trailing.end())
      c.reason += fmt::format("; {}", fmt::join(t->second, "; "));
    if (const auto l = leading.find(c.id); l != leading.end())
      c.reason = fmt::format("{}; this run's own search, within its budget: {}",
                             fmt::join(l->second, "; "), c.reason);
  }
}

Claim MeasureRange(const RangeClaim& rc, const ReproduceOptions& o) {
  RangeSearchOptions search;
  search.resolution_deg = o.quick ? 0.1 : 0.01;
  search.scan_step_deg = 2.5;
  search.parallel.threads = o.threads;
  // No per-search progress line: searches run side by side under one progress line.
  StepLadderOptions ladder;
  ladder.first_dt = rc.first_dt;
  ladder.min_dt = rc.one_step ? rc.first_dt : o.quick ? rc.first_dt / 2 : rc.first_dt / 16;
  TwrRunOptions run;
  const RangeLadderResult r = FindStabilisationLimitOverSteps(rc.scenario, run, search, ladder);
  const RangeAtStep& fin = r.final_step();
  Claim c;
  c.id = rc.id;
  c.section = rc.section;
  c.claim = rc.claim;
  c.paper = fmt::format("{:.1f} deg", rc.paper_deg);
  c.ours = Deg(fin.range.last_stable_deg);
  std::string ladder_text;
  for (const auto& s : r.steps)
    ladder_text += fmt::format("{}dt {:g}: {}", ladder_text.empty() ? "" : "; ", s.dt,
                               Deg(s.range.last_stable_deg));
  c.settings = fmt::format("{}; RK4, control held per step; resolution {:g} deg; {} ({})",
                           rc.scenario.Describe(), search.resolution_deg, ladder_text,
                           r.steps.size() == 1 ? "one step"
                           : r.converged       ? "converged in dt"
                                               : "NOT converged in dt at the finest step run");
  c.figures = RangeFigures(rc.id);
  if (!fin.range.last_stable_deg) {
    c.verdict = "not reproduced: unstable from the smallest angle searched";
    c.outcome = ClaimOutcome::kNotReproducible;
    c.reason = "unstable from the smallest angle searched";
  } else {
    const double diff = *fin.range.last_stable_deg - rc.paper_deg;
    const bool match = std::abs(diff) <= 0.1 + 1e-9;
    c.verdict = match ? "matches (within 0.1 deg)" : fmt::format("differs by {:+.2f} deg", diff);
    c.outcome = match ? ClaimOutcome::kMatches : ClaimOutcome::kDiffers;
    if (!match)
      c.reason = fmt::format("{} against the paper's {:.1f} deg ({:+.2f} deg); first failure at {}",
                             c.ours, rc.paper_deg, diff, Deg(fin.range.first_unstable_deg));
  }
  if (!fin.range.failure_verdict.empty())
    c.verdict += fmt::format(". First failure at {}: {}", Deg(fin.range.first_unstable_deg),
                             fin.range.failure_verdict);
  if (!fin.range.stable_above_failure.empty())
    c.verdict += fmt::format(". Stable again above it at {} deg: the stable set is not an interval",
                             fmt::join(fin.range.stable_above_failure, ", "));
  if (!rc.note.empty()) c.verdict += ". " + rc.note;
  return c;
}

// Beside the paper's two-plant robustness test (Section 4.3: one uncertain robot, M + 0.12 kg
// = +18.75 %, H + 5 cm = +23.81 %): the same question asked of a population of robots in a box
// that contains the paper's, with the controller designed on the nominal one. Unsaturated at
// dt = 1 ms, to keep the two rows to ~10 s on two cores (an NFOC run costs 0.05-0.2 s).
Claim MeasureMonteCarlo(ControllerKind kind, double paper_deg, const ReproduceOptions& o) {
  MonteCarloOptions mc;
  mc.scenario.controller = kind;
  mc.runs = o.quick ? 8 : 40;
  mc.spread = ParameterSpread::Uniform(10);
  *mc.spread.Find("M") = 25;
  *mc.spread.Find("H") = 25;
  mc.seed = 1;
  mc.run.pitch_deg = 60;  // one pitch for both controllers, on the search grid
  mc.worst = 1;
  mc.search.lo_deg = 30;
  mc.search.hi_deg = 90;
  mc.search.scan_step_deg = 30;
  mc.search.resolution_deg = o.quick ? 5 : 1;
  mc.parallel.threads = o.threads;
  mc.parallel.progress_label = fmt::format("montecarlo {}", ToString(kind));
  const MonteCarloResult r = RunMonteCarlo(mc);
  // The paper's one uncertain robot under the same settings and search: what one plant says.
  MonteCarloOptions one = mc;
  one.scenario.plant = UncertainSpec(one.scenario.design);
  one.runs = 1;
  one.spread = ParameterSpread::Uniform(0);
  one.parallel.progress_label.clear();
  const MonteCarloResult single = RunMonteCarlo(one);

  Claim c;
  c.id = fmt::format("montecarlo-{}", ToString(kind));
  c.section = "beside Sec. 4.3";
  c.claim = fmt::format(
      "{} robustness as a number: the largest initial pitch stabilised in >= 95 % of {} robots "
      "with M, H within +-25 % and R, m, Kt, Kb, Rm within +-10 % (the paper's uncertain robot, "
      "M +18.75 %, H +23.81 %, lies inside)",
      kind == ControllerKind::kLoc ? "LOC" : "NFOC", mc.runs);
  c.paper =
      fmt::format("{:.1f} deg on its one uncertain robot, at 48 V (no population)", paper_deg);
  auto deg = [](const std::optional<double>& v) {
    return v ? fmt::format("{:g} deg", *v) : std::string("none");
  };
  c.ours = fmt::format(
      "{}; from {:g} deg {} of {} stabilised, {:.1f} % (Wilson 95 % CI {:.1f}-{:.1f} %); the "
      "paper's uncertain robot alone, same settings: {}",
      deg(r.max_pitch_deg), mc.run.pitch_deg, r.successes, r.runs, 100 * r.success_rate,
      100 * r.ci95.lo, 100 * r.ci95.hi, deg(single.max_pitch_deg));
  c.settings = fmt::format("{}, {}; {}; search: {}", mc.scenario.Describe(), DescribeMonteCarlo(mc),
                           mc.run.criterion.Describe(), DescribePitchSearch(mc));
  c.verdict =
      "ours: a population statistic, not the paper's measurement (no voltage limit here, 48 V "
      "there; many robots instead of one), set beside it";
  c.outcome = ClaimOutcome::kOursOnly;
  if (r.first_failing_deg) {
    std::size_t n = 0;
    for (const auto& l : r.levels)
      if (l.pitch_deg == *r.first_failing_deg) n = l.evaluated - l.successes;
    c.verdict += fmt::format(". At {:g} deg at least {} robots fail", *r.first_failing_deg, n);
  }
  if (!r.worst.empty()) {
    const MonteCarloRun& w = r.plants[r.worst[0]];
    std::string params;
    for (const auto& p : SampledParameters())
      params += fmt::format("{}{} {:.4g}", params.empty() ? "" : ", ", p.name, w.plant.*(p.member));
    c.verdict += fmt::format(". Worst robot from {:g} deg (#{}: {}): {}", mc.run.pitch_deg, w.index,
                             params, w.verdict);
  }
  return c;
}

Claim Peak(const std::string& id, const std::string& section, const std::string& what, double paper,
           double ours, const std::string& unit, const std::string& settings) {
  Claim c{id,
          section,
          what,
          fmt::format("~{:g} {}", paper, unit),
          fmt::format("{:.0f} {}", ours, unit),
          settings,
          ""};
  const double rel = (ours - paper) / paper;
  c.verdict = std::abs(rel) <= 0.15
                  ? fmt::format("matches the paper's approximate value ({:+.0f} %)", 100 * rel)
                  : fmt::format("differs by {:+.0f} %", 100 * rel);
  c.outcome = std::abs(rel) <= 0.15 ? ClaimOutcome::kMatches : ClaimOutcome::kDiffers;
  if (c.outcome == ClaimOutcome::kDiffers)
    c.reason = fmt::format(
        "{} against the paper's {} ({:+.0f} %, beyond the 15 % taken as its "
        "approximation)",
        c.ours, c.paper, 100 * rel);
  return c;
}

// Issue 20: every controller against the largest pitch any voltage history recovers. The
// bound's NLPs cost seconds; the controllers' range searches are what --quick makes coarse.
std::vector<BoundComparisonRow> MeasureAgainstBound(ReproduceReport& rep,
                                                    const ReproduceOptions& o) {
  BoundComparisonOptions b;
  b.threads = o.threads;
  // --quick: the paper's two limits (EV3 and Maxon) and none; the full report all six.
  if (o.quick) b.limits_V = {kEv3MotorVolts, kMaxonEc60Volts, std::nullopt};
  b.bound_resolution_deg = o.quick ? 0.1 : 0.01;
  b.range_resolution_deg = o.quick ? 1.0 : 0.1;
  b.range_scan_step_deg = o.quick ? 5.0 : 2.5;
  b.saturated_nfoc_dt = o.quick ? 1e-3 : 2.5e-4;
  b.nfoc_max_bits = o.quick ? 256 : 1024;
  const auto t0 = std::chrono::steady_clock::now();
  const BoundComparison c = CompareWithBound(b);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::string problem = WriteBoundComparison(c, o.out_dir);
  if (problem.empty()) {
    rep.figures.push_back("bound_comparison.png");
    rep.figures.push_back("bound_comparison.svg");
  } else {
    rep.warnings.push_back("bound_comparison: " + problem);
  }
  ReportTable t;
  t.id = "bound";
  t.title = "Every controller against the recovery bound";
  t.note = fmt::format(
      "bound: the largest initial pitch (other states zero) from which some voltage history "
      "|v1| = |v2| <= lambda reaches the box |x2| <= {:g} deg/s, |x3| <= {:g} deg, |x4| <= {:g} "
      "deg/s within {:g} s (IPOPT on an RK4 transcription, {} intervals; bisection to {:g} deg); "
      "`nfoc bound --saturation V`. Ranges: `nfoc range` at dt {:g} s (saturated NFOC {:g} s, "
      "multiprecision capped at {} bits), resolution {:g} deg, scan every {:g} deg to {:g} deg "
      "past "
      "the bound (at most {:g} deg: no controller is stable beyond the physical bound, and the "
      "margin would show one that beats a wrong bound); "
      "share = range / bound. This section took {:.0f} s.{}",
      c.bound_options.box.wheel_rate_deg_s, c.bound_options.box.pitch_deg,
      c.bound_options.box.pitch_rate_deg_s, c.bound_options.horizon_s, c.bound_options.intervals,
      b.bound_resolution_deg, b.dt, b.saturated_nfoc_dt, b.nfoc_max_bits, b.range_resolution_deg,
      b.range_scan_step_deg, b.range_margin_deg, b.range_hi_deg, seconds,
      o.quick
          ? " --quick: 8.3 V, 48 V and unlimited only, coarse resolutions and the saturated "
            "NFOC at dt 1e-3 s (the full report: 6.5, 8.3, 12, 24, 48 V and unlimited, 0.01 deg "
            "bound, 0.1 deg ranges, dt 2.5e-4 s)"
          : "");
  t.header = {"lambda",           "bound",          "fastest recovery", "NFOC, Q_c printed",
              "NFOC, Q_c energy", "LOC, augmented", "LOC, clipped"};
  t.figures = {"bound_comparison"};
  for (const BoundComparisonRow& r : c.rows) {
    std::vector<std::string> row = {
        r.lambda_V ? fmt::format("{:g} V", *r.lambda_V) : "unlimited",
        r.bound_deg
            ? fmt::format("{}{:.2f} deg", r.bound_is_lower_estimate ? ">= " : "", *r.bound_deg)
            : "none: " + r.bound_status,
        r.minimum_time_s ? fmt::format("{:.3f} s", *r.minimum_time_s) : "-",
        "-",
        "-",
        "-",
        "-"};
    for (const BoundComparisonEntry& e : r.entries) {
      std::size_t col = 3;
      if (e.controller == "NFOC, Q_c energy") col = 4;
      if (e.controller == "LOC, augmented" || e.controller == "LOC") col = 5;
      if (e.controller == "LOC, clipped") col = 6;
      std::string cell = Deg(e.range.last_stable_deg);
      // Against a bound that is only a lower estimate the share is an upper one.
      if (e.share)
        cell +=
            fmt::format(" ({}{:.0f} %)", r.bound_is_lower_estimate ? "<= " : "", 100.0 * *e.share);
      row[col] = cell;
    }
    if (!r.lambda_V) row[4] = row[6] = "(no limit: one reading)";
    t.rows.push_back(std::move(row));
  }
  rep.tables.push_back(std::move(t));
  Claim claim;
  claim.id = "bound-sound";
  claim.section = "issue 20";
  claim.claim = "No controller's range exceeds the recovery bound at the same voltage limit";
  claim.paper = "-";
  claim.ours =
      c.beats_bound.empty() ? "none exceeds it" : fmt::format("{} exceed it", c.beats_bound.size());
  claim.settings = "the table 'Every controller against the recovery bound'";
  claim.verdict = c.beats_bound.empty()
                      ? "every range is at most the bound plus both bisections' resolutions"
                      : "exceeded (a local NLP optimum or a controller beyond the limit): " +
                            fmt::format("{}", fmt::join(c.beats_bound, "; "));
  claim.outcome = ClaimOutcome::kOursOnly;
  claim.figures = {"bound_comparison"};
  rep.claims.push_back(std::move(claim));
  return c.rows;
}

// Issue 20, item 3: NFOC's own freedom (the SDC blend alpha and a Q(x) schedule) searched for the
// largest range at each limit, against the bounds just computed.
void MeasureSdcFamilies(ReproduceReport& rep, const ReproduceOptions& o,
                        const std::vector<BoundComparisonRow>& bounds) {
  SdcSearchOptions so;
  so.threads = o.threads;
  so.range_resolution_deg = o.quick ? 1.0 : 0.1;
  so.range_scan_step_deg = o.quick ? 5.0 : 2.5;
  so.basin_pitch_points = so.basin_rate_points = o.quick ? 21 : 41;
  const auto t0 = std::chrono::steady_clock::now();
  const SdcSearch s = SearchSdcFamilies(so, bounds);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const std::string problem = WriteSdcSearch(s, o.out_dir);
  if (problem.empty()) {
    for (const char* f : {"sdc_search.png", "sdc_search.svg"}) rep.figures.push_back(f);
    if (s.paper_basin)
      for (const char* f : {"sdc_basins.png", "sdc_basins.svg"}) rep.figures.push_back(f);
  } else {
    rep.warnings.push_back("sdc_search: " + problem);
  }
  ReportTable t;
  t.id = "sdc";
  t.title = "SDC choices against the bound: how much of the gap NFOC's own freedom closes";
  std::string alphas;
  for (double a : so.alphas) alphas += fmt::format("{}{:g}", alphas.empty() ? "" : ", ", a);
  std::string schedules;
  for (const TwrQSchedule& q : so.q_schedules)
    schedules +=
        fmt::format("{}({:g}, {:g})", schedules.empty() ? "" : ", ", q.balance_gain, q.wheel_gain);
  t.note = fmt::format(
      "NFOC's A(x) blends the two factorisations of Eq. (3) (`--sdc alpha:A`: the share A of the "
      "centripetal terms x4^2 sin x3 in the pitch-rate column as printed, 1 - A in the pitch "
      "column); alpha in {{{}}} with Q constant, then at each limit's best alpha the Q(x) "
      "schedules "
      "(balance gain B, wheel gain W) in {{{}}} (`--q-schedule B,W`: q33, q44 times 1 + B x3^2, "
      "q11, q22, q55 times 1 + W x3^2). Ranges: `nfoc range --sdc ... --q-schedule ...` at dt "
      "{:g} s, resolution {:g} deg, scan every {:g} deg to {:g} deg; under a limit Q_c's {} "
      "reading (the printed one winds x6 up and costs 19-87 times as much per range, BENCHMARKS.md "
      "section 2). Gap closed "
      "= (best - paper's) / (bound - paper's); against a bound that is only a lower estimate "
      "(unlimited: every pitch to the search's end recoverable) it is an upper estimate. This "
      "section took {:.0f} s.",
      alphas, schedules, so.dt, so.range_resolution_deg, so.range_scan_step_deg, so.range_hi_deg,
      ToString(so.qc), seconds);
  t.header = {"lambda", "bound",         "paper's SDC", "range by alpha (Q constant)",
              "best",   "best's choice", "gap closed"};
  t.figures = {"sdc_search"};
  if (s.paper_basin) t.figures.push_back("sdc_basins");
  for (const SdcSearchRow& r : s.rows) {
    std::string by_alpha;
    for (const SdcCandidate& c : r.alphas)
      by_alpha += fmt::format("{}{:g}: {}", by_alpha.empty() ? "" : "; ", c.sdc.alpha,
                              Deg(c.range.last_stable_deg));
    const bool lower = r.bound_is_lower_estimate;
    t.rows.push_back(
        {r.lambda_V ? fmt::format("{:g} V", *r.lambda_V) : "unlimited",
         r.bound_deg ? fmt::format("{}{:.2f} deg", lower ? ">= " : "", *r.bound_deg) : "none",
         Deg(r.paper.range.last_stable_deg), by_alpha, Deg(r.best.range.last_stable_deg),
         r.best.Describe(),
         r.gap_closed ? fmt::format("{}{:.0f} %", lower ? "<= " : "", 100.0 * *r.gap_closed)
                      : "-"});
  }
  rep.tables.push_back(std::move(t));

  // One line for the claims table: what the freedom buys at each limit, and that the best
  // choice, like every controller, stays below the bound.
  Claim claim;
  claim.id = "sdc-gap";
  claim.section = "issue 20";
  claim.claim = "Share of the gap to the recovery bound closed by NFOC's best SDC and Q(x)";
  claim.paper = "- (the paper uses one SDC)";
  std::vector<std::string> parts, beyond;
  for (const SdcSearchRow& r : s.rows) {
    const std::string where = r.lambda_V ? fmt::format("{:g} V", *r.lambda_V) : "unlimited";
    parts.push_back(fmt::format(
        "{} {} -> {}{}", where, Deg(r.paper.range.last_stable_deg),
        Deg(r.best.range.last_stable_deg),
        r.gap_closed ? fmt::format(" ({}{:.0f} %)", r.bound_is_lower_estimate ? "<= " : "",
                                   100.0 * *r.gap_closed)
                     : std::string()));
    if (r.bound_deg && !r.bound_is_lower_estimate && r.best.range.last_stable_deg &&
        *r.best.range.last_stable_deg >
            *r.bound_deg + so.range_resolution_deg + BoundComparisonOptions{}.bound_resolution_deg)
      beyond.push_back(where);
  }
  claim.ours = fmt::format("{}", fmt::join(parts, "; "));
  claim.settings = "the table 'SDC choices against the bound'";
  claim.verdict = beyond.empty()
                      ? "ours only; every best choice stays below the bound"
                      : fmt::format(
                            "the best choice exceeds the bound at {}: a wrong bound (a local NLP "
                            "optimum) or a controller beyond the limit",
                            fmt::join(beyond, ", "));
  claim.outcome = ClaimOutcome::kOursOnly;
  claim.figures = {"sdc_search"};
  if (s.paper_basin) claim.figures.push_back("sdc_basins");
  rep.claims.push_back(std::move(claim));
}

}  // namespace

ReproduceReport ReproducePaper(const ReproduceOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec) throw InputError("--out", fmt::format("cannot create '{}': {}", o.out_dir, ec.message()));
  ReproduceReport rep;
  auto lap_start = t0;
  auto lap = [&](std::string name) {
    const auto now = std::chrono::steady_clock::now();
    rep.section_seconds.emplace_back(std::move(name),
                                     std::chrono::duration<double>(now - lap_start).count());
    lap_start = now;
  };
  FigureWriter fig(o.out_dir, rep);
  // Read first: a malformed file should stop the run before its minutes of work.
  const std::vector<RecordedLadder> recorded =
      o.recorded_dir.empty() ? std::vector<RecordedLadder>{}
                             : GroupRecordedLadders(ReadRecordedRanges(o.recorded_dir));
  const TwrModel model(Ev3Spec().Resolve());
  const auto nfoc = Scenario(ControllerKind::kNfoc);
  const auto loc = Scenario(ControllerKind::kLoc);

  // Gains: Section 4.2 and Table 4.1.
  {
    CareSummary why;
    auto e = TwrExperiment::Build(loc, &why);
    const Eigen::RowVectorXd K = e->controller().gain().row(0);
    Claim c{"gains-loc",
            "Sec. 4.2",
            "LOC gain K_l",
            "[-1.391, -1.449, -59.848, -7.168, -0.5]",
            fmt::format("[{:.3f}]", fmt::join(K.data(), K.data() + K.size(), ", ")),
            "LQR on Eq. (4), Q = diag{20,1,1,1,5}, R = 10 I, ev3 parameters",
            ""};
    const double printed[] = {-1.391, -1.449, -59.848, -7.168, -0.5};
    bool ok = true;
    for (int i = 0; i < 5; ++i) ok = ok && std::abs(K(i) - printed[i]) <= 5e-4;
    c.verdict = ok ? "matches to every printed digit" : "differs";
    c.outcome = ok ? ClaimOutcome::kMatches : ClaimOutcome::kDiffers;
    if (!ok) c.reason = "an entry differs from the printed one by more than 5e-4";
    rep.claims.push_back(c);
    const double table[6][2] = {{-59.848, -7.168}, {-59.852, -7.169}, {-59.867, -7.171},
                                {-59.891, -7.175}, {-59.925, -7.180}, {-59.968, -7.187}};
    NfocController ctl(model, TwrWeights{}.Q.asDiagonal(), TwrWeights{}.R.asDiagonal());
    std::string ours, paper;
    bool all = true;
    for (int d = 0; d <= 5; ++d) {
      Eigen::VectorXd x = Eigen::VectorXd::Zero(5);
      x(2) = d * kDegToRad;
      ctl.UpdateGain(x);
      const auto& Kn = ctl.gain();
      ours += fmt::format("{}{} deg: [{:.3f}, {:.3f}]", d ? "; " : "", d, Kn(0, 2), Kn(0, 3));
      paper +=
          fmt::format("{}{} deg: [{:.3f}, {:.3f}]", d ? "; " : "", d, table[d][0], table[d][1]);
      all = all && std::abs(Kn(0, 2) - table[d][0]) <= 5e-4 &&
            std::abs(Kn(0, 3) - table[d][1]) <= 5e-4 && std::abs(Kn(0, 0) + 1.391) <= 5e-4 &&
            std::abs(Kn(0, 1) + 1.449) <= 5e-4 && std::abs(Kn(0, 4) + 0.5) <= 5e-4;
    }
    // Table 4.1 as a figure: our K3(x3), K4(x3) as curves, the printed rows as points.
    std::string curve = "# x3_deg,K3,K4\n", points = "# x3_deg,K3,K4 (Table 4.1, both signs)\n";
    for (int i = -100; i <= 100; ++i) {
      Eigen::VectorXd x = Eigen::VectorXd::Zero(5);
      x(2) = 0.1 * i * kDegToRad;
      ctl.UpdateGain(x);
      curve += fmt::format("{:.1f},{:.6f},{:.6f}\n", 0.1 * i, ctl.gain()(0, 2), ctl.gain()(0, 3));
    }
    for (int d = -5; d <= 5; ++d)
      points += fmt::format("{},{},{}\n", d, table[std::abs(d)][0], table[std::abs(d)][1]);
    fig.Data("table41_ours.csv", curve);
    fig.Data("table41_paper.csv", points);
    std::string body =
        "set datafile separator ','\nset grid\nset key bottom center\nset xlabel 'x_3 [deg]'\n";
    body +=
        "set multiplot layout 1,2 title 'Table 4.1: NFOC gains K_n(x) at x = (0, 0, x_3, 0, 0)'\n";
    for (int col : {2, 3})
      body += fmt::format(
          "set ylabel 'K_{}'\nplot 'table41_ours.csv' using 1:{} with lines lw 2 title 'ours', "
          "'table41_paper.csv' using 1:{} with points pt 7 ps 1.2 title 'paper (Table 4.1)'\n",
          col + 1, col, col);
    body += "unset multiplot\n";
    fig.Render(body, "table41", 1000, 450);
    rep.claims.push_back(
        {"gains-table41", "Table 4.1",
         "NFOC gains K_n(x) for x3 = 0..5 deg (K3, K4 shown; K1, K2, K5 = -1.391, -1.449, -0.5)",
         paper, ours, "CARE on A(x), B(x) of Eq. (3) frozen at x = (0, 0, x3, 0, 0)",
         all ? "matches to every printed digit" : "differs"});
    rep.claims.back().outcome = all ? ClaimOutcome::kMatches : ClaimOutcome::kDiffers;
    if (!all) rep.claims.back().reason = "an entry differs from the printed one by more than 5e-4";
    rep.claims.back().figures = {"table41"};
  }

  lap("gains");

  // Time series and peaks (Section 4.2).
  const double fine = 1e-4;
  {
    const TwrRunResult r60 = RunOne(nfoc, 60.0, 1e-3);
    rep.claims.push_back(Peak("peak-v-60", "Sec. 4.2", "NFOC from 60 deg: peak voltage", 110,
                              r60.metrics.peak_voltage_V, "V", "dt = 1e-3 s, RK4"));
    rep.claims.push_back(Peak("peak-rate-60", "Sec. 4.2", "NFOC from 60 deg: peak |pitch rate|",
                              1500, r60.metrics.peak_pitch_rate_deg_s, "deg/s",
                              "dt = 1e-3 s, RK4"));
    rep.claims[rep.claims.size() - 2].figures = {"fig04"};  // Figure 4 has the 60 deg run
    rep.claims.back().figures = {"fig04"};
    const TwrRunResult r87 = RunOne(nfoc, 87.2, fine);
    rep.claims.push_back(Peak("peak-v-87", "Sec. 4.2", "NFOC from 87.2 deg: peak voltage", 750,
                              r87.metrics.peak_voltage_V, "V",
                              fmt::format("dt = {:g} s, RK4; {}", fine, r87.verdict)));
    rep.claims.back().figures = {"fig06"};
    Claim rate =
        Peak("peak-rate-87", "Sec. 4.2", "NFOC from 87.2 deg: peak |pitch rate| (> 9000)", 9000,
             r87.metrics.peak_pitch_rate_deg_s, "deg/s", fmt::format("dt = {:g} s, RK4", fine));
    rate.paper = "> 9000 deg/s";
    rate.verdict =
        r87.metrics.peak_pitch_rate_deg_s > 9000 ? "matches (above 9000)" : "differs: below 9000";
    rate.outcome =
        r87.metrics.peak_pitch_rate_deg_s > 9000 ? ClaimOutcome::kMatches : ClaimOutcome::kDiffers;
    rate.reason = rate.outcome == ClaimOutcome::kMatches ? "" : rate.ours + ", below 9000 deg/s";
    rate.figures = {"fig06"};
    rep.claims.push_back(rate);
    fig.TimeSeries("fig06", "Figure 6: NFOC from x3 = 87.2 deg", {{"NFOC", r87}});
    const TwrRunResult r873 = RunOne(nfoc, 87.3, fine);
    fig.TimeSeries("fig08",
                   fmt::format("Figure 8: NFOC from 87.3 deg (paper: unstable; ours: {})",
                               r873.stable ? "stable" : "unstable"),
                   {{"NFOC", r873}});
    std::vector<Series> fig4;
    for (double p : {10.0, 30.0, 45.0, 60.0, 75.0})
      fig4.push_back({fmt::format("x3(0) = {:g} deg", p), RunOne(nfoc, p, fine)});
    fig.TimeSeries("fig04", "Figure 4: NFOC from varying initial x3", fig4);
    const TwrRunResult tn = RunOne(nfoc, 0.0, 1e-3, 360.0), tl = RunOne(loc, 0.0, 1e-3, 360.0);
    fig.Single("fig03", "Figure 3: tracking x1 -> 2 pi", "x_1 [deg]", 2,
               {{"NFOC", tn}, {"LOC", tl}});
    Claim track{"tracking",
                "Sec. 4.2, Fig. 3",
                "NFOC tracks x1 -> 360 deg, settling in ~8 s",
                "~8 s",
                tn.metrics.theta_settling_time_s
                    ? fmt::format("{:.1f} s", *tn.metrics.theta_settling_time_s)
                    : "not settled",
                "dt = 1e-3 s; settling = last time |x1 - r| exceeds 2 % of its peak",
                ""};
    const bool settled_near_8 =
        tn.metrics.theta_settling_time_s && std::abs(*tn.metrics.theta_settling_time_s - 8) <= 1.5;
    track.verdict = settled_near_8 ? "matches the approximate value"
                                   : "differs (the paper does not define its settling band)";
    track.outcome = settled_near_8 ? ClaimOutcome::kMatches : ClaimOutcome::kDiffers;
    if (!settled_near_8)
      track.reason = track.ours + " against the paper's ~8 s; it does not define its settling band";
    track.figures = {"fig03"};
    rep.claims.push_back(track);
    fig.TimeSeries("fig11", "Figure 11: LOC and NFOC from 5 deg",
                   {{"NFOC", RunOne(nfoc, 5, 1e-3)}, {"LOC", RunOne(loc, 5, 1e-3)}});
    fig.TimeSeries("fig12", "Figure 12: LOC and NFOC from 65.7 deg",
                   {{"NFOC", RunOne(nfoc, 65.7, fine)}, {"LOC", RunOne(loc, 65.7, fine)}});
    fig.TimeSeries("fig13", "Figure 13: LOC from 65.8 deg", {{"LOC", RunOne(loc, 65.8, fine)}});
    fig.TimeSeries("fig14", "Figure 14: NFOC from 65.8 deg", {{"NFOC", RunOne(nfoc, 65.8, fine)}});
  }

  lap("Section 4.2's runs");

  // Saturated and uncertain runs (Section 4.3). RK4 needs dt < ~4e-4 s here: the augmented loop
  // has a pole near -sqrt(q66 / R_a) ~ -6.8e3 rad/s.
  const double sat_dt = 1e-4;
  const auto nfoc48 = Scenario(ControllerKind::kNfoc, kMaxonEc60Volts);
  const auto nfoc48e = Scenario(ControllerKind::kNfoc, kMaxonEc60Volts, SaturationModel::kAugmented,
                                QcReading::kEnergy);
  const auto loc48 = Scenario(ControllerKind::kLoc, kMaxonEc60Volts);
  const auto loc48c = Scenario(ControllerKind::kLoc, kMaxonEc60Volts, SaturationModel::kClip);
  const auto nfoc48u = Scenario(ControllerKind::kNfoc, kMaxonEc60Volts, SaturationModel::kAugmented,
                                QcReading::kPrinted, true);
  const auto loc48u = Scenario(ControllerKind::kLoc, kMaxonEc60Volts, SaturationModel::kAugmented,
                               QcReading::kPrinted, true);
  // Where double cannot certify an update NFOC raises the MPFR precision; the cost of an update
  // grows with it, so the report caps it below the library's default to keep its budget, and
  // --quick lower still (their runs stop earlier, saying so).
  const int figure_cap = o.quick ? 512 : 4096;
  auto capped = [](TwrScenario s, int bits) {
    s.precision.max_bits = bits;
    return s;
  };
  const auto nfoc48f = capped(nfoc48, figure_cap), nfoc48uf = capped(nfoc48u, figure_cap);
  // Figure 19's run, and the 60 deg one, traced: log10|x6| and the precision of each update.
  // With Figures 20-22's runs, side by side: the windup runs are the long ones.
  const std::array<double, 2> windup_pitch = {88.0, 60.0};
  std::vector<Series> windup_runs(windup_pitch.size());
  std::vector<std::vector<int>> windup_bits(windup_pitch.size());
  std::array<TwrRunResult, 5> later;  // Figure 20's NFOC and LOC, 21's, then 22's NFOC
  {
    auto traced = [&](std::size_t i) {
      CareSummary why;
      auto e = TwrExperiment::Build(nfoc48f, &why);
      if (!e) throw InputError("design", why.BriefReport());
      PrecisionTrace trace(e->controller());
      TwrRunOptions ro;
      ro.pitch_deg = windup_pitch[i];
      ro.sim.dt = sat_dt;
      windup_runs[i] = {fmt::format("NFOC 48 V from {:g} deg", windup_pitch[i]),
                        RunTwr(e->plant(), trace, ro)};
      windup_bits[i] = trace.bits;
    };
    const std::array<std::pair<const TwrScenario*, double>, 5> runs = {
        {{&nfoc48f, 56.3}, {&loc48, 56.3}, {&nfoc48uf, 36.4}, {&loc48u, 36.4}, {&nfoc48uf, 77.6}}};
    ParallelOptions side;
    side.threads = o.threads;
    // The longest first, so that they do not end up last on one worker.
    const std::array<std::size_t, 7> order = {0, 6, 1, 2, 3, 4, 5};
    ParallelFor(
        order.size(),
        [&](std::size_t k, unsigned) {
          const std::size_t j = order[k];
          if (j < windup_pitch.size())
            traced(j);
          else
            later[j - 2] = RunOne(*runs[j - 2].first, runs[j - 2].second, sat_dt);
        },
        side);
  }
  fig.TimeSeries("fig19", "Figure 19: NFOC at 48 V from 88.0 deg (Q_c printed)",
                 {{"NFOC 48 V", windup_runs[0].run}});
  {
    std::string body = "set datafile separator ','\nset grid\nset key top right\n";
    body +=
        "set multiplot layout 2,1 title 'Beside Figure 19: the windup of x6 and the precision "
        "that followed it (48 V, Q_c printed, dt = 1e-4 s)'\nset xrange [0:0.6]\n";
    for (std::size_t i = 0; i < windup_runs.size(); ++i)
      fig.Data(fmt::format("fig19x6_{}.csv", i), WindupCsv(windup_runs[i].run, windup_bits[i]));
    for (int col : {2, 3}) {
      body += fmt::format("set xlabel 't [s]'\nset ylabel '{}'\nplot ",
                          col == 2 ? "log10 |x_6|" : "working precision [bits] (53 = double)");
      for (std::size_t i = 0; i < windup_runs.size(); ++i)
        body +=
            fmt::format("{}'fig19x6_{}.csv' using 1:{} with {} lw 1.5 title {}", i ? ", " : "", i,
                        col, col == 2 ? "lines" : "steps", GnuplotQuote(Legend(windup_runs[i])));
      body += "\n";
    }
    body += "unset multiplot\n";
    fig.Render(body, "fig19x6", 1000, 700);
  }
  lap("Section 4.3's runs");
  // How much the windup's path owes to the step and to the precision, from 60 deg (where it
  // recovers): the control is held over each RK4 step, an O(dt) error that the windup's rates
  // (log|x6| changes at some 2000 /s) make visible; the adaptive integrator evaluates the control
  // law continuously, the paper's continuous-time loop.
  {
    const double duration = 1.5;
    const std::vector<double> steps =
        o.quick ? std::vector<double>{2.5e-4, 1e-4, 5e-5}
                : std::vector<double>{2.5e-4, 1e-4, 5e-5, 2.5e-5, 1.25e-5};
    auto run = [&](const TwrScenario& s, double dt, Integrator integrator) {
      CareSummary why;
      auto e = TwrExperiment::Build(s, &why);
      if (!e) throw InputError("design", why.BriefReport());
      TwrRunOptions ro;
      ro.pitch_deg = 60.0;
      ro.sim.dt = dt;
      ro.sim.duration = duration;
      ro.sim.integrator = integrator;
      return e->Run(ro);
    };
    // The default precision cap: from 60 deg the windup needs some 640 bits at most.
    std::vector<Series> ladder;
    std::vector<std::string> names;
    for (double dt : steps) {
      ladder.push_back({fmt::format("RK4, dt = {:g} s", dt), {}});
      names.push_back(fmt::format("dt {:g}", dt));
    }
    if (!o.quick) {
      ladder.push_back({"adaptive (control evaluated continuously)", {}});
      names.push_back("adaptive");
    }
    // The same run at a fixed precision far above what auto chooses, against auto, both with
    // the certificate's residual bound at 1e-16: rounding's share. Newton stops once the bound
    // holds, so at the default 1e-12 each P also carries an error of that size, which depends
    // on the start: the ladder's own run against the tight auto one is that share.
    constexpr double kTightResidual = 1e-16;
    TwrScenario fixed = nfoc48, tight = nfoc48;
    fixed.precision.mode = PrecisionMode::kFixed;
    fixed.precision.bits = o.quick ? 512 : 1024;
    fixed.precision.residual_tolerance = kTightResidual;
    tight.precision.residual_tolerance = kTightResidual;
    const double rounding_dt = o.quick ? 2.5e-4 : 1e-4;
    TwrRunResult at_fixed, at_tight;
    // Independent runs, each on its own experiment: side by side, the same results.
    ParallelOptions side;
    side.threads = o.threads;
    ParallelFor(
        ladder.size() + 2,
        [&](std::size_t i, unsigned) {
          if (i == ladder.size())
            at_fixed = run(fixed, rounding_dt, Integrator::kRk4);
          else if (i == ladder.size() + 1)
            at_tight = run(tight, rounding_dt, Integrator::kRk4);
          else if (i < steps.size())
            ladder[i].run = run(nfoc48, steps[i], Integrator::kRk4);
          else
            ladder[i].run = run(nfoc48, 1e-4, Integrator::kAdaptive);
        },
        side);
    // Largest |psi_a - psi_b| over the samples both runs have (a's grid is a multiple of b's).
    auto max_pitch_difference = [](const TwrRunResult& a, const TwrRunResult& b) {
      const Trajectory &ta = a.sim.trajectory, &tb = b.sim.trajectory;
      double worst = 0.0;
      if (ta.size() < 2 || tb.size() < 2) return std::numeric_limits<double>::quiet_NaN();
      const double ratio = (ta.t(1) - ta.t(0)) / (tb.t(1) - tb.t(0));
      for (Eigen::Index i = 0; i < ta.size(); ++i) {
        const auto j = static_cast<Eigen::Index>(std::lround(static_cast<double>(i) * ratio));
        if (j >= tb.size()) break;
        worst = std::max(worst, std::abs(ta.x(2, i) - tb.x(2, j)));
      }
      return worst * kRadToDeg;
    };
    std::string diffs;
    std::vector<double> rk4_diffs;  // between successive RK4 rungs
    bool all_stable = true;
    for (std::size_t i = 0; i < ladder.size(); ++i) {
      all_stable = all_stable && ladder[i].run.stable;
      if (i == 0) continue;
      const double d = max_pitch_difference(ladder[i - 1].run, ladder[i].run);
      if (i < steps.size()) rk4_diffs.push_back(d);
      diffs += fmt::format("{}{} vs {}: {:.3g} deg", i > 1 ? ", " : "", names[i - 1], names[i], d);
    }
    // Under an error C h, successive differences shrink by (h0 - h1) / (h1 - h2): 3 from
    // 2.5e-4, 1e-4, 5e-5, then 2 per halving. Within a factor 2 of that counts as first order.
    std::vector<std::string> ratios;
    bool first_order = rk4_diffs.size() >= 2;
    for (std::size_t i = 1; i < rk4_diffs.size(); ++i) {
      const double q = rk4_diffs[i - 1] / rk4_diffs[i];
      const double expected = (steps[i - 1] - steps[i]) / (steps[i] - steps[i + 1]);
      ratios.push_back(fmt::format("{:.2f} (first order: {:.2f})", q, expected));
      first_order = first_order && q > 0.5 * expected && q < 2.0 * expected;
    }
    const auto same_dt = std::find_if(ladder.begin(), ladder.end(), [&](const Series& x) {
      return x.run.sim.trajectory.size() > 1 &&
             std::abs(x.run.sim.trajectory.t(1) - rounding_dt) < 1e-12;
    });
    const double rounding = max_pitch_difference(at_tight, at_fixed);
    const double tolerance = same_dt == ladder.end() ? std::numeric_limits<double>::quiet_NaN()
                                                     : max_pitch_difference(same_dt->run, at_tight);
    // How far each RK4 rung is from resolving x6's own motion (RunNumerics::max_x6_step).
    // Its change over a step is a dt, so the largest a = -w / x6 a rung saw is that over dt.
    std::vector<std::string> x6_steps;
    double peak_rate = 0.0;
    for (std::size_t i = 0; i < steps.size(); ++i)
      if (const auto m = ladder[i].run.numerics().max_x6_step) {
        x6_steps.push_back(fmt::format("{:.0f} % at {:g} s", 100.0 * *m, steps[i]));
        peak_rate = std::max(peak_rate, *m / steps[i]);
      }
    std::vector<Series> shown = ladder;
    fig.TimeSeries("fig19dt", "Beside Figure 19: NFOC at 48 V from 60 deg at several steps", shown);
    Claim c;
    c.id = "windup-step";
    c.section = "beside Sec. 4.3";
    c.claim =
        "The windup's path is the algorithm's, not the step's or the rounding's (the paper gives "
        "no step)";
    c.paper = "not stated";
    c.ours = fmt::format(
        "from 60 deg, the largest pitch difference over {:g} s: {}; at dt {:g}, auto precision "
        "against a fixed {} bits, both certified to a relative residual of {:g}: {:.3g} deg "
        "(rounding); the default bound 1e-12 against {:g}, both auto: {:.3g} deg; every run {}; "
        "x6's largest change in one held step {} (resolved at {:.0f} % or less)",
        duration, diffs, rounding_dt, fixed.precision.bits, kTightResidual, rounding,
        kTightResidual, tolerance, all_stable ? "stable" : "NOT all stable (see the figure)",
        fmt::join(x6_steps, ", "), 100.0 * kResolvedX6Step);
    c.settings = fmt::format("{}; RK4 steps {}{}", nfoc48.Describe(), fmt::join(steps, ", "),
                             o.quick ? "" : ", and the adaptive integrator (outputs every 1e-4 s)");
    const bool rounding_negligible = rounding < 1e-6;
    c.verdict = fmt::format(
        "ours: the rounding's share is {} ({:.3g} deg), the certificate's bound's {:.3g} deg (each "
        "P is certified only to it, from starts that differ between runs). Holding the control "
        "over a step is a first-order error; the differences between successive steps shrink "
        "by {} per rung{}. x6' = w with w = -a x6 + ..., a up to {:.2g} /s here: the held step "
        "multiplies x6 by 1 - a dt where the loop itself multiplies it by exp(-a dt), so the "
        "step resolves the windup only once a dt is small (from 60 deg the peak |x6| is 1e64 at "
        "2.5e-4 s and 1e76 at 7.8e-6 s, BENCHMARKS.md section 4). The ranges count outcomes "
        "(stable or not), and their step ladders settle those",
        rounding_negligible ? "negligible" : "NOT negligible", rounding, tolerance,
        fmt::join(ratios, ", "),
        first_order ? ", close to a first-order error's" : ", NOT as a first-order error would",
        peak_rate);
    c.reason = first_order ? "the path through the windup converges in dt only at first order"
                           : "the path through the windup does not converge in dt as expected";
    c.outcome = ClaimOutcome::kOursOnly;
    c.figures = {"fig19dt", "fig19x6"};
    rep.claims.push_back(std::move(c));
  }
  lap("the windup's step ladder");
  fig.TimeSeries("fig20", "Figure 20: LOC and NFOC at 48 V from 56.3 deg",
                 {{"NFOC 48 V", later[0]}, {"LOC 48 V (augmented)", later[1]}});
  fig.TimeSeries("fig21", "Figure 21: uncertain robot at 48 V from 36.4 deg",
                 {{"NFOC", later[2]}, {"LOC (augmented)", later[3]}});
  fig.TimeSeries("fig22", "Figure 22: uncertain robot, NFOC at 48 V from 77.6 deg",
                 {{"NFOC", later[4]}});

  // The range searches through the windup: one step, the coarsest RK4 stays stable at (not
  // the coarsest free of the held step's overshoot in the unwinding, which the note says), and
  // a lower precision cap than the figures', so that a search of some 40 runs fits the budget.
  const int range_cap = o.quick ? 256 : 1024;
  const auto peak_x6 = [&](std::size_t i) {
    const auto& p = windup_runs[i].run.metrics.peak_abs_x6;
    return p ? p->Format(1) : std::string("?");
  };
  const std::string windup = fmt::format(
      "Under Q_c as printed x6 winds up far past the voltage limit (to {} from 60 deg, {} from "
      "88 deg before the figure's {}-bit cap, see the figure beside Figure 19; past double's "
      "range the run goes on in exact scaled coordinates); where double cannot certify an "
      "update the run goes on in MPFR at the precision its certificate needs, about 7 bits per "
      "decade of x6. This search caps that at {} bits and runs at dt = 2.5e-4 s only, so a "
      "failure may be that cap rather than the robot, unless the robot is past saving where the "
      "cap stops it: then a fall certificate proves that no voltage history within the limit "
      "keeps it within 135 deg, and the failure is the fall (with a 16384-bit cap the "
      "nominal range at this step is 70.1 deg, its first failure at 70.2 deg such a fall; at "
      "1.25e-4 s it is 71.6 deg, its first failure the cap again, and at 6.25e-5 s 71.3, 71.5 "
      "and 71.6 deg fail, the cap with the robot falling; the uncertain robot's 63.3 deg at 2.5e-4 "
      "s is "
      "63.9 deg at 1.25e-4 s: not converged in the step, README). At 2.5e-4 s the unwinding is "
      "the step's "
      "too: where dt |w / x6| > 1 the held step takes x6 past zero, and it chatters at +-48 V "
      "for the whole unwinding (from 69.8 deg, three windups and settled at 3.6 s; at 1e-4 s "
      "two, no chatter, settled at 1.5 s); `nfoc range --controller nfoc --saturation 48 --dt "
      "1e-4` (README) runs it with the default cap",
      peak_x6(1), peak_x6(0), figure_cap, range_cap);
  const std::vector<RangeClaim> ranges = {
      {"range-nfoc", "Sec. 4.2", "NFOC stabilisation range", 87.2, nfoc, 1e-3,
       "The paper states neither its step nor its criterion; the range grows as the step shrinks"},
      {"range-loc", "Sec. 4.2", "LOC stabilisation range", 65.7, loc, 1e-3, ""},
      {"range-nfoc-48", "Sec. 4.3", "NFOC range at 48 V (Q_c printed)", 88.0,
       capped(nfoc48, range_cap), 2.5e-4, windup, true},
      {"range-nfoc-48-energy", "Sec. 4.3", "NFOC range at 48 V (Q_c energy reading)", 88.0, nfoc48e,
       2.5e-4,
       "The energy reading q66 = 2 R11 phi^2/x6^2 is ours (reading-notes item 7), offered beside "
       "the printed one"},
      {"range-loc-48", "Sec. 4.3", "LOC range at 48 V (augmented reading)", 56.3, loc48, 2.5e-4,
       ""},
      {"range-loc-48-clip", "Sec. 4.3", "LOC range at 48 V (clipped reading)", 56.3, loc48c, 2.5e-4,
       ""},
      {"range-loc-48-uncertain", "Sec. 4.3, Fig. 21", "LOC range at 48 V, uncertain robot", 36.4,
       loc48u, 2.5e-4, ""},
      {"range-nfoc-48-uncertain", "Sec. 4.3, Fig. 22",
       "NFOC range at 48 V, uncertain robot (text 77.6, caption 76.6)", 77.6,
       capped(nfoc48u, range_cap), 2.5e-4, windup, true},
  };
  // Bisection keeps only one probe busy most of the time (an unstable probe ends early), so
  // the searches themselves run side by side, one worker each; each search's answer does not
  // depend on its thread count, so neither does the report.
  std::vector<Claim> range_claims(ranges.size());
  ReproduceOptions one = o;
  one.threads = 1;
  ParallelOptions outer;
  outer.threads = o.threads;
  outer.progress_label = "ranges";
  ParallelFor(
      ranges.size(),
      [&](std::size_t i, unsigned) { range_claims[i] = MeasureRange(ranges[i], one); }, outer);
  if (!o.recorded_dir.empty()) {
    AttachRecordedLadders(ranges, range_claims, recorded, rep.warnings);
    rep.tables.push_back(RecordedLaddersTable(recorded, o.recorded_dir));
  }
  rep.claims.insert(rep.claims.end(), range_claims.begin(), range_claims.end());
  lap("range searches");
  // Right after the uncertain-robot ranges: each run in parallel inside, so one after the other.
  rep.claims.push_back(MeasureMonteCarlo(ControllerKind::kLoc, 36.4, o));
  rep.claims.push_back(MeasureMonteCarlo(ControllerKind::kNfoc, 77.6, o));
  lap("Monte Carlo");
  const std::vector<BoundComparisonRow> bounds = MeasureAgainstBound(rep, o);
  lap("bound comparison");
  MeasureSdcFamilies(rep, o, bounds);
  lap("SDC search");
  {
    internal::RealEv3Section ev3 = internal::MeasureRealEv3(o);
    rep.claims.insert(rep.claims.end(), ev3.claims.begin(), ev3.claims.end());
    for (const auto& d : ev3.data) fig.Data(d.name, d.contents);
    for (const auto& f : ev3.figures) fig.Render(f.gnuplot, f.name, f.width, f.height);
  }

  lap("real EV3");
  for (const auto& extra : o.extra_figures)
    for (const auto& f : extra(o.out_dir)) rep.figures.push_back(f);
  for (const auto& extra : o.extra_claims)
    for (auto& c : extra()) rep.claims.push_back(std::move(c));
  if (!o.extra_figures.empty() || !o.extra_claims.empty()) lap("the caller's figures");

  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  WriteReport(o.out_dir, MakeReportInput(rep, o.quick));
  return rep;
}

}  // namespace nfoc
