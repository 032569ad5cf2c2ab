#include "scenario_options.hpp"

#include <cmath>

#include <fmt/format.h>

#include "nfoc/error.hpp"
#include "nfoc/twr/config.hpp"

namespace nfoc::cli {

double ParseSaturationVolts(const std::string& text) {
  if (text == "ev3") return kEv3MotorVolts;
  if (text == "maxon") return kMaxonEc60Volts;
  std::size_t used = 0;
  double v = 0.0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || !std::isfinite(v) || v <= 0.0)
    throw InputError(
        "--saturation",
        fmt::format("expected ev3, maxon or a positive number of volts, got '{}'", text));
  return v;
}

void ScenarioOptions::Add(CLI::App& app) {
  app.add_option("--controller", controller, "loc or nfoc")->capture_default_str();
  app.add_option("--saturation", saturation,
                 "motor voltage limit: ev3 (8.3 V), maxon (48 V) or volts; none when absent");
  app.add_option("--saturation-model", saturation_model,
                 "LOC under a limit: augmented (LQR on Eq. 16 at the origin) or clip")
      ->capture_default_str();
  app.add_option("--qc", qc, "Q_c's last entry: printed (2 phi^2 R11) or energy (2 R11 phi^2/x6^2)")
      ->capture_default_str();
  app.add_flag("--uncertain", uncertain,
               "run on the robot of Section 4.3's robustness test (M + 0.12 kg, H + 5 cm), "
               "designed on the nominal one");
  app.add_option("--plant-params", plant_params,
                 "run on this built-in set instead (ev3, nxtway-gs)");
  app.add_option("--plant-config", plant_config, "run on this TOML robot instead");
  app.add_option("--precision", precision,
                 "NFOC where double precision cannot certify the Riccati solution: auto (raise "
                 "the MPFR working precision until it certifies), double (stop the run) or a "
                 "fixed number of bits")
      ->capture_default_str();
  app.add_option("--max-precision", max_precision,
                 "with --precision auto: the most bits tried before the run stops")
      ->capture_default_str();
  app.add_option("--sdc", sdc,
                 "NFOC's SDC factorisation of Eq. (3): paper (the centripetal terms x4^2 sin x3 in "
                 "the pitch-rate column), pitch (in the pitch column) or alpha:A, the blend with "
                 "the share A in [0, 1] in the pitch-rate column")
      ->capture_default_str();
  app.add_option("--q-schedule", q_schedule,
                 "NFOC's state-dependent Q(x): none, or B[,W]: the balance weights q33, q44 times "
                 "1 + B x3^2 and the wheel weights q11, q22, q55 times 1 + W x3^2, x3 the pitch "
                 "in rad, each gain in [-0.18, 1e4]")
      ->capture_default_str();
  robot.Add(app);
}

TwrScenario ScenarioOptions::Build() const {
  TwrScenario s;
  s.controller = ParseControllerKind(controller);
  const TwrConfig design = robot.Load();
  s.design = design.robot;
  s.weights = design.weights;
  if (!saturation.empty()) s.saturation_V = ParseSaturationVolts(saturation);
  s.saturation_model = ParseSaturationModel(saturation_model);
  s.qc = ParseQcReading(qc);
  s.sdc = ParseTwrSdc(sdc, "--sdc");
  s.q_schedule = ParseTwrQSchedule(q_schedule, "--q-schedule");
  if (uncertain && (!plant_params.empty() || !plant_config.empty()))
    throw InputError("--uncertain", "give either --uncertain or --plant-params/--plant-config");
  if (uncertain) s.plant = UncertainSpec(s.design);
  if (!plant_params.empty() || !plant_config.empty()) {
    TwrConfig plant;
    plant.robot = PresetSpec(plant_params.empty() ? "ev3" : plant_params);
    if (!plant_config.empty()) plant = LoadTwrConfig(plant_config, plant);
    s.plant = plant.robot;
  }
  s.precision = ParsePrecision(precision, "--precision");
  s.precision.max_bits = max_precision;
  if (s.precision.mode == PrecisionMode::kAuto) {
    if (std::string why; !s.precision.IsValid(&why)) throw InputError("--max-precision", why);
  }
  // The scenario refuses an SDC or Q(x) on LOC; the user changes the flag.
  AsFlag("sdc", "--sdc", [&] { AsFlag("q-schedule", "--q-schedule", [&] { s.Validate(); }); });
  return s;
}

void SamplingOptions::Add(CLI::App& app, bool with_seed) {
  app.add_option("--period", period,
                 "controller sample period [s], a whole multiple of --dt (then at most 1 ms): "
                 "the control is held between samples (zero-order hold); absent: updated every "
                 "--dt step (rk4) or continuously (adaptive)")
      ->check(RealNumber());
  app.add_flag("--compute-delay", compute_delay,
               "with --period: apply each sample's control one period later (zero before)");
  app.add_option("--loc-design", loc_design,
                 "LOC's gain: continuous (the CARE, the paper's) or discrete (the DARE of the "
                 "zero-order-hold model at --period)")
      ->capture_default_str();
  app.add_option("--nfoc-design", nfoc_design,
                 "NFOC's gain at each sample: continuous (the CARE of the frozen A(x), B(x), the "
                 "paper's) or discrete (the DARE of their zero-order-hold model at --period)")
      ->capture_default_str();
  app.add_option("--sensors", sensors,
                 "ideal (the controller's command and the state as they are) or ev3 (the EV3 "
                 "gyro, encoders and battery-scaled duty drive of the [sensors] table)")
      ->capture_default_str();
  app.add_option("--estimator", estimator,
                 "what the controller sees: exact (the state), gyro (integrated gyro rate with a "
                 "calibrated bias, wheel angle from the encoders) or ekf (an extended Kalman "
                 "filter on the five-state model); default ekf with --sensors ev3, else exact");
  app.add_option("--battery", battery,
                 "the battery voltage [V], in (0, 20]: behind duty 100 % with --sensors ev3 "
                 "(default the [sensors] table's battery_V, 8.3), and the limit lambda when no "
                 "--saturation is given")
      ->check(RealNumber());
  if (with_seed)
    app.add_option("--seed", seed,
                   "the sensor noise's seed, a whole number; a run's noise derives from it and "
                   "its initial condition only")
        ->capture_default_str();
}

bool SamplingOptions::Sensed() const {
  return sensors != "ideal" || (!estimator.empty() && estimator != "exact");
}

void SamplingOptions::Apply(const ScenarioOptions& flags, TwrScenario& scenario,
                            SimulationOptions& sim, double reference_deg) const {
  if (period) {
    if (!(*period > 0.0) || !std::isfinite(*period))
      throw InputError("--period", fmt::format("must be positive, got {}", *period));
    sim.control_period = *period;
  }
  sim.compute_delay = compute_delay;
  AsFlag("dt", "--dt", [&] {
    AsFlag("duration", "--duration", [&] {
      AsFlag("control_period", "--period",
             [&] { AsFlag("compute_delay", "--compute-delay", [&] { sim.Validate(); }); });
    });
  });
  scenario.control_period = sim.control_period;
  AsFlag("loc_design", "--loc-design", [&] { scenario.loc_design = ParseLocDesign(loc_design); });
  AsFlag("nfoc_design", "--nfoc-design",
         [&] { scenario.nfoc_design = ParseNfocDesign(nfoc_design); });

  SensorLoopOptions loop;
  loop.sensors = AsFlag("sensors", "--sensors", [&] { return ParseSensorSet(sensors); });
  loop.estimator = loop.sensors == SensorSet::kEv3 ? EstimatorKind::kEkf : EstimatorKind::kExact;
  if (!estimator.empty())
    loop.estimator = AsFlag("estimator", "--estimator", [&] { return ParseEstimator(estimator); });
  if (battery) {
    if (!(*battery > 0.0 && *battery <= 20.0))
      throw InputError("--battery", fmt::format("must be in (0, 20] V, got {}", *battery));
    if (flags.saturation.empty()) {
      scenario.saturation_V = *battery;
    } else if (loop.sensors != SensorSet::kEv3) {
      throw InputError("--battery",
                       "does nothing here: --saturation sets the limit and only --sensors ev3 "
                       "has a battery");
    }
  }
  const std::uint64_t noise_seed = ParseSeed(seed);
  if (loop.sensors != SensorSet::kIdeal || loop.estimator != EstimatorKind::kExact) {
    // The sensors belong to the robot that runs: the plant's config when there is one.
    const std::string& config =
        flags.plant_config.empty() ? flags.robot.config : flags.plant_config;
    if (!config.empty()) loop.params = LoadTwrConfig(config, TwrConfig{}).sensors;
    if (battery) loop.params.drive.battery_V = *battery;
    AsFlag("sensors.battery_V", "--battery", [&] { loop.params.Validate(); });
    // One Compute() a period, or a step of the fixed-step loop; the adaptive loop calls the
    // controller at every stage, which no brick does.
    if (sim.control_period == 0.0 && sim.integrator != Integrator::kRk4)
      throw InputError("--sensors", "needs --period or --integrator rk4");
    loop.period_s = sim.control_period > 0.0 ? sim.control_period : sim.dt;
    loop.reference_rad = reference_deg * kDegToRad;
    scenario.sensing = loop;
    scenario.sensor_seed = noise_seed;
  }
  AsFlag("loc_design", "--loc-design", [&] {
    AsFlag("nfoc_design", "--nfoc-design", [&] {
      AsFlag("saturation", flags.saturation.empty() ? "--battery" : "--saturation",
             [&] { scenario.Validate(); });
    });
  });
}

}  // namespace nfoc::cli
