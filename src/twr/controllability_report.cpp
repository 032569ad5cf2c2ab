// The controllability figure's JSON and text, next to its result type
// (twr/controllability_figures.hpp).
#include <algorithm>
#include <cmath>
#include <cstddef>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nfoc/io/json.hpp"
#include "nfoc/twr/controllability_figures.hpp"

namespace nfoc {

namespace {

nlohmann::json RuleJson(const ControllabilityRuleStats& s, bool with_x6) {
  nlohmann::json j;
  j["deficient_points"] = s.deficient;
  if (s.deficient == 0) return j;  // the bounding box of nothing is not a range
  j["x3_deg"] = {s.lo[0], s.hi[0]};
  j["x4_deg_s"] = {s.lo[1], s.hi[1]};
  if (with_x6) j["x6"] = {s.lo[2], s.hi[2]};
  return j;
}

nlohmann::json PointJson(const ControllabilityPoint& p) {
  return {p.x3_deg, p.x4_deg_s, p.x6};
}

}  // namespace

nlohmann::json ControllabilityFigureJson(const ControllabilityFigureSpec& spec,
                                         const ControllabilityFigureResult& r) {
  const ControllabilityMap& map = r.map;
  nlohmann::json j;
  j["model"] = r.model_name;
  j["states"] = map.state_dim;
  j["saturation_V"] = NumberOrNull(spec.saturation_V);
  j["grid"] = {{"x3_deg", map.x3_deg.size()},
               {"x4_deg_s", map.x4_deg_s.size()},
               {"x6", map.x6.size()},
               {"points", map.points.size()}};
  j["figure_rule"] = spec.matlab_rule ? "matlab" : "relative";
  j["relative_tolerance"] = spec.map.analysis.relative_tolerance;
  j["sdc"] = spec.sdc.ToString();
  j["matlab"] = RuleJson(r.matlab, map.has_x6());
  j["relative"] = RuleJson(r.relative, map.has_x6());
  j["scaled_matlab"] = RuleJson(r.scaled, map.has_x6());
  j["sigma_ratio_scaled"] = {{"min", r.scaled_min}, {"max", r.scaled_max}};
  if (r.scaled_argmin) j["sigma_ratio_scaled"]["argmin"] = PointJson(*r.scaled_argmin);
  j["pbh_margin"] = {{"min", r.pbh_min}, {"max", r.pbh_max}};
  if (r.margin_argmin)
    j["matlab_closest_full"] = {{"sigma_min_over_tolerance", r.matlab_margin},
                                {"at", PointJson(*r.margin_argmin)}};
  if (map.has_x6()) {
    nlohmann::json e = nlohmann::json::array();
    for (const X6Edge& edge : r.x6_edges) {
      nlohmann::json k;
      k["nearest_deficient"] = NumberOrNull(edge.nearest_deficient);
      k["last_full_before_it"] = NumberOrNull(edge.last_full);
      k["at_x3_deg"] = edge.at_x3;
      k["at_x4_deg_s"] = edge.at_x4;
      k["farthest_first_deficient"] = NumberOrNull(edge.farthest_deficient);
      e.push_back(k);
    }
    j["x6_matlab_edges"] = {{"negative", e[0]}, {"positive", e[1]}};
  }
  if (r.trajectory && r.run && spec.run) {
    nlohmann::json t;
    t["pitch_deg"] = spec.run->pitch_deg;
    t["controller"] = ToString(spec.run->controller);
    t["dt"] = spec.run->dt;
    t["stable"] = r.run->stable;
    t["verdict"] = r.run->verdict;
    t["samples"] = r.trajectory->points.size();
    t["skipped"] = r.trajectory->skipped;
    t["deficient_samples"] = r.trajectory_deficient;
    t["first_deficient_t"] = NumberOrNull(r.trajectory_first_deficient_t);
    t["outside_map"] = r.trajectory_outside;
    t["sigma_ratio_scaled_min"] = NumberOrNull(r.trajectory_scaled_min);
    t["pbh_margin_min"] = NumberOrNull(r.trajectory_pbh_min);
    j["trajectory"] = t;
  }
  nlohmann::json files = nlohmann::json::array({r.map_csv});
  if (!r.trajectory_csv.empty()) files.push_back(r.trajectory_csv);
  for (const std::string& f : r.figures) files.push_back(f);
  j["files"] = files;
  if (!r.figure_errors.empty()) j["figure_errors"] = r.figure_errors;
  return j;
}

std::string ControllabilityFigureReport(const ControllabilityFigureSpec& spec,
                                        const ControllabilityFigureResult& r) {
  const ControllabilityMap& map = r.map;
  auto where = [&](const std::string& rule, const ControllabilityRuleStats& s) {
    std::string line =
        fmt::format("  {}: {} of {} points rank deficient", rule, s.deficient, map.points.size());
    if (s.deficient > 0) {
      line += fmt::format(", x3 in [{:g}, {:g}] deg, x4 in [{:g}, {:g}] deg/s", s.lo[0], s.hi[0],
                          s.lo[1], s.hi[1]);
      if (map.has_x6()) line += fmt::format(", x6 in [{:.3e}, {:.3e}]", s.lo[2], s.hi[2]);
    }
    return line + "\n";
  };
  std::string out =
      fmt::format("controllability of {}: {} x {} x {} grid\n", r.model_name, map.x3_deg.size(),
                  map.x4_deg_s.size(), std::max<std::size_t>(1, map.x6.size())) +
      where("MATLAB rule", r.matlab) +
      where(fmt::format("relative {:g}", spec.map.analysis.relative_tolerance), r.relative) +
      where("MATLAB rule after equilibration", r.scaled) +
      fmt::format(
          "  sigma_min/sigma_max after equilibration in [{:.3e}, {:.3e}]\n"
          "  PBH margin in [{:.3e}, {:.3e}]\n",
          r.scaled_min, r.scaled_max, r.pbh_min, r.pbh_max);
  if (r.margin_argmin)
    out += fmt::format(
        "  closest full-rank point to MATLAB's tolerance: sigma_min = {:.3g} tol at x3 = {:g} "
        "deg, x4 = {:g} deg/s{}\n",
        r.matlab_margin, r.margin_argmin->x3_deg, r.margin_argmin->x4_deg_s,
        map.has_x6() ? fmt::format(", x6 = {:.4e}", r.margin_argmin->x6) : std::string());
  if (map.has_x6())
    for (int side = 0; side < 2; ++side) {
      const X6Edge& e = r.x6_edges[static_cast<std::size_t>(side)];
      if (!e.nearest_deficient) {
        out += fmt::format("  x6 {} 0: MATLAB rank full on the whole grid\n", side ? ">" : "<");
        continue;
      }
      out += fmt::format(
          "  x6 {} 0: MATLAB rank first drops at |x6| = {:.4e} (last full {}), at x3 = {:g} "
          "deg, x4 = {:g} deg/s; on every (x3, x4) by |x6| = {:.4e}\n",
          side ? ">" : "<", std::abs(*e.nearest_deficient),
          e.last_full ? fmt::format("{:.4e}", std::abs(*e.last_full)) : "none", e.at_x3, e.at_x4,
          std::abs(*e.farthest_deficient));
    }
  if (r.trajectory && r.run && spec.run)
    out += fmt::format(
        "  run from {:g} deg ({}, dt = {:g} s): {}\n"
        "    {} samples, {} rank deficient ({}), first at {}; {} outside the map; "
        "min scaled ratio {:.3e}, min PBH margin {:.3e}\n",
        spec.run->pitch_deg, ToString(spec.run->controller), spec.run->dt, r.run->verdict,
        r.trajectory->points.size(), r.trajectory_deficient,
        spec.matlab_rule ? "MATLAB rule" : "relative rule",
        r.trajectory_first_deficient_t
            ? fmt::format("t = {:.4f} s", *r.trajectory_first_deficient_t)
            : std::string("never"),
        r.trajectory_outside, r.trajectory_scaled_min, r.trajectory_pbh_min);
  out += "  wrote " + r.map_csv;
  if (!r.trajectory_csv.empty()) out += ", " + r.trajectory_csv;
  for (const std::string& f : r.figures) out += ", " + f;
  return out + "\n";
}

}  // namespace nfoc
