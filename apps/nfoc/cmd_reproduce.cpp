#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include <fmt/format.h>

#include "commands.hpp"
#include "common.hpp"
#include "nfoc/model/saturation.hpp"
#include "nfoc/twr/controllability_figures.hpp"
#include "nfoc/twr/paper_reproduction.hpp"

namespace nfoc::cli {

namespace {

namespace fs = std::filesystem;

// Where full MATLAB rank ends along x6 on one cross-section, refined between the grid values.
struct SectionEdges {
  std::optional<double> negative, positive;          ///< last full-rank x6 before the first drop
  std::optional<double> negative_bad, positive_bad;  ///< the first deficient x6 found
};

struct MapState {
  std::optional<SectionEdges> fig16, fig17;
};

// The grids are modest on purpose: all nine maps together should cost well under a minute on
// two cores. The 5-state rank first drops near |x4| = 24000 deg/s, so +-40000 shows where.
ControllabilityMapSpec PlainGrid() {
  ControllabilityMapSpec m;
  m.x3_deg = GridAxis::Linear(-90, 90, 91);
  m.x4_deg_s = GridAxis::Linear(-40000, 40000, 161);
  return m;
}

// The paper's asterisks in Figure 17 sit at x4 = -200 deg/s, the edge of its x4 range.
ControllabilityMapSpec AugmentedGrid(bool fix_x3, bool fix_x4) {
  ControllabilityMapSpec m;
  m.x3_deg = fix_x3 ? GridAxis::Fixed(0) : GridAxis::Linear(-90, 90, fix_x4 ? 91 : 19);
  m.x4_deg_s = fix_x4 ? GridAxis::Fixed(0) : GridAxis::Linear(-200, 200, fix_x3 ? 81 : 21);
  m.x6 = GridAxis::LogSymmetric(1.0, 1e20, fix_x3 || fix_x4 ? 201 : 41);
  return m;
}

// The grid finds the edge to a tenth of a decade; a linear grid between the last full and the
// first deficient value on each side narrows it to under 1 % of its size.
SectionEdges Refine(const ControllabilityFigureResult& r, const ControllabilityMapSpec& grid,
                    unsigned threads) {
  SectionEdges s;
  const auto model = std::make_shared<const TwrModel>(Ev3Spec().Resolve());
  PlantFactory factory = [model]() -> std::unique_ptr<SdcPlant> {
    return std::make_unique<SaturationAugmentedPlant>(*model, kEv3MotorVolts,
                                                      Eigen::Vector2d(1, 1));
  };
  for (int side = 0; side < 2; ++side) {
    const X6Edge& e = r.x6_edges[static_cast<std::size_t>(side)];
    if (!e.nearest_deficient) continue;
    std::optional<double>& full = side ? s.positive : s.negative;
    std::optional<double>& bad = side ? s.positive_bad : s.negative_bad;
    full = e.last_full;
    bad = e.nearest_deficient;
    if (!e.last_full) continue;
    ControllabilityMapSpec fine = grid;
    const double a = std::abs(*e.last_full), b = std::abs(*e.nearest_deficient);
    fine.x6 = side ? GridAxis::Linear(a, b, 201) : GridAxis::Linear(-b, -a, 201);
    fine.parallel.threads = threads;
    const std::array<X6Edge, 2> f = X6MatlabEdges(ComputeControllabilityMap(factory, fine));
    const X6Edge& fe = f[static_cast<std::size_t>(side)];
    if (fe.nearest_deficient) {
      bad = fe.nearest_deficient;
      if (fe.last_full) full = fe.last_full;
    }
  }
  return s;
}

struct MapFigure {
  std::string name;  ///< fig02, ...: the rank figure is <name>.png
  std::string title;
  std::optional<double> volts;
  ControllabilityMapSpec grid;
  std::optional<double> run_pitch_deg;
  std::optional<SectionEdges> MapState::*edges = nullptr;  ///< refine and keep the x6 edges
};

std::vector<std::string> Draw(const MapFigure& f, const std::string& out_dir, unsigned threads,
                              MapState& state) {
  try {
    ControllabilityFigureSpec s;
    s.saturation_V = f.volts;
    s.map = f.grid;
    s.map.analysis.relative_tolerance = 1e-14;
    s.map.parallel.threads = threads;
    if (f.run_pitch_deg) {
      ControllabilityRunSpec run;
      run.pitch_deg = *f.run_pitch_deg;
      run.dt = 1e-4;
      // The path has settled onto the origin by 3 s; the last 7 s of the 10 s runs would cost
      // 100 k more CARE solves and add no point to the picture.
      run.duration = 3.0;
      s.run = run;
    }
    s.output_base = (fs::path(out_dir) / f.name).string();
    s.rank_suffix = "";
    s.heat_maps = false;
    s.title_prefix = f.title + ": ";
    if (f.volts && !f.grid.x3_deg.fixed() && !f.grid.x4_deg_s.fixed()) s.width = s.height = 900;
    const ControllabilityFigureResult r = MakeControllabilityFigure(s);
    if (r.design_error) std::cerr << "warning: " << f.name << ": design failed\n";
    for (const std::string& e : r.figure_errors)
      std::cerr << "warning: " << f.name << ": " << OneLine(e) << "\n";
    if (f.edges) state.*f.edges = Refine(r, s.map, threads);
    std::vector<std::string> files;
    for (const std::string& p : r.figures) files.push_back(fs::path(p).filename().string());
    return files;
  } catch (const std::exception& e) {
    // A map that cannot be drawn costs its figure, not the report.
    std::cerr << "warning: " << f.name << ": " << OneLine(e.what()) << "\n";
    return {};
  }
}

Claim EdgesClaim(const MapState& state) {
  Claim c{"ctrb-x6-edges",
          "Sec. 4.3, Figs. 16-17",
          "8.3 V augmented model: full rank ends at the red asterisks, x6 ~ -8.4e15 and 8.6e15",
          "-8.4e15 / 8.6e15",
          "",
          "MATLAB rank rule; x6 log grid 1..1e20 (201 magnitudes a side), then 201 linear values "
          "between the last full and first deficient grid value; Fig. 16: x4 = 0, x3 in "
          "[-90, 90]; Fig. 17: x3 = 0, x4 in [-200, 200] deg/s",
          ""};
  auto fmt_edge = [](const std::optional<double>& v) {
    return v ? fmt::format("{:.2e}", *v) : std::string("none");
  };
  double worst = 0.0;
  bool complete = true;
  std::string ours;
  for (const auto& [label, sec] :
       {std::pair{"Fig. 16", &state.fig16}, std::pair{"Fig. 17", &state.fig17}}) {
    if (!*sec) {
      complete = false;
      ours += fmt::format("{}{}: not drawn", ours.empty() ? "" : "; ", label);
      continue;
    }
    const SectionEdges& s = **sec;
    ours += fmt::format("{}{}: {} / {}", ours.empty() ? "" : "; ", label, fmt_edge(s.negative),
                        fmt_edge(s.positive));
    if (!s.negative || !s.positive) {
      complete = false;
      continue;
    }
    worst = std::max(
        {worst, std::abs(*s.negative / -8.4e15 - 1.0), std::abs(*s.positive / 8.6e15 - 1.0)});
  }
  c.ours = ours;
  c.verdict = !complete       ? "not reproduced: no edge found on the grid"
              : worst <= 0.05 ? fmt::format("matches (within {:.1f} %)", 100 * worst)
                              : fmt::format("differs by up to {:.0f} %", 100 * worst);
  c.outcome = !complete       ? ClaimOutcome::kNotReproducible
              : worst <= 0.05 ? ClaimOutcome::kMatches
                              : ClaimOutcome::kDiffers;
  if (!complete)
    c.reason = "no edge found on the grid";
  else if (worst > 0.05)
    c.reason = fmt::format("an edge {:.0f} % from the paper's", 100 * worst);
  c.figures = {"fig16", "fig17"};
  return c;
}

}  // namespace

Command AddReproduce(CLI::App& app) {
  struct Opts {
    std::string out = "out";
    bool quick = false;
    unsigned threads = 0;
    std::string recorded = NFOC_RECORDED_RANGES_DIR;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "reproduce", "re-measure every claim of the paper, redraw its figures, write a report");
  sub->add_option("--out", o->out, "output directory")->capture_default_str();
  sub->add_flag("--quick", o->quick, "coarser resolution and shorter step ladders");
  sub->add_option("--threads", o->threads, "worker threads (0: every core)")->capture_default_str();
  sub->add_option("--recorded", o->recorded,
                  "directory of recorded range ladders (one `nfoc range --json` rung per file, "
                  "format in nfoc/twr/recorded_ranges.hpp) shown beside the claims; empty: none. "
                  "The default is the source tree's results/ranges, skipped when it is absent")
      ->capture_default_str();
  return [o]() {
    ReproduceOptions ro;
    ro.out_dir = o->out;
    ro.quick = o->quick;
    ro.threads = o->threads;
    // Only a directory asked for by name must exist: an installed nfoc has no source tree.
    std::error_code ec;
    const bool is_default = o->recorded == NFOC_RECORDED_RANGES_DIR;
    if (!is_default || fs::is_directory(o->recorded, ec)) ro.recorded_dir = o->recorded;
    if (is_default && ro.recorded_dir.empty())
      std::cerr << "note: no recorded range ladders at " << o->recorded << "\n";
    // The controllability maps of Sections 4.1 and 4.3, the same grids with or without --quick.
    const std::vector<MapFigure> maps = {
        {"fig02", "Figure 2", std::nullopt, PlainGrid(), std::nullopt},
        {"fig05", "Figure 5", std::nullopt, PlainGrid(), 30.0},
        {"fig07", "Figure 7", std::nullopt, PlainGrid(), 87.2},
        {"fig09", "Figure 9", std::nullopt, PlainGrid(), 87.3},
        {"fig10", "Figure 10", std::nullopt, PlainGrid(), 90.0},
        {"fig15", "Figure 15", kEv3MotorVolts, AugmentedGrid(false, false), std::nullopt},
        {"fig16", "Figure 16", kEv3MotorVolts, AugmentedGrid(false, true), std::nullopt,
         &MapState::fig16},
        {"fig17", "Figure 17", kEv3MotorVolts, AugmentedGrid(true, false), std::nullopt,
         &MapState::fig17},
        {"fig18", "Figure 18", kMaxonEc60Volts, AugmentedGrid(false, false), std::nullopt},
    };
    auto state = std::make_shared<MapState>();
    for (const MapFigure& f : maps)
      ro.extra_figures.push_back([f, state, threads = o->threads](const std::string& dir) {
        return Draw(f, dir, threads, *state);
      });
    ro.extra_claims.push_back([state] { return std::vector<Claim>{EdgesClaim(*state)}; });
    const ReproduceReport rep =
        AsFlag("recorded_dir", "--recorded", [&] { return ReproducePaper(ro); });
    for (const auto& c : rep.claims)
      std::cout << fmt::format("{:<26} paper {:<14} ours {:<14} {}\n", c.id, c.paper, c.ours,
                               c.verdict.substr(0, c.verdict.find(". ")));
    std::cout << fmt::format("{} figures, report in {}/README.md and {}/index.html ({:.0f} s)\n",
                             rep.figures.size(), o->out, o->out, rep.seconds);
    for (const auto& w : rep.warnings) std::cerr << "warning: " << w << "\n";
    return 0;
  };
}

}  // namespace nfoc::cli
