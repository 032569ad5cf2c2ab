// nfoc ctrb: controllability maps of Section 4.1 / 4.3 (Figures 2, 15-18) with, optionally, the
// path of a simulated run on top (Figures 5, 7, 9, 10).
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include <fmt/format.h>

#include "commands.hpp"
#include "common.hpp"
#include "nfoc/error.hpp"
#include "nfoc/model/saturation.hpp"
#include "nfoc/twr/controllability_figures.hpp"
#include "nfoc/twr/run.hpp"
#include "nfoc/twr/scenario.hpp"
#include "scenario_options.hpp"

namespace nfoc::cli {

namespace {

namespace fs = std::filesystem;

struct Opts {
  std::string saturation;
  std::string x3_range, x4_range, x6_range;
  bool x6_linear = false;
  std::optional<double> x3_fixed, x4_fixed;
  std::string rank_tolerance = "matlab";
  std::optional<double> trajectory_pitch;
  std::string trajectory_controller = "nfoc";
  std::optional<double> dt;
  double duration = 10.0;
  unsigned threads = 0;
  std::string out;
  bool no_plot = false;
  bool json = false;
  std::string sdc = "paper";
  RobotOptions robot;
};

}  // namespace

Command AddCtrb(CLI::App& app) {
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "ctrb",
      "controllability maps over (x3, x4) or, with --saturation, (x3, x4, x6): Kalman rank by "
      "MATLAB's rule and a relative rule, and two scale-aware measures; CSV and figures");
  sub->add_option("--saturation", o->saturation,
                  "map the augmented model (Eq. 17) with this voltage limit: ev3 (8.3 V), maxon "
                  "(48 V) or volts; the 5-state model (Eq. 3) when absent");
  auto* x3r = sub->add_option("--x3-range", o->x3_range,
                              "pitch grid A:B:N [deg] (default -90:90:181; with --saturation "
                              "and no cross-section -90:90:19)");
  auto* x4r = sub->add_option("--x4-range", o->x4_range,
                              "pitch-rate grid A:B:N [deg/s] (default -12000:12000:241; with "
                              "--saturation and no cross-section -12000:12000:25)");
  sub->add_option("--x6-range", o->x6_range,
                  "x6 grid A:B:N, log-symmetric: N magnitudes from A to B (0 < A < B) and their "
                  "negatives, 2N values (default 1:1e20:201; with no cross-section 1:1e20:41)");
  sub->add_flag("--x6-linear", o->x6_linear, "read --x6-range as a plain linear grid A..B");
  sub->add_option("--x3-fixed", o->x3_fixed, "hold x3 at this pitch [deg] (Figure 17: 0)")
      ->check(RealNumber())
      ->excludes(x3r);
  sub->add_option("--x4-fixed", o->x4_fixed, "hold x4 at this rate [deg/s] (Figure 16: 0)")
      ->check(RealNumber())
      ->excludes(x4r);
  sub->add_option("--rank-tolerance", o->rank_tolerance,
                  "rank rule of the figure: matlab (max(size) eps(norm)) or a relative "
                  "tolerance REL in (0, 1), sigma_i > REL sigma_max (the CSV has both; rank_rel "
                  "uses REL, 1e-14 when matlab)")
      ->capture_default_str();
  sub->add_option("--trajectory-pitch", o->trajectory_pitch,
                  "overlay the path of a closed-loop run from this initial pitch [deg]")
      ->check(RealNumber());
  sub->add_option("--trajectory-controller", o->trajectory_controller, "nfoc or loc")
      ->capture_default_str();
  sub->add_option("--dt", o->dt,
                  "step of the run [s] (default 1e-3; 1e-4 with --saturation, whose x6 pole "
                  "needs it, reading-notes item 13)")
      ->check(RealNumber());
  sub->add_option("--duration", o->duration, "length of the run [s]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--threads", o->threads, "worker threads (0: every core)")->capture_default_str();
  sub->add_option("--out", o->out, "directory for the CSV, the plot data and the figures")
      ->required();
  sub->add_flag("--no-plot", o->no_plot, "write the CSV only (no gnuplot)");
  sub->add_flag("--json", o->json, "print the summary as JSON");
  sub->add_option("--sdc", o->sdc,
                  "the SDC factorisation mapped (and NFOC's on the trajectory): paper, pitch or "
                  "alpha:A (A in [0, 1])")
      ->capture_default_str();
  o->robot.Add(*sub);

  return [o]() {
    // Inputs first, so that a bad flag costs no computation.
    std::optional<double> volts;
    if (!o->saturation.empty()) volts = ParseSaturationVolts(o->saturation);
    const TwrSdc sdc = ParseTwrSdc(o->sdc, "--sdc");
    const bool augmented = volts.has_value();
    const bool section = o->x3_fixed || o->x4_fixed;
    if (!augmented && !o->x6_range.empty())
      throw InputError("--x6-range", "needs --saturation (x6 exists in the augmented model only)");
    if (!augmented && o->x6_linear)
      throw InputError("--x6-linear", "needs --saturation (x6 exists in the augmented model only)");

    ControllabilityMapSpec spec;
    const bool cuboid = augmented && !section;
    spec.x3_deg = o->x3_fixed ? GridAxis::Fixed(*o->x3_fixed)
                  : o->x3_range.empty()
                      ? GridAxis::Linear(-90, 90, cuboid ? 19 : 181)
                      : ParseGridAxis(o->x3_range, "--x3-range", GridAxis::Spacing::kLinear);
    spec.x4_deg_s = o->x4_fixed ? GridAxis::Fixed(*o->x4_fixed)
                    : o->x4_range.empty()
                        ? GridAxis::Linear(-12000, 12000, cuboid ? 25 : 241)
                        : ParseGridAxis(o->x4_range, "--x4-range", GridAxis::Spacing::kLinear);
    if (o->x3_fixed) RequireFiniteFlag("--x3-fixed", *o->x3_fixed);
    if (o->x4_fixed) RequireFiniteFlag("--x4-fixed", *o->x4_fixed);
    if (augmented) {
      const auto spacing =
          o->x6_linear ? GridAxis::Spacing::kLinear : GridAxis::Spacing::kLogSymmetric;
      spec.x6 = o->x6_range.empty() ? GridAxis::LogSymmetric(1.0, 1e20, cuboid ? 41 : 201)
                                    : ParseGridAxis(o->x6_range, "--x6-range", spacing);
    }
    bool matlab_rule = true;
    spec.analysis.relative_tolerance = 1e-14;
    if (o->rank_tolerance != "matlab") {
      matlab_rule = false;
      std::string text = o->rank_tolerance;
      if (!RealNumber()(text).empty())
        throw InputError(
            "--rank-tolerance",
            fmt::format("expected matlab or a number in (0, 1), got '{}'", o->rank_tolerance));
      spec.analysis.relative_tolerance = std::stod(text);
      AsFlag("relative_tolerance", "--rank-tolerance", [&] { spec.analysis.Validate(); });
    }
    spec.parallel.threads = o->threads;
    spec.parallel.progress_label = "ctrb";
    if (o->out.empty()) throw InputError("--out", "is empty");
    const ControllerKind trajectory_kind = AsFlag("controller", "--trajectory-controller", [&] {
      return ParseControllerKind(o->trajectory_controller);
    });
    const double run_dt = o->dt.value_or(augmented ? 1e-4 : 1e-3);
    if (o->trajectory_pitch) {
      StabilityCriterion{}.RequireInitialPitch(*o->trajectory_pitch, "--trajectory-pitch");
      SimulationOptions sim;
      sim.dt = run_dt;
      sim.duration = o->duration;
      AsFlag("dt", "--dt", [&] { AsFlag("duration", "--duration", [&] { sim.Validate(); }); });
    }
    const TwrConfig cfg = o->robot.Load();
    const fs::path dir(o->out);
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (!fs::is_directory(dir))
      throw InputError("--out", fmt::format("cannot create directory '{}'{}", o->out,
                                            ec ? ": " + ec.message() : std::string()));

    ControllabilityFigureSpec fs_spec;
    fs_spec.saturation_V = volts;
    fs_spec.robot = cfg.robot;
    fs_spec.sdc = sdc;
    fs_spec.weights = cfg.weights;
    fs_spec.map = spec;
    fs_spec.matlab_rule = matlab_rule;
    if (o->trajectory_pitch) {
      ControllabilityRunSpec run;
      run.controller = trajectory_kind;
      run.pitch_deg = *o->trajectory_pitch;
      run.dt = run_dt;
      run.duration = o->duration;
      fs_spec.run = run;
    }
    fs_spec.output_base = (dir / "ctrb").string();
    fs_spec.plot = !o->no_plot;
    // Library fields to the flags that set them, so an error names what to change.
    const ControllabilityFigureResult r = AsFlag("out", "--out", [&] {
      return AsFlag("dt", "--dt", [&] {
        return AsFlag("duration", "--duration", [&] {
          return AsFlag("grid", "--x3-range/--x4-range/--x6-range", [&] {
            return AsFlag("x6", "--x6-range", [&] {
              return AsFlag("x4_deg_s", "--x4-range", [&] {
                return AsFlag("x3_deg", "--x3-range",
                              [&] { return MakeControllabilityFigure(fs_spec); });
              });
            });
          });
        });
      });
    });
    if (r.design_error) {
      std::cerr << "nfoc ctrb: controller design failed: " << *r.design_error << "\n";
      return kExitNumerical;
    }
    if (o->json)
      std::cout << ControllabilityFigureJson(fs_spec, r).dump(2) << "\n";
    else
      std::cout << ControllabilityFigureReport(fs_spec, r);
    if (!r.figure_errors.empty()) {
      for (const std::string& e : r.figure_errors)
        std::cerr << "nfoc ctrb: figure not made: " << OneLine(e) << "\n";
      std::cerr << "nfoc ctrb: the CSV files are written; --no-plot skips the figures\n";
      return kExitNumerical;
    }
    return 0;
  };
}

}  // namespace nfoc::cli
