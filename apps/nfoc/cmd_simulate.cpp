#include <cmath>
#include <iostream>
#include <memory>

#include <fmt/format.h>

#include "commands.hpp"
#include "common.hpp"
#include "nfoc/control/twr_controllers.hpp"
#include "nfoc/error.hpp"
#include "nfoc/io/csv.hpp"
#include "nfoc/sim/twr_run.hpp"

namespace nfoc::cli {

Command AddSimulate(CLI::App& app) {
  struct Opts {
    std::string controller = "nfoc";
    double pitch_deg = 0.0, reference_deg = 0.0, dt = 1e-3, duration = 10.0;
    std::string integrator = "rk4";
    std::string csv;
    bool json = false;
    RobotOptions robot;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand("simulate", "closed-loop run from an initial pitch");
  sub->add_option("--controller", o->controller, "loc or nfoc")->capture_default_str();
  sub->add_option("--pitch", o->pitch_deg, "initial pitch x3 [deg]")
      ->check(RealNumber())
      ->required();
  sub->add_option("--reference", o->reference_deg, "wheel-angle reference r [deg]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--dt", o->dt, "control period and RK4 step [s]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--duration", o->duration, "simulated time [s]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--integrator", o->integrator,
                  "rk4 (control held over each step, the paper's procedure) or adaptive "
                  "(Dormand-Prince, control law evaluated continuously)")
      ->capture_default_str();
  sub->add_option("--csv", o->csv, "write one row per step to this file")->check(NonEmpty());
  sub->add_flag("--json", o->json, "print the run summary as JSON");
  o->robot.Add(*sub);
  return [o]() {
    const ControllerKind kind =
        AsFlag("controller", "--controller", [&] { return ParseControllerKind(o->controller); });
    TwrRunOptions run;
    run.pitch_deg = o->pitch_deg;
    run.reference_deg = o->reference_deg;
    run.sim.dt = o->dt;
    run.sim.duration = o->duration;
    // The summary has all the report needs; only --csv needs every sample (8 MB at 1e5 steps).
    run.sim.record = o->csv.empty() ? Record::kSummary : Record::kTrajectory;
    if (o->integrator == "rk4")
      run.sim.integrator = Integrator::kRk4;
    else if (o->integrator == "adaptive")
      run.sim.integrator = Integrator::kAdaptive;
    else
      throw InputError("--integrator",
                       fmt::format("unknown '{}', expected rk4 or adaptive", o->integrator));
    AsFlag("dt", "--dt", [&] { AsFlag("duration", "--duration", [&] { run.sim.Validate(); }); });
    internal::RequireFinite("--pitch", o->pitch_deg);
    internal::RequireFinite("--reference", o->reference_deg);

    const TwrConfig cfg = o->robot.Load();
    const TwrModel model(cfg.robot.Resolve());
    ControllerDesign design = DesignTwrController(kind, model, cfg.weights);
    if (!design.controller) {
      std::cerr << "nfoc simulate: controller design failed: " << design.summary.BriefReport()
                << "\n";
      // A script asking for JSON still gets an object saying why there was no run.
      if (o->json) {
        nlohmann::json j;
        j["controller"] = o->controller;
        j["stable"] = false;
        j["status"] = "design_failed";
        j["reason"] = "controller design failed: " + design.summary.message;
        j["care"] = ToJson(design.summary);
        std::cout << j.dump(2) << "\n";
      }
      return kExitNumerical;
    }
    const TwrRunResult r = RunTwr(model, *design.controller, run);
    if (!o->csv.empty()) WriteFileAtomically(o->csv, TwrTrajectoryCsv(r), "--csv");
    const TwrMetrics& mt = r.metrics;
    if (o->json) {
      nlohmann::json j;
      j["controller"] = o->controller;
      j["pitch_deg"] = o->pitch_deg;
      j["reference_deg"] = o->reference_deg;
      j["dt"] = o->dt;
      j["duration"] = o->duration;
      j["integrator"] = o->integrator;
      j["stable"] = r.stable;
      j["verdict"] = r.verdict;
      j["criterion"] = run.criterion.Describe();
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
      j["final_state"] = ToJson(mt.final_state);
      std::cout << j.dump(2) << "\n";
    } else {
      auto opt = [](std::optional<double> v) {
        return v ? fmt::format("{:.3f} s", *v) : std::string("not settled");
      };
      // A run stopped as non-finite may end on a NaN state: say so rather than print "nan".
      auto fixed = [](double v, int decimals) {
        return std::isfinite(v) ? fmt::format("{:.{}f}", v, decimals) : std::string("non-finite");
      };
      auto sci = [](double v) {
        return std::isfinite(v) ? fmt::format("{:.3e}", v) : std::string("non-finite");
      };
      std::cout << fmt::format(
          "{} from psi0 = {:g} deg, r = {:g} deg, {} dt = {:g} s, {:g} s\n"
          "  {}\n"
          "  peak |v| = {} V, peak |psi_dot| = {} deg/s, peak |psi| = {} deg\n"
          "  settling (2 % band): psi {}, theta {}\n"
          "  final theta = {} rad, psi = {} rad\n",
          o->controller, o->pitch_deg, o->reference_deg, o->integrator, o->dt, o->duration,
          r.verdict, fixed(mt.peak_voltage_V, 2), fixed(mt.peak_pitch_rate_deg_s, 1),
          fixed(mt.peak_pitch_deg, 2), opt(mt.pitch_settling_time_s), opt(mt.theta_settling_time_s),
          fixed(mt.final_state(0), 4), sci(mt.final_state(2)));
    }
    // A run that did not finish is a numerical outcome, reported above; exit 1 says so.
    return r.sim.status == RunStatus::kCompleted ? 0 : kExitNumerical;
  };
}

}  // namespace nfoc::cli
