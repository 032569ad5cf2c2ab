#include "nfoc/twr/controllability_figures.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>

#include <fmt/format.h>

#include "nfoc/error.hpp"
#include "nfoc/io/csv.hpp"
#include "nfoc/io/gnuplot.hpp"
#include "nfoc/model/saturation.hpp"
#include "nfoc/twr/model.hpp"
#include "nfoc/twr/scenario.hpp"

namespace nfoc {
namespace {

namespace fs = std::filesystem;

enum AxisId { kAxisX3 = 0, kAxisX4 = 1, kAxisX6 = 2 };

double Coordinate(const ControllabilityPoint& p, int axis) {
  return axis == kAxisX3 ? p.x3_deg : axis == kAxisX4 ? p.x4_deg_s : p.x6;
}

// How one free axis is drawn. A log-symmetric axis is drawn on a symlog coordinate in which the
// grid is uniform (gnuplot's image needs that): +-(0.5 + k) for the k-th magnitude, linear
// through the gap |x| < lo.
struct PlotAxis {
  int id = kAxisX3;
  std::string label;
  GridAxis grid;
  std::vector<double> values;

  bool symlog() const { return grid.spacing == GridAxis::Spacing::kLogSymmetric; }
  double step() const {
    return (std::log10(grid.hi) - std::log10(grid.lo)) / static_cast<double>(grid.count - 1);
  }
  double Map(double v) const {
    if (!symlog()) return v;
    if (std::abs(v) < grid.lo) return 0.5 * v / grid.lo;
    const double s = 0.5 + (std::log10(std::abs(v)) - std::log10(grid.lo)) / step();
    return v < 0 ? -s : s;
  }
  // The visible range, half a cell beyond the outer grid values.
  std::string Range() const {
    const double half =
        symlog() ? 0.5
                 : 0.5 * (values.back() - values.front()) / static_cast<double>(values.size() - 1);
    return fmt::format("[{:.17g}:{:.17g}]", Map(values.front()) - half, Map(values.back()) + half);
  }
  // Tics at whole decades (at most about five a side) for a symlog axis.
  std::string Tics(const char* which) const {
    if (!symlog()) return fmt::format("set {}tics\n", which);
    const int d0 = static_cast<int>(std::ceil(std::log10(grid.lo) - 1e-9));
    const int d1 = static_cast<int>(std::floor(std::log10(grid.hi) + 1e-9));
    const int every = std::max(1, (d1 - d0 + 5) / 5);
    std::string tics = "'0' 0";
    for (int d = d1; d >= d0; --d) {
      const double v = std::pow(10.0, d);
      // The first cell or so next to 0 is left to the '0' tic, which stands for |x| < lo.
      if ((d1 - d) % every != 0 || Map(v) < 1.5) continue;
      tics += fmt::format(", '1e{}' {:.6f}, '-1e{}' {:.6f}", d, Map(v), d, Map(-v));
    }
    return fmt::format("set {}tics ({})\n", which, tics);
  }
};

// Full rank under the rule the figure shows.
bool Full(const ControllabilityPoint& p, bool matlab, Eigen::Index n) {
  return (matlab ? p.rank_matlab : p.rank_rel) == n;
}

// log10 for a heat map; 0 (an exactly uncontrollable point) is drawn at the bottom of the scale.
double Log10Floor(double v) {
  return std::log10(std::max(v, 1e-30));
}

void Add(ControllabilityRuleStats& s, const ControllabilityPoint& p) {
  ++s.deficient;
  for (int a = 0; a < 3; ++a) {
    s.lo[static_cast<std::size_t>(a)] =
        std::min(s.lo[static_cast<std::size_t>(a)], Coordinate(p, a));
    s.hi[static_cast<std::size_t>(a)] =
        std::max(s.hi[static_cast<std::size_t>(a)], Coordinate(p, a));
  }
}

std::string DataLine(const PlotAxis& u, const PlotAxis* v, const ControllabilityPoint& p,
                     bool full) {
  return fmt::format("{:.10g} {:.10g} {} {:.6f} {:.6f} {:.6f}\n", u.Map(Coordinate(p, u.id)),
                     v ? v->Map(Coordinate(p, v->id)) : 0.0, full ? 1 : 0,
                     Log10Floor(p.sigma_ratio_scaled), Log10Floor(p.pbh_margin),
                     Log10Floor(p.sigma_ratio));
}

// Writes the plot data and runs gnuplot for the rank map and, on a 2-D map, the two scale-aware
// heat maps.
void MakeFigures(const ControllabilityFigureSpec& spec, const std::vector<PlotAxis>& free,
                 const std::string& title, ControllabilityFigureResult& out) {
  if (free.empty()) return;
  const ControllabilityMap& map = out.map;
  const TrajectoryControllability* traj = out.trajectory ? &*out.trajectory : nullptr;
  const bool matlab = spec.matlab_rule;
  const fs::path base(spec.output_base);
  const fs::path dir = base.parent_path();
  const std::string stem = base.filename().string();
  const std::string map_dat = stem + "_map.dat", traj_dat = stem + "_trajectory.dat";
  const Eigen::Index n = map.state_dim;
  // Grid index of each free axis; fixed axes sit at index 0.
  std::array<std::size_t, 3> count{map.x3_deg.size(), map.x4_deg_s.size(),
                                   std::max<std::size_t>(1, map.x6.size())};
  auto at = [&](std::array<std::size_t, 3> i) -> const ControllabilityPoint& {
    return map.points[map.index(i[0], i[1], i[2])];
  };
  std::string data;
  const PlotAxis& u = free[0];
  const PlotAxis* v = free.size() > 1 ? &free[1] : nullptr;
  std::array<std::size_t, 3> i{0, 0, 0};
  if (free.size() == 3) {
    for (i[0] = 0; i[0] < count[0]; ++i[0])
      for (i[1] = 0; i[1] < count[1]; ++i[1])
        for (i[2] = 0; i[2] < count[2]; ++i[2]) {
          const ControllabilityPoint& p = at(i);
          data += fmt::format("{:.10g} {:.10g} {:.10g} {}\n", free[0].Map(p.x3_deg),
                              free[1].Map(p.x4_deg_s), free[2].Map(p.x6),
                              static_cast<int>(Full(p, matlab, n)));
        }
  } else {
    // Scanlines along u, one block per v value (gnuplot's image wants blank lines between).
    const std::size_t nv = v ? count[static_cast<std::size_t>(v->id)] : 1;
    for (std::size_t iv = 0; iv < nv; ++iv) {
      if (v) i[static_cast<std::size_t>(v->id)] = iv;
      for (std::size_t iu = 0; iu < count[static_cast<std::size_t>(u.id)]; ++iu) {
        i[static_cast<std::size_t>(u.id)] = iu;
        data += DataLine(u, v, at(i), Full(at(i), matlab, n));
      }
      data += "\n";
    }
  }
  WriteFileAtomically((dir / map_dat).string(), data, "out");
  std::string trajectory_data;
  if (traj) {
    for (const ControllabilityPoint& p : traj->points) {
      trajectory_data += fmt::format("{:.10g} {:.10g}", u.Map(Coordinate(p, u.id)),
                                     v ? v->Map(Coordinate(p, v->id)) : 0.0);
      if (free.size() == 3) trajectory_data += fmt::format(" {:.10g}", free[2].Map(p.x6));
      trajectory_data += fmt::format(" {}\n", static_cast<int>(Full(p, matlab, n)));
    }
    WriteFileAtomically((dir / traj_dat).string(), trajectory_data, "out");
  }
  const std::string rule = matlab ? "MATLAB rank rule" : "relative rank rule";
  auto titled = [&](const std::string& what) {
    return fmt::format("set title {} noenhanced\n",
                       GnuplotQuote(spec.title_prefix + what + ", " + title));
  };
  const std::string common = fmt::format("set xlabel {}\nset xrange {}\n{}", GnuplotQuote(u.label),
                                         u.Range(), u.Tics("x"));
  const std::string axes2 = v ? fmt::format("set ylabel {}\nset yrange {}\n{}",
                                            GnuplotQuote(v->label), v->Range(), v->Tics("y"))
                              : std::string();
  const std::string overlay =
      traj ? fmt::format(", {} using 1:2 with points pt 3 ps 0.6 lc rgb 'red' title 'trajectory'",
                         GnuplotQuote(traj_dat))
           : "";

  auto render = [&](const std::string& name, const std::string& body) {
    GnuplotOptions go;
    go.width = spec.width;
    go.height = spec.height;
    const GnuplotResult r = RenderGnuplot(body, (dir / name).string(), go);
    if (!r.ok()) {
      out.figure_errors.push_back(r.message);
      return;
    }
    out.figures.insert(out.figures.end(), r.outputs.begin(), r.outputs.end());
  };
  const std::string rank_name = stem + spec.rank_suffix;
  const std::string qmap = GnuplotQuote(map_dat);

  // Two colours as in the paper: yellow full rank, blue deficient (MATLAB's parula ends).
  const std::string two_colour =
      "set palette defined (0 '#352a87', 1 '#f9fb0e')\nset cbrange [-0.5:1.5]\n"
      "set cbtics ('deficient' 0, 'full' 1)\nset palette maxcolors 2\n";
  if (free.size() == 3) {
    const PlotAxis& w = free[2];
    std::string body = fmt::format(
        "{}{}{}set zlabel {} rotate parallel\nset zrange {}\n{}set view 60,30\nset xyplane "
        "relative 0\nset key top left\n"
        "splot {} using 1:2:($4 > 0.5 ? 1/0 : $3) with points pt 5 ps 0.3 "
        "lc rgb '#352a87' title 'rank deficient ({})'",
        titled("Rank of the controllability matrix"), common, axes2, GnuplotQuote(w.label),
        w.Range(), w.Tics("z"), qmap, rule);
    if (traj)
      body +=
          fmt::format(", {} using 1:2:3 with points pt 3 ps 0.6 lc rgb 'red' title 'trajectory'",
                      GnuplotQuote(traj_dat));
    render(rank_name, body + "\n");
    return;
  }
  if (!v) {
    const std::string body = fmt::format(
        "{}{}set ylabel 'log_{{10}}'\nset key outside bottom center horizontal\nset grid\n"
        "plot {} using 1:6 with lines lw 2 title 'sigma_{{min}}/sigma_{{max}} of C', "
        "'' using 1:4 with lines lw 2 title 'after equilibration', "
        "'' using 1:5 with lines lw 2 title 'PBH margin', "
        "'' using 1:($3 > 0.5 ? 1/0 : -30) with points pt 5 ps 0.5 lc rgb '#352a87' "
        "title 'rank deficient ({})'\n",
        titled("Controllability measures"), common, qmap, rule);
    render(rank_name, body);
    return;
  }
  render(rank_name, fmt::format("{}{}{}{}set key outside bottom center\n"
                                "plot {} using 1:2:3 with image title 'rank, {}'{}\n",
                                titled("Rank of the controllability matrix"), common, axes2,
                                two_colour, qmap, rule, overlay));
  if (!spec.heat_maps) return;
  render(stem + "_scaled",
         fmt::format("{}{}{}set palette rgbformulae 33,13,10\nset cblabel "
                     "'log_{{10}} sigma_{{min}}/sigma_{{max}} after equilibration'\n"
                     "set key outside bottom center\n"
                     "plot {} using 1:2:4 with image notitle{}\n",
                     titled("Equilibrated Kalman matrix"), common, axes2, qmap, overlay));
  render(stem + "_pbh", fmt::format("{}{}{}set palette rgbformulae 33,13,10\nset cblabel "
                                    "'log_{{10}} PBH margin'\nset key outside bottom center\n"
                                    "plot {} using 1:2:5 with image notitle{}\n",
                                    titled("PBH margin"), common, axes2, qmap, overlay));
}

}  // namespace

std::array<X6Edge, 2> X6MatlabEdges(const ControllabilityMap& map) {
  std::array<X6Edge, 2> edges;  // [0]: x6 < 0, [1]: x6 > 0
  const std::size_t n6 = map.x6.size();
  for (std::size_t i3 = 0; i3 < map.x3_deg.size(); ++i3)
    for (std::size_t i4 = 0; i4 < map.x4_deg_s.size(); ++i4)
      for (int side = 0; side < 2; ++side) {
        std::optional<double> last_full, first_bad;
        for (std::size_t k = 0; k < n6; ++k) {
          const std::size_t i6 = side == 1 ? k : n6 - 1 - k;
          const double x6 = map.x6[i6];
          if ((side == 1) != (x6 > 0)) continue;
          const ControllabilityPoint& p = map.points[map.index(i3, i4, i6)];
          if (p.rank_matlab == map.state_dim) {
            last_full = x6;
          } else {
            first_bad = x6;
            break;
          }
        }
        X6Edge& e = edges[static_cast<std::size_t>(side)];
        if (!first_bad) continue;
        if (!e.nearest_deficient || std::abs(*first_bad) < std::abs(*e.nearest_deficient)) {
          e.nearest_deficient = first_bad;
          e.last_full = last_full;
          e.at_x3 = map.x3_deg[i3];
          e.at_x4 = map.x4_deg_s[i4];
        }
        if (!e.farthest_deficient || std::abs(*first_bad) > std::abs(*e.farthest_deficient))
          e.farthest_deficient = first_bad;
      }
  return edges;
}

ControllabilityFigureResult MakeControllabilityFigure(const ControllabilityFigureSpec& spec) {
  ControllabilityFigureResult out;
  const std::optional<double> volts = spec.saturation_V;
  if (fs::path(spec.output_base).filename().empty())
    throw InputError("out", "output_base names no file");
  if (spec.run) {
    SimulationOptions sim;
    sim.dt = spec.run->dt;
    sim.duration = spec.run->duration;
    sim.Validate();
  }

  // The map.
  const auto model = std::make_shared<const TwrModel>(spec.robot.Resolve(), spec.sdc);
  PlantFactory factory = [model, volts]() -> std::unique_ptr<SdcPlant> {
    if (!volts) return std::make_unique<TwrModel>(*model);
    return std::make_unique<SaturationAugmentedPlant>(*model, *volts, Eigen::Vector2d(1, 1));
  };
  out.map = ComputeControllabilityMap(factory, spec.map);
  const ControllabilityMap& map = out.map;
  // output_base + suffix is the file <its directory> / (<its name> + suffix), spelled as the
  // caller spelled the directory ("out//" stays "out//"): the path reported is the one given.
  out.map_csv = spec.output_base + "_map.csv";
  WriteFileAtomically(out.map_csv, ControllabilityMapCsv(map), "out");

  // The run on top.
  if (spec.run) {
    TwrScenario scenario;
    scenario.controller = spec.run->controller;
    scenario.design = spec.robot;
    scenario.weights = spec.weights;
    if (spec.run->controller == ControllerKind::kNfoc) scenario.sdc = spec.sdc;
    scenario.saturation_V = volts;
    CareSummary why;
    std::unique_ptr<TwrExperiment> e = TwrExperiment::Build(scenario, &why);
    if (!e) {
      out.design_error = why.BriefReport();
      return out;
    }
    TwrRunOptions run;
    run.pitch_deg = spec.run->pitch_deg;
    run.sim.dt = spec.run->dt;
    run.sim.duration = spec.run->duration;
    out.run = e->Run(run);
    out.trajectory = ControllabilityAlongTrajectory(e->plant(), out.run->sim.trajectory.t,
                                                    out.run->sim.trajectory.x, spec.map.analysis);
    out.trajectory_csv = spec.output_base + "_trajectory.csv";
    WriteFileAtomically(out.trajectory_csv, TrajectoryControllabilityCsv(*out.trajectory), "out");
  }

  // Summaries: where each rule finds the rank deficient.
  const Eigen::Index n = map.state_dim;
  out.matlab.points = out.relative.points = out.scaled.points = map.points.size();
  for (const ControllabilityPoint& p : map.points) {
    if (p.rank_matlab == n && p.matlab_tolerance_ratio > 0 &&
        p.sigma_ratio / p.matlab_tolerance_ratio < out.matlab_margin) {
      out.matlab_margin = p.sigma_ratio / p.matlab_tolerance_ratio;
      out.margin_argmin = p;
    }
    if (p.rank_matlab < n) Add(out.matlab, p);
    if (p.rank_rel < n) Add(out.relative, p);
    if (p.rank_scaled < n) Add(out.scaled, p);
    if (p.sigma_ratio_scaled < out.scaled_min) {
      out.scaled_min = p.sigma_ratio_scaled;
      out.scaled_argmin = p;
    }
    out.scaled_max = std::max(out.scaled_max, p.sigma_ratio_scaled);
    out.pbh_min = std::min(out.pbh_min, p.pbh_margin);
    out.pbh_max = std::max(out.pbh_max, p.pbh_margin);
  }
  out.model_name = volts ? fmt::format("augmented Eq. (17), {:g} V, 6 states", *volts)
                         : std::string("Eq. (3), 5 states");

  std::vector<PlotAxis> free;
  if (!spec.map.x3_deg.fixed()) free.push_back({kAxisX3, "x_3 [deg]", spec.map.x3_deg, map.x3_deg});
  if (!spec.map.x4_deg_s.fixed())
    free.push_back({kAxisX4, "x_4 [deg/s]", spec.map.x4_deg_s, map.x4_deg_s});
  if (spec.map.x6 && !spec.map.x6->fixed()) free.push_back({kAxisX6, "x_6", *spec.map.x6, map.x6});
  if (spec.plot) {
    std::string title = out.model_name;
    if (spec.map.x3_deg.fixed()) title += fmt::format(", x3 = {:g} deg", spec.map.x3_deg.lo);
    if (spec.map.x4_deg_s.fixed()) title += fmt::format(", x4 = {:g} deg/s", spec.map.x4_deg_s.lo);
    if (spec.run)
      title += fmt::format(", run from {:g} deg ({})", spec.run->pitch_deg,
                           ToString(spec.run->controller));
    MakeFigures(spec, free, title, out);
  }

  if (map.has_x6()) out.x6_edges = X6MatlabEdges(map);
  if (out.trajectory) {
    auto outside = [&](const ControllabilityPoint& p) {
      for (const PlotAxis& a : free) {
        const double c = Coordinate(p, a.id);
        if (c < a.values.front() || c > a.values.back()) return true;
      }
      return false;
    };
    const TrajectoryControllability& traj = *out.trajectory;
    for (std::size_t k = 0; k < traj.points.size(); ++k) {
      const ControllabilityPoint& p = traj.points[k];
      if (!Full(p, spec.matlab_rule, n)) {
        ++out.trajectory_deficient;
        if (!out.trajectory_first_deficient_t) out.trajectory_first_deficient_t = traj.t[k];
      }
      out.trajectory_outside += outside(p) ? 1 : 0;
      out.trajectory_scaled_min = std::min(out.trajectory_scaled_min, p.sigma_ratio_scaled);
      out.trajectory_pbh_min = std::min(out.trajectory_pbh_min, p.pbh_margin);
    }
  }
  return out;
}

}  // namespace nfoc
