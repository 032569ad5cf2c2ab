#include "nfoc/experiments/paper_reproduction.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"
#include "nfoc/experiments/monte_carlo.hpp"
#include "nfoc/experiments/range_search.hpp"
#include "nfoc/experiments/twr_scenario.hpp"
#include "nfoc/io/csv.hpp"
#include "nfoc/io/gnuplot.hpp"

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
  if (s.run.sim.status != RunStatus::kCompleted)
    return fmt::format(
        "{} (stopped at {:.3g} s: {})", s.label, s.run.sim.stop_time,
        s.run.sim.status == RunStatus::kControlFailed ? "no Riccati solution" : "diverged");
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
};

Claim MeasureRange(const RangeClaim& rc, const ReproduceOptions& o) {
  RangeSearchOptions search;
  search.resolution_deg = o.quick ? 0.1 : 0.01;
  search.scan_step_deg = 2.5;
  search.parallel.threads = o.threads;
  // No per-search progress line: searches run side by side under one progress line.
  StepLadderOptions ladder;
  ladder.first_dt = rc.first_dt;
  ladder.min_dt = o.quick ? rc.first_dt / 2 : rc.first_dt / 16;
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
  if (!fin.range.last_stable_deg) {
    c.verdict = "not reproduced: unstable from the smallest angle searched";
  } else {
    const double diff = *fin.range.last_stable_deg - rc.paper_deg;
    c.verdict = std::abs(diff) <= 0.1 + 1e-9 ? "matches (within 0.1 deg)"
                                             : fmt::format("differs by {:+.2f} deg", diff);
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
  return c;
}

std::string Escape(const std::string& s) {
  std::string o;
  for (char ch : s) {
    if (ch == '<')
      o += "&lt;";
    else if (ch == '>')
      o += "&gt;";
    else if (ch == '&')
      o += "&amp;";
    else
      o += ch;
  }
  return o;
}

void WriteReport(const ReproduceOptions& o, const ReproduceReport& rep) {
  // Figures in the paper's order (fig02 ... fig22, then table41), whatever order drew them.
  std::vector<std::string> figures = rep.figures;
  std::sort(figures.begin(), figures.end());
  std::string md = "# nfoc: the paper's claims, re-measured\n\n";
  md += fmt::format(
      "Generated by `nfoc reproduce{}` in {:.0f} s. Every value in the *ours* column "
      "was measured by this run; the settings column says how.\n\n",
      o.quick ? " --quick" : "", rep.seconds);
  md +=
      "Stability criterion (one for every controller): the run reaches 10 s with finite states, "
      "|psi| never above 135 deg, and at 10 s |psi| < 1 deg and |psi_dot| < 5 deg/s.\n\n";
  md += "| claim | paper | ours | verdict | settings |\n|---|---|---|---|---|\n";
  for (const auto& c : rep.claims)
    md += fmt::format("| {} ({}) | {} | {} | {} | {} |\n", c.claim, c.section, c.paper, c.ours,
                      c.verdict, c.settings);
  md += "\n## Figures\n\n";
  for (const auto& f : figures)
    if (f.size() > 4 && f.substr(f.size() - 4) == ".png") md += fmt::format("![{}]({})\n\n", f, f);
  if (!rep.warnings.empty()) {
    md += "## Figures not drawn\n\n";
    for (const auto& w : rep.warnings) md += "- " + w + "\n";
  }
  WriteFileAtomically((fs::path(o.out_dir) / "README.md").string(), md, "--out");

  std::string html =
      "<!doctype html><html><head><meta charset='utf-8'><title>nfoc: the paper re-measured</title>"
      "<style>body{font-family:sans-serif;max-width:1200px;margin:auto}table{border-collapse:"
      "collapse}td,th{border:1px solid #999;padding:4px;vertical-align:top;font-size:90%}"
      "img{max-width:100%}</style></head><body><h1>nfoc: the paper's claims, re-measured</h1>";
  html += fmt::format("<p>Generated by <code>nfoc reproduce{}</code> in {:.0f} s.</p>",
                      o.quick ? " --quick" : "", rep.seconds);
  html +=
      "<table><tr><th>claim</th><th>paper</th><th>ours</th><th>verdict</th><th>settings</th></tr>";
  for (const auto& c : rep.claims)
    html += fmt::format("<tr><td>{} ({})</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                        Escape(c.claim), Escape(c.section), Escape(c.paper), Escape(c.ours),
                        Escape(c.verdict), Escape(c.settings));
  html += "</table><h2>Figures</h2>";
  for (const auto& f : figures)
    if (f.size() > 4 && f.substr(f.size() - 4) == ".svg")
      html += fmt::format("<p><img src='{}' alt='{}'></p>", f, f);
  for (const auto& w : rep.warnings) html += "<p>Not drawn: " + Escape(w) + "</p>";
  html += "</body></html>\n";
  WriteFileAtomically((fs::path(o.out_dir) / "index.html").string(), html, "--out");

  nlohmann::json j = nlohmann::json::array();
  for (const auto& c : rep.claims)
    j.push_back({{"id", c.id},
                 {"section", c.section},
                 {"claim", c.claim},
                 {"paper", c.paper},
                 {"ours", c.ours},
                 {"settings", c.settings},
                 {"verdict", c.verdict}});
  WriteFileAtomically((fs::path(o.out_dir) / "claims.json").string(), j.dump(2) + "\n", "--out");
}

}  // namespace

ReproduceReport ReproducePaper(const ReproduceOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec) throw InputError("--out", fmt::format("cannot create '{}': {}", o.out_dir, ec.message()));
  ReproduceReport rep;
  FigureWriter fig(o.out_dir, rep);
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
  }

  // Time series and peaks (Section 4.2).
  const double fine = 1e-4;
  {
    const TwrRunResult r60 = RunOne(nfoc, 60.0, 1e-3);
    rep.claims.push_back(Peak("peak-v-60", "Sec. 4.2", "NFOC from 60 deg: peak voltage", 110,
                              r60.metrics.peak_voltage_V, "V", "dt = 1e-3 s, RK4"));
    rep.claims.push_back(Peak("peak-rate-60", "Sec. 4.2", "NFOC from 60 deg: peak |pitch rate|",
                              1500, r60.metrics.peak_pitch_rate_deg_s, "deg/s",
                              "dt = 1e-3 s, RK4"));
    const TwrRunResult r87 = RunOne(nfoc, 87.2, fine);
    rep.claims.push_back(Peak("peak-v-87", "Sec. 4.2", "NFOC from 87.2 deg: peak voltage", 750,
                              r87.metrics.peak_voltage_V, "V",
                              fmt::format("dt = {:g} s, RK4; {}", fine, r87.verdict)));
    Claim rate =
        Peak("peak-rate-87", "Sec. 4.2", "NFOC from 87.2 deg: peak |pitch rate| (> 9000)", 9000,
             r87.metrics.peak_pitch_rate_deg_s, "deg/s", fmt::format("dt = {:g} s, RK4", fine));
    rate.paper = "> 9000 deg/s";
    rate.verdict =
        r87.metrics.peak_pitch_rate_deg_s > 9000 ? "matches (above 9000)" : "differs: below 9000";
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
    track.verdict =
        tn.metrics.theta_settling_time_s && std::abs(*tn.metrics.theta_settling_time_s - 8) <= 1.5
            ? "matches the approximate value"
            : "differs (the paper does not define its settling band)";
    rep.claims.push_back(track);
    fig.TimeSeries("fig11", "Figure 11: LOC and NFOC from 5 deg",
                   {{"NFOC", RunOne(nfoc, 5, 1e-3)}, {"LOC", RunOne(loc, 5, 1e-3)}});
    fig.TimeSeries("fig12", "Figure 12: LOC and NFOC from 65.7 deg",
                   {{"NFOC", RunOne(nfoc, 65.7, fine)}, {"LOC", RunOne(loc, 65.7, fine)}});
    fig.TimeSeries("fig13", "Figure 13: LOC from 65.8 deg", {{"LOC", RunOne(loc, 65.8, fine)}});
    fig.TimeSeries("fig14", "Figure 14: NFOC from 65.8 deg", {{"NFOC", RunOne(nfoc, 65.8, fine)}});
  }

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
  fig.TimeSeries("fig19", "Figure 19: NFOC at 48 V from 88.0 deg (Q_c printed)",
                 {{"NFOC 48 V", RunOne(nfoc48, 88.0, sat_dt)}});
  fig.TimeSeries("fig20", "Figure 20: LOC and NFOC at 48 V from 56.3 deg",
                 {{"NFOC 48 V", RunOne(nfoc48, 56.3, sat_dt)},
                  {"LOC 48 V (augmented)", RunOne(loc48, 56.3, sat_dt)}});
  fig.TimeSeries(
      "fig21", "Figure 21: uncertain robot at 48 V from 36.4 deg",
      {{"NFOC", RunOne(nfoc48u, 36.4, sat_dt)}, {"LOC (augmented)", RunOne(loc48u, 36.4, sat_dt)}});
  fig.TimeSeries("fig22", "Figure 22: uncertain robot, NFOC at 48 V from 77.6 deg",
                 {{"NFOC", RunOne(nfoc48u, 77.6, sat_dt)}});

  const std::string windup =
      "Under Q_c as printed the augmented state x6 winds up past 1e6 within milliseconds once "
      "the demand exceeds 48 V; the Riccati equation there has eigenvalues within 1e-11 ||H|| of "
      "the imaginary axis and no double-precision solver returns a verified stabilising solution "
      "(ours stops the run and says so; see the failure above). The range ends where that "
      "happens first, which depends on how far the warm path still certifies a solution, so it "
      "moves by a few hundredths to tenths of a degree between solver versions";
  const std::vector<RangeClaim> ranges = {
      {"range-nfoc", "Sec. 4.2", "NFOC stabilisation range", 87.2, nfoc, 1e-3,
       "The paper states neither its step nor its criterion; the range grows as the step shrinks"},
      {"range-loc", "Sec. 4.2", "LOC stabilisation range", 65.7, loc, 1e-3, ""},
      {"range-nfoc-48", "Sec. 4.3", "NFOC range at 48 V (Q_c printed)", 88.0, nfoc48, 2.5e-4,
       windup},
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
       "NFOC range at 48 V, uncertain robot (text 77.6, caption 76.6)", 77.6, nfoc48u, 2.5e-4,
       windup},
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
  rep.claims.insert(rep.claims.end(), range_claims.begin(), range_claims.end());
  // Right after the uncertain-robot ranges: each run in parallel inside, so one after the other.
  rep.claims.push_back(MeasureMonteCarlo(ControllerKind::kLoc, 36.4, o));
  rep.claims.push_back(MeasureMonteCarlo(ControllerKind::kNfoc, 77.6, o));

  for (const auto& extra : o.extra_figures)
    for (const auto& f : extra(o.out_dir)) rep.figures.push_back(f);
  for (const auto& extra : o.extra_claims)
    for (auto& c : extra()) rep.claims.push_back(std::move(c));

  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  WriteReport(o, rep);
  return rep;
}

}  // namespace nfoc
