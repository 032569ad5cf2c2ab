#include <charconv>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <memory>
#include <optional>

#include <fmt/format.h>

#include "commands.hpp"
#include "common.hpp"
#include "nfoc/error.hpp"
#include "nfoc/io/csv.hpp"
#include "nfoc/twr/config.hpp"
#include "nfoc/twr/run.hpp"
#include "nfoc/twr/scenario.hpp"
#include "nfoc/twr/sensed_controller.hpp"
#include "scenario_options.hpp"

namespace nfoc::cli {

Command AddSimulate(CLI::App& app) {
  struct Opts {
    ScenarioOptions scenario;
    double pitch_deg = 0.0, reference_deg = 0.0, dt = 1e-3, duration = 10.0;
    std::string integrator = "rk4", hold = "control";
    SamplingOptions sampling;
    std::string csv;
    bool json = false;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand("simulate", "closed-loop run from an initial pitch");
  o->scenario.Add(*sub);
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
  AddHoldOption(*sub, o->hold);
  o->sampling.Add(*sub);
  sub->add_option("--csv", o->csv, "write one row per step to this file")->check(NonEmpty());
  sub->add_flag("--json", o->json, "print the run summary as JSON");
  return [o]() {
    TwrScenario scenario =
        AsFlag("controller", "--controller", [&] { return o->scenario.Build(); });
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
    o->sampling.Apply(o->scenario, scenario, run.sim, o->reference_deg);
    ApplyHold(o->hold, run.sim);
    run.criterion.RequireInitialPitch(o->pitch_deg, "--pitch");
    RequireFiniteFlag("--reference", o->reference_deg);

    CareSummary design;
    std::unique_ptr<TwrExperiment> e = TwrExperiment::Build(scenario, &design);
    const std::string& controller = o->scenario.controller;
    if (!e) {
      std::cerr << "nfoc simulate: controller design failed: " << design.BriefReport() << "\n";
      // A script asking for JSON still gets an object saying why there was no run.
      if (o->json) {
        nlohmann::json j;
        j["controller"] = controller;
        j["stable"] = false;
        j["status"] = "design_failed";
        j["reason"] = "controller design failed: " + design.message;
        j["care"] = CareSummaryJson(design);
        std::cout << j.dump(2) << "\n";
      }
      return kExitNumerical;
    }
    const TwrRunResult r = e->Run(run);
    const SensedController* sensed = e->sensed();
    const EstimationStats* est =
        sensed && sensed->options().estimator != EstimatorKind::kExact ? &sensed->stats() : nullptr;
    if (!o->csv.empty()) WriteFileAtomically(o->csv, TwrTrajectoryCsv(r), "--csv");
    if (o->json) {
      nlohmann::json j;
      j["controller"] = controller;
      j["scenario"] = scenario.Describe();
      j["pitch_deg"] = o->pitch_deg;
      j["reference_deg"] = o->reference_deg;
      j["dt"] = o->dt;
      j["duration"] = o->duration;
      j["integrator"] = o->integrator;
      j["hold"] = ToString(run.sim.hold);
      j["period"] =
          o->sampling.period ? nlohmann::json(*o->sampling.period) : nlohmann::json(nullptr);
      j["compute_delay"] = o->sampling.compute_delay;
      if (scenario.controller == ControllerKind::kLoc)
        j["loc_design"] = ToString(scenario.loc_design);
      if (scenario.controller == ControllerKind::kNfoc)
        j["nfoc_design"] = ToString(scenario.nfoc_design);
      j["sensors"] = sensed ? ToString(sensed->options().sensors) : "ideal";
      j["estimator"] = sensed ? ToString(sensed->options().estimator) : "exact";
      if (sensed) j["seed"] = scenario.sensor_seed;
      if (sensed && sensed->options().sensors == SensorSet::kEv3)
        j["battery_V"] = sensed->options().params.drive.battery_V;
      j["saturation_V"] = NumberOrNull(scenario.saturation_V);
      if (est) {
        j["estimation"] = {
            {"peak_pitch_error_deg", est->peak_abs_pitch_error_rad * kRadToDeg},
            {"rms_pitch_error_deg", est->rms_pitch_error_rad() * kRadToDeg},
            {"samples", est->samples},
        };
      }
      j["criterion"] = run.criterion.Describe();
      j.update(TwrRunResultJson(r));
      std::cout << j.dump(2) << "\n";
    } else {
      const std::string sampled =
          o->sampling.period
              ? fmt::format(", period {:g} s{}{}", *o->sampling.period,
                            o->sampling.compute_delay ? " (one period's delay)" : "",
                            scenario.loc_design == LocDesign::kDiscrete     ? ", discrete LQR"
                            : scenario.nfoc_design == NfocDesign::kDiscrete ? ", discrete SDRE"
                                                                            : "")
              : std::string();
      std::cout << fmt::format("{} from psi0 = {:g} deg, r = {:g} deg, {} dt = {:g} s{}, {:g} s\n",
                               controller, o->pitch_deg, o->reference_deg, o->integrator, o->dt,
                               sampled, o->duration)
                << TwrRunReport(r);
      if (sensed) {
        const SensorLoopOptions& loop = sensed->options();
        std::cout << fmt::format("  sensors {}{}, estimator {}, seed {}\n", ToString(loop.sensors),
                                 loop.sensors == SensorSet::kEv3
                                     ? fmt::format(" ({:g} V battery)", loop.params.drive.battery_V)
                                     : std::string(),
                                 ToString(loop.estimator), scenario.sensor_seed);
      }
      if (est)
        std::cout << fmt::format("  pitch estimate error: peak {:.3f} deg, rms {:.3f} deg\n",
                                 est->peak_abs_pitch_error_rad * kRadToDeg,
                                 est->rms_pitch_error_rad() * kRadToDeg);
      if (r.precision) std::cout << "  " << DescribePrecisionCounts(*r.precision) << "\n";
    }
    // A run that did not finish is a numerical outcome, reported above; exit 1 says so.
    return r.sim.status == RunStatus::kCompleted ? 0 : kExitNumerical;
  };
}

}  // namespace nfoc::cli
