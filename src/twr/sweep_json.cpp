#include "nfoc/twr/sweep_json.hpp"

#include <cmath>
#include <string>

#include <fmt/format.h>

namespace nfoc {

nlohmann::json PrecisionCountsJson(const PrecisionCounts& c) {
  nlohmann::json j;
  j["double"] = c.double_updates;
  nlohmann::json mp = nlohmann::json::object();
  for (const auto& [bits, count] : c.multiprecision) mp[std::to_string(bits)] = count;
  j["multiprecision"] = mp;
  j["max_bits"] = c.max_bits;
  return j;
}

nlohmann::json RunNumericsJson(const RunNumerics& n) {
  nlohmann::json j = nlohmann::json::object();
  if (n.precision) j["precision"] = PrecisionCountsJson(*n.precision);
  if (n.peak_abs_x6) {
    // A JSON number past double's range would read back as inf (or fail): null, and the log.
    j["peak_abs_x6"] = NumberOrNull(n.peak_abs_x6->ToDouble());
    j["log10_peak_abs_x6"] = n.peak_abs_x6->Log10Abs();
  }
  if (n.max_x6_step) {
    j["max_x6_step"] = NumberOrNull(*n.max_x6_step);
    j["x6_step_reversals"] = n.x6_step_reversals;
    j["x6_step_resolved"] = *n.max_x6_step <= kResolvedX6Step;
  }
  if (n.precision) {
    j["control_failures"] = n.control_failures;
    j["proved_falls"] = n.proved_falls;
  }
  return j;
}

nlohmann::json TwrRunResultJson(const TwrRunResult& r) {
  const TwrMetrics& mt = r.metrics;
  nlohmann::json j;
  j["stable"] = r.stable;
  j["verdict"] = r.verdict;
  j["status"] = ToString(r.sim.status);
  if (!r.sim.reason.empty()) j["reason"] = r.sim.reason;
  j["stop_time_s"] = r.sim.stop_time;
  j["control_updates"] = r.sim.control_updates;
  j["peak_voltage_V"] = mt.peak_voltage_V;
  j["peak_pitch_rate_deg_s"] = mt.peak_pitch_rate_deg_s;
  j["peak_pitch_deg"] = mt.peak_pitch_deg;
  j["settling_time_s"] = NumberOrNull(mt.settling_time_s);
  j["pitch_settling_time_s"] = NumberOrNull(mt.pitch_settling_time_s);
  j["theta_settling_time_s"] = NumberOrNull(mt.theta_settling_time_s);
  j["settling_band"] = "2 % of each signal's peak excursion (psi, theta - r)";
  nlohmann::json state = nlohmann::json::array();
  for (Eigen::Index i = 0; i < mt.final_state.size(); ++i)
    state.push_back(NumberOrNull(mt.final_state(i)));
  j["final_state"] = state;
  if (r.fall) {
    nlohmann::json f;
    f["falls"] = r.fall->falls;
    f["by_s"] = r.fall->by_s;
    f["steps"] = r.fall->steps;
    if (!r.fall->falls) f["why"] = r.fall->why;
    j["fall_certificate"] = f;
  }
  j.update(RunNumericsJson(r.numerics()));
  return j;
}

namespace {

std::string FormatShare(double x) {
  if (!std::isfinite(x)) return "an unbounded share";
  return x < 10.0 ? fmt::format("{:.0f} %", 100.0 * x) : fmt::format("{:.3g} times", x);
}

// "x6 moved by up to 90 % of itself in one step: above 10 %, ...", empty without the measure.
std::string DescribeX6Step(const RunNumerics& n) {
  if (!n.max_x6_step || !(*n.max_x6_step > 0.0)) return "";
  std::string out =
      fmt::format("x6 moved by up to {} of itself in one step", FormatShare(*n.max_x6_step));
  if (n.x6_step_reversals > 0)
    out += fmt::format(" ({} step{} reversed it)", n.x6_step_reversals,
                       n.x6_step_reversals == 1 ? "" : "s");
  if (!(*n.max_x6_step <= kResolvedX6Step))
    out += fmt::format(": above {}, the step does not resolve the windup",
                       FormatShare(kResolvedX6Step));
  return out;
}

}  // namespace

std::string TwrRunReport(const TwrRunResult& r) {
  const TwrMetrics& mt = r.metrics;
  auto settled = [](std::optional<double> v) {
    return v ? fmt::format("{:.3f} s", *v) : std::string("not settled");
  };
  // A run stopped as non-finite may end on a NaN state: say so rather than print "nan".
  auto fixed = [](double v, int decimals) {
    return std::isfinite(v) ? fmt::format("{:.{}f}", v, decimals) : std::string("non-finite");
  };
  auto sci = [](double v) {
    return std::isfinite(v) ? fmt::format("{:.3e}", v) : std::string("non-finite");
  };
  std::string out = fmt::format(
      "  {}\n"
      "  peak |v| = {} V, peak |psi_dot| = {} deg/s, peak |psi| = {} deg\n"
      "  settling (2 % band): psi {}, theta {}\n"
      "  final theta = {} rad, psi = {} rad\n",
      r.verdict, fixed(mt.peak_voltage_V, 2), fixed(mt.peak_pitch_rate_deg_s, 1),
      fixed(mt.peak_pitch_deg, 2), settled(mt.pitch_settling_time_s),
      settled(mt.theta_settling_time_s), fixed(mt.final_state(0), 4), sci(mt.final_state(2)));
  if (mt.peak_abs_x6) {
    const std::string step = DescribeX6Step(r.numerics());
    out += fmt::format("  peak |x6| = {}{}\n", mt.peak_abs_x6->Format(3),
                       step.empty() ? "" : "; " + step);
  }
  return out;
}

std::string DescribePrecisionCounts(const PrecisionCounts& c) {
  std::string out = fmt::format("updates: {} in double", c.double_updates);
  for (const auto& [bits, count] : c.multiprecision)
    out += fmt::format(", {} at {} bits", count, bits);
  return out + fmt::format("; highest precision {} bits", c.max_bits);
}

std::string DescribeRunNumerics(const RunNumerics& n) {
  std::string out = n.precision ? DescribePrecisionCounts(*n.precision) : "";
  if (n.peak_abs_x6)
    out += fmt::format("{}peak |x6| = {} V", out.empty() ? "" : "; ", n.peak_abs_x6->Format(3));
  if (const std::string step = DescribeX6Step(n); !step.empty())
    out += (out.empty() ? "" : "; ") + step;
  if (n.control_failures > 0)
    out += fmt::format("{}{} run{} stopped by the controller, {} of them proved falls",
                       out.empty() ? "" : "; ", n.control_failures,
                       n.control_failures == 1 ? "" : "s", n.proved_falls);
  return out;
}

nlohmann::json RangeResultJson(const RangeResult& r) {
  nlohmann::json j;
  j["last_stable_deg"] = NumberOrNull(r.last_stable_deg);
  j["first_unstable_deg"] = NumberOrNull(r.first_unstable_deg);
  j["failure_verdict"] = r.failure_verdict;
  j["stable_above_failure_deg"] = r.stable_above_failure;
  j["runs"] = r.probes.size();
  j.update(RunNumericsJson(r.numerics));
  return j;
}

nlohmann::json RangeLadderJson(const RangeLadderResult& r, const TwrScenario& scenario,
                               const TwrRunOptions& run, const RangeSearchOptions& search) {
  const RangeAtStep& fin = r.final_step();
  nlohmann::json j = RangeResultJson(fin.range);
  j["dt"] = fin.dt;
  j["scenario"] = scenario.Describe();
  j["criterion"] = run.criterion.Describe();
  j["resolution_deg"] = search.resolution_deg;
  j["duration_s"] = run.sim.duration;
  j["hold"] = ToString(run.sim.hold);
  j["converged_in_dt"] = r.converged;
  j["lo_deg"] = search.lo_deg;
  j["hi_deg"] = search.hi_deg;
  j["hint_deg"] = NumberOrNull(search.hint_deg);
  if (scenario.controller == ControllerKind::kNfoc) {
    j["precision_setting"] = scenario.precision.ToString();
    if (scenario.precision.mode == PrecisionMode::kAuto)
      j["precision_cap_bits"] = scenario.precision.max_bits;
  }
  nlohmann::json steps = nlohmann::json::array();
  for (const auto& s : r.steps) {
    nlohmann::json e = RangeResultJson(s.range);
    e["dt"] = s.dt;
    nlohmann::json probes = nlohmann::json::array();
    for (const RangeProbe& p : s.range.probes) {
      nlohmann::json q = RunNumericsJson(p.numerics);
      q["pitch_deg"] = p.pitch_deg;
      q["stable"] = p.stable;
      q["verdict"] = p.verdict;
      q["reused"] = p.reused;
      probes.push_back(q);
    }
    e["probes"] = probes;
    steps.push_back(e);
  }
  j["steps"] = steps;
  return j;
}

nlohmann::json BasinJson(const BasinMap& map, const RunNumerics& numerics) {
  const BasinOptions& b = map.options;
  long fallbacks = 0;
  for (const BasinCell& c : map.cells) fallbacks += c.fallbacks;
  nlohmann::json j;
  j["scenario"] = b.scenario.Describe();
  j["criterion"] = b.run.criterion.Describe();
  j["cells"] = map.size();
  j["stable"] = map.StableCount();
  j["dt"] = b.run.sim.dt;
  j["duration_s"] = b.run.sim.duration;
  j["warm_fallbacks"] = fallbacks;
  j.update(RunNumericsJson(numerics));
  j["paper_range_deg"] = NumberOrNull(PaperRangeDeg(b.scenario));
  return j;
}

namespace {

nlohmann::json CandidateJson(const SdcCandidate& c) {
  nlohmann::json j;
  j["sdc"] = c.sdc.ToString();
  j["alpha"] = c.sdc.alpha;
  j["q_schedule"] = {{"balance_gain", c.q_schedule.balance_gain},
                     {"wheel_gain", c.q_schedule.wheel_gain}};
  j["last_stable_deg"] = NumberOrNull(c.range.last_stable_deg);
  j["first_unstable_deg"] = NumberOrNull(c.range.first_unstable_deg);
  j["failure_verdict"] = c.range.failure_verdict;
  j["runs"] = c.range.probes.size();
  return j;
}

}  // namespace

nlohmann::json SdcSearchJson(const SdcSearch& s) {
  nlohmann::json j;
  const SdcSearchOptions& o = s.options;
  j["options"] = {{"qc", ToString(o.qc)},
                  {"dt", o.dt},
                  {"resolution_deg", o.range_resolution_deg},
                  {"scan_step_deg", o.range_scan_step_deg},
                  {"hi_deg", o.range_hi_deg}};
  nlohmann::json rows = nlohmann::json::array();
  for (const SdcSearchRow& r : s.rows) {
    nlohmann::json row;
    row["saturation_V"] = NumberOrNull(r.lambda_V);
    row["bound_deg"] = NumberOrNull(r.bound_deg);
    row["bound_is_lower_estimate"] = r.bound_is_lower_estimate;
    row["paper"] = CandidateJson(r.paper);
    row["best"] = CandidateJson(r.best);
    row["gap_closed"] = NumberOrNull(r.gap_closed);
    nlohmann::json alphas = nlohmann::json::array(), schedules = nlohmann::json::array();
    for (const SdcCandidate& c : r.alphas) alphas.push_back(CandidateJson(c));
    for (const SdcCandidate& c : r.schedules) schedules.push_back(CandidateJson(c));
    row["alphas"] = alphas;
    row["schedules"] = schedules;
    rows.push_back(row);
  }
  j["limits"] = rows;
  if (s.basin_row && s.paper_basin && s.best_basin)
    j["basins"] = {{"saturation_V", NumberOrNull(s.rows[*s.basin_row].lambda_V)},
                   {"paper_stable_cells", s.paper_basin->StableCount()},
                   {"best_stable_cells", s.best_basin->StableCount()},
                   {"cells", s.paper_basin->size()}};
  return j;
}

}  // namespace nfoc
