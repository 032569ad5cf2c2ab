#include "nfoc/twr/sdc_search.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <tuple>
#include <utility>

#include <fmt/format.h>

#include "nfoc/error.hpp"
#include "nfoc/experiments/parallel.hpp"
#include "nfoc/io/csv.hpp"
#include "nfoc/io/gnuplot.hpp"
#include "nfoc/twr/bound.hpp"
#include "nfoc/twr/range.hpp"

namespace nfoc {

namespace fs = std::filesystem;

bool SdcSearchOptions::IsValid(std::string* why) const {
  auto fail = [&](std::string field, std::string what) {
    if (why) *why = field + ": " + what;
    return false;
  };
  if (limits_V.empty()) return fail("limits_V", "needs at least one limit");
  for (const auto& l : limits_V)
    if (l && !(*l > 0.0 && std::isfinite(*l)))
      return fail("limits_V", fmt::format("must be positive voltages, got {}", *l));
  for (double a : alphas)
    if (!TwrSdc{a}.IsValid(nullptr))
      return fail("alphas", fmt::format("each must be within [0, 1], got {}", a));
  for (const TwrQSchedule& q : q_schedules)
    if (std::string w; !q.IsValid(&w)) {
      const FieldError e = internal::SplitWhy(w);
      return fail("q_schedules", e.field + " " + e.what);
    }
  for (const auto& [name, v] : {std::pair{"range_resolution_deg", range_resolution_deg},
                                {"range_scan_step_deg", range_scan_step_deg},
                                {"range_hi_deg", range_hi_deg},
                                {"dt", dt},
                                {"basin_rate_deg_s", basin_rate_deg_s}})
    if (!(v > 0.0 && std::isfinite(v)))
      return fail(name, fmt::format("must be positive and finite, got {}", v));
  if (nfoc_max_bits < 64) return fail("nfoc_max_bits", "must be at least 64");
  if ((basin_pitch_points == 0) != (basin_rate_points == 0) || basin_pitch_points == 1 ||
      basin_rate_points == 1)
    return fail("basin_pitch_points",
                "both basin axes need at least 2 points, or both 0 for no maps");
  return true;
}

void SdcSearchOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

std::string SdcCandidate::Describe() const {
  const std::string a = sdc.IsPaper() ? "paper's SDC (alpha 1)"
                                      : fmt::format("alpha {:g}{}", sdc.alpha,
                                                    sdc.alpha == 0.0 ? " (pitch column)" : "");
  return fmt::format(
      "{}, {}", a,
      q_schedule.IsConstant() ? "Q constant" : fmt::format("Q(x) {}", q_schedule.ToString()));
}

namespace {

TwrScenario Scenario(const SdcSearchOptions& o, std::optional<double> lambda,
                     const SdcCandidate& c) {
  TwrScenario s;
  s.controller = ControllerKind::kNfoc;
  s.saturation_V = lambda;
  s.qc = o.qc;
  s.precision.max_bits = o.nfoc_max_bits;
  s.sdc = c.sdc;
  s.q_schedule = c.q_schedule;
  return s;
}

double Last(const SdcCandidate& c) {
  return c.range.last_stable_deg.value_or(-1.0);
}

// Every candidate's range, side by side, one worker each: each answer is independent of the
// thread count (as in CompareWithBound).
void RunRanges(const SdcSearchOptions& o,
               std::vector<std::pair<std::optional<double>, SdcCandidate*>>& jobs,
               const char* label) {
  ParallelOptions outer;
  outer.threads = o.threads;
  outer.progress_label = label;
  ParallelFor(
      jobs.size(),
      [&](std::size_t j, unsigned) {
        RangeSearchOptions search;
        search.hi_deg = o.range_hi_deg;
        search.resolution_deg = o.range_resolution_deg;
        search.scan_step_deg = o.range_scan_step_deg;
        SdcCandidate& c = *jobs[j].second;
        c.range = FindStabilisationLimitSerial(Scenario(o, jobs[j].first, c), o.dt, search);
      },
      outer);
}

}  // namespace

SdcSearch SearchSdcFamilies(const SdcSearchOptions& options,
                            const std::vector<BoundComparisonRow>& bounds) {
  options.Validate();
  SdcSearch out;
  out.options = options;
  std::vector<double> alphas = options.alphas;
  if (std::find(alphas.begin(), alphas.end(), 1.0) == alphas.end()) alphas.push_back(1.0);

  std::vector<std::pair<std::optional<double>, SdcCandidate*>> jobs;
  out.rows.resize(options.limits_V.size());
  for (std::size_t i = 0; i < out.rows.size(); ++i) {
    SdcSearchRow& row = out.rows[i];
    row.lambda_V = options.limits_V[i];
    for (double a : alphas) row.alphas.push_back({TwrSdc{a}, {}, {}});
  }
  for (SdcSearchRow& row : out.rows)
    for (SdcCandidate& c : row.alphas) jobs.push_back({row.lambda_V, &c});
  RunRanges(options, jobs, "SDC alphas");

  jobs.clear();
  for (SdcSearchRow& row : out.rows) {
    for (const SdcCandidate& c : row.alphas) {
      if (c.sdc.IsPaper()) row.paper = c;
    }
    row.best = row.paper;
    for (const SdcCandidate& c : row.alphas)
      if (Last(c) > Last(row.best)) row.best = c;
    for (const TwrQSchedule& q : options.q_schedules)
      if (!q.IsConstant()) row.schedules.push_back({row.best.sdc, q, {}});
  }
  for (SdcSearchRow& row : out.rows)
    for (SdcCandidate& c : row.schedules) jobs.push_back({row.lambda_V, &c});
  RunRanges(options, jobs, "SDC Q(x)");

  const RobotParameters params = Ev3Spec().Resolve();
  for (SdcSearchRow& row : out.rows) {
    for (const SdcCandidate& c : row.schedules)
      if (Last(c) > Last(row.best)) row.best = c;
    const auto given = std::find_if(bounds.begin(), bounds.end(), [&](const BoundComparisonRow& b) {
      return b.lambda_V == row.lambda_V;
    });
    if (given != bounds.end()) {
      row.bound_deg = given->bound_deg;
      row.bound_is_lower_estimate = given->bound_is_lower_estimate;
    } else {
      TwrBoundOptions b;
      b.saturation_V = row.lambda_V;
      const TwrBoundResult r = ComputeTwrBound(params, TwrWeights{}, b);
      row.bound_deg = r.bound_deg;
      row.bound_is_lower_estimate = r.search.status == RecoveryBoundStatus::kAllRecoverable;
    }
    const auto paper = row.paper.range.last_stable_deg, best = row.best.range.last_stable_deg;
    if (row.bound_deg && paper && best && *row.bound_deg > *paper)
      row.gap_closed = (*best - *paper) / (*row.bound_deg - *paper);
  }

  if (options.basin_pitch_points == 0) return out;
  // The maps where the best gains most over the paper's choice; unlimited on no gain.
  std::size_t pick = 0;
  double gain = -1.0;
  for (std::size_t i = 0; i < out.rows.size(); ++i) {
    const double g = Last(out.rows[i].best) - Last(out.rows[i].paper);
    if (g > gain || (g == gain && !out.rows[i].lambda_V)) {
      gain = g;
      pick = i;
    }
  }
  out.basin_row = pick;
  const SdcSearchRow& row = out.rows[pick];
  auto map = [&](const SdcCandidate& c) {
    BasinOptions b;
    b.scenario = Scenario(options, row.lambda_V, c);
    const double edge = std::floor(b.run.criterion.max_pitch_deg) - 5.0;
    b.pitch_deg = GridAxis::Linear(-edge, edge, options.basin_pitch_points);
    b.pitch_rate_deg_s = GridAxis::Linear(-options.basin_rate_deg_s, options.basin_rate_deg_s,
                                          options.basin_rate_points);
    b.run.sim.dt = options.dt;
    b.parallel.threads = options.threads;
    b.parallel.progress_label = "SDC basin";
    return MapBasin(b);
  };
  out.paper_basin = map(row.paper);
  out.best_basin = map(row.best);
  return out;
}

std::string SdcSearchCsv(const SdcSearch& s) {
  std::string csv = "lambda_V,stage,alpha,balance_gain,wheel_gain,range_deg,bound_deg\n";
  auto num = [](std::optional<double> v) { return v ? fmt::format("{:.6g}", *v) : std::string(); };
  for (const SdcSearchRow& r : s.rows)
    for (const auto* stage : {&r.alphas, &r.schedules})
      for (const SdcCandidate& c : *stage)
        csv += fmt::format("{},{},{},{},{},{},{}\n", num(r.lambda_V),
                           stage == &r.alphas ? "alpha" : "q_schedule", c.sdc.alpha,
                           c.q_schedule.balance_gain, c.q_schedule.wheel_gain,
                           num(c.range.last_stable_deg), num(r.bound_deg));
  return csv;
}

std::string WriteSdcSearch(const SdcSearch& s, const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError("out", fmt::format("cannot create '{}': {}", dir, ec.message()));
  const fs::path d(dir);
  WriteFileAtomically((d / "sdc_search.csv").string(), SdcSearchCsv(s), "out");

  // Range against alpha, one block per limit, and the bound as a horizontal line of its colour.
  std::string dat, plot;
  for (std::size_t i = 0; i < s.rows.size(); ++i) {
    const SdcSearchRow& r = s.rows[i];
    const std::string name = r.lambda_V ? fmt::format("{:g} V", *r.lambda_V) : "unlimited";
    dat += fmt::format("# {}\n", name);
    for (const SdcCandidate& c : r.alphas)
      if (c.range.last_stable_deg)
        dat += fmt::format("{:g} {:.6g}\n", c.sdc.alpha, *c.range.last_stable_deg);
    dat += "\n\n";
    plot += fmt::format(
        "{}'sdc_search.dat' index {} using 1:2 with linespoints lw 2 pt 7 lc {} "
        "title {}",
        i ? ", " : "", i, i + 1, GnuplotQuote("NFOC, " + name));
    if (r.bound_deg)
      plot +=
          fmt::format(", {:.6g} with lines dt 2 lw 2 lc {} title {}", *r.bound_deg, i + 1,
                      GnuplotQuote(fmt::format("bound, {}{}", name,
                                               r.bound_is_lower_estimate ? " (at least)" : "")));
  }
  WriteFileAtomically((d / "sdc_search.dat").string(), dat, "out");
  const std::string body = fmt::format(
      "set title 'NFOC range against the SDC blend alpha, Q constant' noenhanced\n"
      "set grid\nset key below noenhanced\nset xrange [-0.05:1.05]\nset yrange [0:*]\n"
      "set xlabel 'alpha (1: the paper, centripetal terms in the pitch-rate column; 0: in the "
      "pitch column)' noenhanced\nset ylabel 'largest stabilised initial pitch [deg]'\nplot {}\n",
      plot);
  std::string problem;
  if (const GnuplotResult g =
          RenderGnuplot(body, (d / "sdc_search").string(), {.width = 1000, .height = 500});
      !g.ok())
    problem = g.message;

  if (s.paper_basin && s.best_basin) {
    WriteFileAtomically((d / "sdc_basin_paper.dat").string(), BasinGridDat(*s.paper_basin), "out");
    WriteFileAtomically((d / "sdc_basin_best.dat").string(), BasinGridDat(*s.best_basin), "out");
    const SdcSearchRow& row = s.rows[*s.basin_row];
    const BasinOptions& o = s.paper_basin->options;
    std::string panels;
    for (const auto& [file, map, c] :
         {std::tuple{"sdc_basin_paper.dat", &*s.paper_basin, &row.paper},
          {"sdc_basin_best.dat", &*s.best_basin, &row.best}})
      panels += fmt::format("set title {} noenhanced\nplot '{}' using 1:2:3 with image notitle\n",
                            GnuplotQuote(fmt::format("{}: {} of {} stable", c->Describe(),
                                                     map->StableCount(), map->size())),
                            file);
    const std::string basins = fmt::format(
        "set multiplot layout 1,2 title {} noenhanced\n"
        "set xlabel 'initial pitch x3 [deg]'\nset ylabel 'initial pitch rate x4 [deg/s]'\n"
        "set xrange [{}:{}]\nset yrange [{}:{}]\n{}{}unset multiplot\n",
        GnuplotQuote(fmt::format(
            "region of attraction, NFOC {}: the paper's SDC and the best found",
            row.lambda_V ? fmt::format("at {:g} V (Q_c {})", *row.lambda_V, ToString(s.options.qc))
                         : std::string("without a voltage limit"))),
        o.pitch_deg.lo, o.pitch_deg.hi, o.pitch_rate_deg_s.lo, o.pitch_rate_deg_s.hi,
        BasinColourScale(o), panels);
    if (const GnuplotResult g =
            RenderGnuplot(basins, (d / "sdc_basins").string(), {.width = 1400, .height = 560});
        !g.ok())
      problem += (problem.empty() ? "" : "; ") + g.message;
  }
  return problem;
}

}  // namespace nfoc
