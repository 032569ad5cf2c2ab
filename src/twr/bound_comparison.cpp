#include "nfoc/twr/bound_comparison.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "nfoc/error.hpp"
#include "nfoc/experiments/parallel.hpp"
#include "nfoc/io/csv.hpp"
#include "nfoc/io/gnuplot.hpp"
#include "nfoc/twr/range.hpp"

namespace nfoc {

bool BoundComparisonOptions::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    if (limits_V.empty()) return FieldError{"limits_V", "needs at least one limit"};
    for (const auto& l : limits_V)
      if (l && !(*l > 0.0 && std::isfinite(*l)))
        return FieldError{"limits_V", fmt::format("must be positive voltages, got {}", *l)};
    if (FieldError e = internal::CheckPositive("bound_resolution_deg", bound_resolution_deg))
      return e;
    if (FieldError e = internal::CheckPositive("range_resolution_deg", range_resolution_deg))
      return e;
    if (FieldError e = internal::CheckPositive("range_scan_step_deg", range_scan_step_deg))
      return e;
    if (FieldError e = internal::CheckPositive("range_hi_deg", range_hi_deg)) return e;
    if (FieldError e = internal::CheckPositive("range_margin_deg", range_margin_deg)) return e;
    if (FieldError e = internal::CheckPositive("dt", dt)) return e;
    if (FieldError e = internal::CheckPositive("saturated_nfoc_dt", saturated_nfoc_dt)) return e;
    return {};
  };
  return internal::ReportValid(check(), why);
}

void BoundComparisonOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

namespace {

struct Job {
  std::size_t row;
  BoundComparisonEntry entry;
};

TwrScenario Make(ControllerKind kind, std::optional<double> volts, SaturationModel model,
                 QcReading qc, int max_bits) {
  TwrScenario s;
  s.controller = kind;
  s.saturation_V = volts;
  s.saturation_model = model;
  s.qc = qc;
  s.precision.max_bits = max_bits;
  return s;
}

}  // namespace

BoundComparison CompareWithBound(const BoundComparisonOptions& o) {
  o.Validate();
  BoundComparison c;
  c.options = o;
  c.bound_options.resolution_deg = o.bound_resolution_deg;
  const RobotParameters params = Ev3Spec().Resolve();
  std::vector<Job> jobs;
  for (std::size_t i = 0; i < o.limits_V.size(); ++i) {
    const std::optional<double> lambda = o.limits_V[i];
    BoundComparisonRow row;
    row.lambda_V = lambda;
    // The NLPs one after the other on this thread (sequential MUMPS keeps global state).
    TwrBoundOptions b = c.bound_options;
    b.saturation_V = lambda;
    const TwrBoundResult r = ComputeTwrBound(params, TwrWeights{}, b);
    row.bound_deg = r.bound_deg;
    row.bound_is_lower_estimate = r.search.status == RecoveryBoundStatus::kAllRecoverable;
    row.bound_status = ToString(r.search.status);
    if (r.search.failed_at)
      row.bound_status +=
          fmt::format(" at {:.3f} deg: {}", *r.search.failed_at, r.search.failure_reason);
    // Unlimited, the minimum time is the NLP's floor (any voltage: any speed): not a result.
    if (lambda && r.search.minimum_time &&
        r.search.minimum_time->status == RecoveryStatus::kRecoverable)
      row.minimum_time_s = r.search.minimum_time->time;
    c.rows.push_back(row);
    const int bits = o.nfoc_max_bits;
    const double hi = row.bound_deg && !row.bound_is_lower_estimate
                          ? std::min(o.range_hi_deg, *row.bound_deg + o.range_margin_deg)
                          : o.range_hi_deg;
    auto add = [&](std::string name, TwrScenario s, double dt) {
      jobs.push_back({i, {std::move(name), std::move(s), dt, hi, {}, {}}});
    };
    if (lambda) {
      add("NFOC, Q_c printed",
          Make(ControllerKind::kNfoc, lambda, SaturationModel::kAugmented, QcReading::kPrinted,
               bits),
          o.saturated_nfoc_dt);
      add("NFOC, Q_c energy",
          Make(ControllerKind::kNfoc, lambda, SaturationModel::kAugmented, QcReading::kEnergy,
               bits),
          o.saturated_nfoc_dt);
      add("LOC, augmented",
          Make(ControllerKind::kLoc, lambda, SaturationModel::kAugmented, QcReading::kPrinted,
               bits),
          o.dt);
      add("LOC, clipped",
          Make(ControllerKind::kLoc, lambda, SaturationModel::kClip, QcReading::kPrinted, bits),
          o.dt);
    } else {
      add("NFOC",
          Make(ControllerKind::kNfoc, lambda, SaturationModel::kAugmented, QcReading::kPrinted,
               bits),
          o.dt);
      add("LOC",
          Make(ControllerKind::kLoc, lambda, SaturationModel::kAugmented, QcReading::kPrinted,
               bits),
          o.dt);
    }
  }
  // The searches side by side, one worker each (as nfoc reproduce's ranges): each answer is
  // independent of the thread count.
  ParallelOptions outer;
  outer.threads = o.threads;
  outer.progress_label = "bound comparison";
  ParallelFor(
      jobs.size(),
      [&](std::size_t j, unsigned) {
        BoundComparisonEntry& e = jobs[j].entry;
        RangeSearchOptions search;
        search.hi_deg = e.hi_deg;
        search.resolution_deg = o.range_resolution_deg;
        search.scan_step_deg = o.range_scan_step_deg;
        e.range = FindStabilisationLimitSerial(e.scenario, e.dt, search);
      },
      outer);
  for (Job& j : jobs) {
    BoundComparisonRow& row = c.rows[j.row];
    BoundComparisonEntry& e = j.entry;
    if (row.bound_deg && e.range.last_stable_deg && *row.bound_deg > 0.0)
      e.share = *e.range.last_stable_deg / *row.bound_deg;
    // A lower estimate of the bound (all recoverable) is beaten by nothing below it.
    if (row.bound_deg && e.range.last_stable_deg && !row.bound_is_lower_estimate &&
        *e.range.last_stable_deg > *row.bound_deg + o.bound_resolution_deg + o.range_resolution_deg)
      c.beats_bound.push_back(
          fmt::format("{} at {}: {:.2f} deg against a bound of {:.2f} deg", e.controller,
                      row.lambda_V ? fmt::format("{:g} V", *row.lambda_V) : "no limit",
                      *e.range.last_stable_deg, *row.bound_deg));
    row.entries.push_back(std::move(e));
  }
  return c;
}

std::string BoundComparisonCsv(const BoundComparison& c) {
  std::string csv = "lambda_V,bound_deg,controller,range_deg,share\n";
  auto num = [](std::optional<double> v) { return v ? fmt::format("{:.6g}", *v) : std::string(); };
  for (const BoundComparisonRow& r : c.rows)
    for (const BoundComparisonEntry& e : r.entries)
      csv += fmt::format("{},{},{},{},{}\n", num(r.lambda_V), num(r.bound_deg), e.controller,
                         num(e.range.last_stable_deg), num(e.share));
  return csv;
}

std::string WriteBoundComparison(const BoundComparison& c, const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError("out", fmt::format("cannot create '{}': {}", dir, ec.message()));
  WriteFileAtomically((fs::path(dir) / "bound_comparison.csv").string(), BoundComparisonCsv(c),
                      "out");
  // One data block per series (limited lambdas only: a log axis has no place for "unlimited",
  // which the table carries), gnuplot's index separating them.
  const std::vector<std::string> series = {"bound", "NFOC, Q_c printed", "NFOC, Q_c energy",
                                           "LOC, augmented", "LOC, clipped"};
  std::string dat;
  for (const std::string& s : series) {
    dat += fmt::format("# {}\n", s);
    for (const BoundComparisonRow& r : c.rows) {
      if (!r.lambda_V) continue;
      std::optional<double> y;
      if (s == "bound") {
        y = r.bound_deg;
      } else {
        for (const BoundComparisonEntry& e : r.entries)
          if (e.controller == s) y = e.range.last_stable_deg;
      }
      if (y) dat += fmt::format("{:.6g} {:.6g}\n", *r.lambda_V, *y);
    }
    dat += "\n\n";
  }
  WriteFileAtomically((fs::path(dir) / "bound_comparison.dat").string(), dat, "out");
  std::string plot = "plot ";
  for (std::size_t i = 0; i < series.size(); ++i)
    plot += fmt::format(
        "{}'bound_comparison.dat' index {} using 1:2 with linespoints lw {} "
        "title {}",
        i ? ", " : "", i, i == 0 ? 3 : 1, GnuplotQuote(series[i]));
  const std::string body = fmt::format(
      "set title 'largest recoverable pitch (bound) and stabilisation ranges against the "
      "voltage limit' noenhanced\n"
      "set logscale x\nset grid\nset key bottom right noenhanced\n"
      "set xlabel 'voltage limit lambda [V]'\nset ylabel 'initial pitch [deg]'\n"
      "set yrange [0:*]\n{}\n",
      plot);
  const GnuplotResult g = RenderGnuplot(body, (fs::path(dir) / "bound_comparison").string());
  return g.ok() ? std::string() : g.message;
}

}  // namespace nfoc
