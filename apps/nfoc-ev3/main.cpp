// nfoc-ev3: balances the two-wheel robot on the EV3 brick (ev3dev), with LOC or NFOC designed
// from the same robot TOML and controller flags as `nfoc`. README, "On the EV3".
// Exit codes: 0 the run ended as asked (duration, SIGINT/SIGTERM); 1 a safety stop or a design
// with no solution (the reason on stdout); 2 bad input, the brick's devices included (a one-line
// error naming the flag or the path; the motors untouched).
#include <sched.h>

#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include <fmt/format.h>
#include <CLI/CLI.hpp>

#include "../nfoc/common.hpp"
#include "../nfoc/scenario_options.hpp"
#include "nfoc/error.hpp"
#include "nfoc/ev3/gain_table.hpp"
#include "nfoc/ev3/runtime.hpp"
#include "nfoc/ev3/sysfs.hpp"
#include "nfoc/twr/scenario.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
extern "C" void OnSignal(int) {
  g_stop = 1;
}

constexpr double kDeg = 0.017453292519943295;

struct Opts {
  nfoc::cli::ScenarioOptions scenario;
  std::string root = "/", loc_design = "continuous", log;
  nfoc::ev3::Ev3Ports ports;
  nfoc::ev3::RuntimeOptions run;
  double pitch_deg = 0.0, fall_pitch_deg = 45.0;
  int priority = 0;
  std::string nfoc_update = "table";
  nfoc::ev3::GainTableOptions table;
  double table_pitch_deg = 45.0, table_rate_deg_s = 400.0;
};

int Run(const Opts& o) {
  using namespace nfoc;
  if (o.scenario.uncertain || !o.scenario.plant_params.empty() || !o.scenario.plant_config.empty())
    throw InputError("--uncertain",
                     "the brick runs the robot it is on: no --uncertain, "
                     "--plant-params or --plant-config");
  TwrScenario scenario =
      cli::AsFlag("controller", "--controller", [&] { return o.scenario.Build(); });
  scenario.control_period = o.run.period_s;
  cli::AsFlag("loc_design", "--loc-design", [&] {
    scenario.loc_design = ParseLocDesign(o.loc_design);
    scenario.Validate();
  });
  ev3::RuntimeOptions run = o.run;
  run.initial_pitch_rad = o.pitch_deg * kDeg;
  run.fall_pitch_rad = o.fall_pitch_deg * kDeg;
  run.stop_flag = &g_stop;
  cli::AsFlag("period", "--period", [&] {
    cli::AsFlag("fall_pitch", "--fall-pitch",
                [&] { cli::AsFlag("gyro_sign", "--gyro-sign", [&] { run.Validate(); }); });
  });

  if (o.nfoc_update != "table" && o.nfoc_update != "direct")
    throw InputError("--nfoc-update",
                     fmt::format("expected table or direct, got '{}'", o.nfoc_update));

  // The devices before anything else touches them: a missing attribute or a wrong sensor
  // stops here, with the motors untouched.
  std::string why;
  const std::optional<ev3::Ev3Brick> brick = ev3::Ev3Brick::Open(o.root, o.ports, &why);
  if (!brick) throw InputError("--sysfs-root", why);

  CareSummary design;
  std::unique_ptr<TwrExperiment> e = TwrExperiment::Build(scenario, &design);
  if (!e) {
    std::string stop;
    brick->Stop(&stop);
    std::cerr << "nfoc-ev3: controller design failed: " << design.BriefReport() << "\n";
    return cli::kExitNumerical;
  }
  if (e->controller().state_dim() != 5)
    throw InputError("--saturation-model",
                     "the brick drives motor voltages: LOC or NFOC without a limit, or "
                     "--saturation-model clip (the augmented design drives w)");

  // NFOC: the gain table (a direct update is over a quarter of the EV3's 4 ms period).
  Controller* controller = &e->controller();
  std::unique_ptr<ev3::GainTableController> table;
  if (scenario.controller == ControllerKind::kNfoc && o.nfoc_update == "table") {
    ev3::GainTableOptions t = o.table;
    t.pitch_max_rad = o.table_pitch_deg * kDeg;
    t.rate_max_rad_s = o.table_rate_deg_s * kDeg;
    cli::AsFlag("table_nodes", "--table-nodes", [&] {
      cli::AsFlag("table_pitch", "--table-pitch",
                  [&] { cli::AsFlag("table_rate", "--table-rate", [&] { t.Validate(); }); });
    });
    timespec t0{}, t1{};
    clock_gettime(CLOCK_MONOTONIC, &t0);
    table = ev3::GainTableController::Build(e->controller(), t, &why);
    clock_gettime(CLOCK_MONOTONIC, &t1);
    if (!table) {
      std::cerr << "nfoc-ev3: gain table failed: " << why << "\n";
      return cli::kExitNumerical;
    }
    std::cerr << fmt::format(
        "nfoc-ev3: gain table {} x {} over +-{:g} deg, +-{:g} deg/s in {:.2f} s\n", t.pitch_nodes,
        t.rate_nodes, o.table_pitch_deg, o.table_rate_deg_s,
        (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec));
    controller = table.get();
  }

  std::unique_ptr<std::FILE, int (*)(std::FILE*)> log(nullptr, &std::fclose);
  static char log_buffer[1 << 16];  // rows reach the card in large writes, not one a sample
  if (!o.log.empty()) {
    log.reset(std::fopen(o.log.c_str(), "w"));
    if (!log) throw InputError("--log", fmt::format("cannot write '{}'", o.log));
    std::setvbuf(log.get(), log_buffer, _IOFBF, sizeof log_buffer);
    run.log = log.get();
  }

  if (o.priority > 0) {  // ev3dev's other processes would otherwise delay the loop's wake-ups
    sched_param p{};
    p.sched_priority = o.priority;
    if (sched_setscheduler(0, SCHED_FIFO, &p) != 0)
      std::cerr << "nfoc-ev3: warning: SCHED_FIFO priority " << o.priority
                << " refused (run as root); running at normal priority\n";
  }

  struct sigaction sa {};
  sa.sa_handler = OnSignal;  // no SA_RESTART: a signal ends the loop's sleep at once
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);

  std::cerr << fmt::format(
      "nfoc-ev3: {} at {:g} ms; hold the robot still at {:g} deg for "
      "{:g} s\n",
      scenario.Describe(), run.period_s * 1e3, o.pitch_deg, run.calibration_s);
  const ev3::RuntimeSummary s = ev3::RunBalancer(*brick, *controller, run);
  std::cout << fmt::format(
      "nfoc-ev3: {}: {}; {} samples, {} overruns, loop mean {:.3f} ms max {:.3f} ms, compute "
      "mean {:.3f} ms max {:.3f} ms, gyro bias {:.3f} deg/s, motors {}\n",
      ev3::ToString(s.end), s.reason, s.samples, s.overruns, s.mean_loop_s * 1e3,
      s.max_loop_s * 1e3, s.mean_compute_s * 1e3, s.max_compute_s * 1e3, s.bias_rad_s / kDeg,
      s.motors_stopped ? "stopped" : "NOT STOPPED (" + s.stop_error + ")");
  if (!s.motors_stopped) return cli::kExitNumerical;
  return ev3::ExitCode(s.end);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace nfoc;
  CLI::App app{"nfoc-ev3: balance the two-wheel robot on an ev3dev EV3 brick"};
  auto o = std::make_shared<Opts>();
  o->scenario.Add(app);
  app.add_option("--sysfs-root", o->root, "prefix of every device path")->capture_default_str();
  app.add_option("--period", o->run.period_s, "sample period [s]")
      ->check(cli::RealNumber())
      ->capture_default_str();
  app.add_option("--loc-design", o->loc_design,
                 "LOC's gain: continuous (the CARE) or discrete (the DARE at --period)")
      ->capture_default_str();
  app.add_option("--duration", o->run.duration_s, "balancing time [s]; 0: until SIGINT/SIGTERM")
      ->check(cli::RealNumber())
      ->capture_default_str();
  app.add_option("--calibration", o->run.calibration_s,
                 "gyro bias calibration with the robot held still [s]")
      ->check(cli::RealNumber())
      ->capture_default_str();
  app.add_option("--pitch", o->pitch_deg, "the pitch the robot is held at and released from [deg]")
      ->check(cli::RealNumber())
      ->capture_default_str();
  app.add_option("--gyro-sign", o->run.gyro_sign, "1 or -1: the gyro's mounting")
      ->check(cli::RealNumber())
      ->capture_default_str();
  app.add_option("--fall-pitch", o->fall_pitch_deg, "a fall: |pitch estimate| beyond this [deg]")
      ->check(cli::RealNumber())
      ->capture_default_str();
  app.add_option("--fall-time", o->run.fall_time_s, "... for this long [s]")
      ->check(cli::RealNumber())
      ->capture_default_str();
  app.add_option("--stale-time", o->run.stale_time_s,
                 "gyro and encoders unchanged this long: a stalled device [s]")
      ->check(cli::RealNumber())
      ->capture_default_str();
  app.add_option("--startup-overruns", o->run.startup_overrun_fraction,
                 "the largest fraction of overrun samples in the first second")
      ->check(cli::RealNumber())
      ->capture_default_str();
  app.add_option("--max-overruns", o->run.max_consecutive_overruns,
                 "overruns in a row that stop the run")
      ->capture_default_str();
  app.add_option("--heading-kp", o->run.heading_kp_V_per_rad,
                 "heading hold: volts per rad of wheel-angle difference")
      ->check(cli::RealNumber())
      ->capture_default_str();
  app.add_option("--heading-kd", o->run.heading_kd_V_per_rad_s,
                 "heading hold: volts per rad/s of wheel-rate difference")
      ->check(cli::RealNumber())
      ->capture_default_str();
  app.add_option("--bias-time-constant", o->run.estimator.bias_time_constant_s,
                 "gyro bias tracking during the run [s]; 0: none")
      ->check(cli::RealNumber())
      ->capture_default_str();
  app.add_option("--left-motor", o->ports.left_motor, "left motor's port")->capture_default_str();
  app.add_option("--right-motor", o->ports.right_motor, "right motor's port")
      ->capture_default_str();
  app.add_option("--gyro-port", o->ports.gyro, "the gyro's port (e.g. in2); default: any");
  app.add_option("--priority", o->priority,
                 "real-time priority (SCHED_FIFO, 1-99; needs root); 0: the normal scheduler")
      ->check(CLI::Range(0, 99))
      ->capture_default_str();
  app.add_option("--nfoc-update", o->nfoc_update,
                 "NFOC on the brick: table (the gain over (pitch, pitch rate) at nodes, "
                 "interpolated; BENCHMARKS.md) or direct (a Riccati solve every sample)")
      ->capture_default_str();
  app.add_option("--table-pitch", o->table_pitch_deg, "the table's pitch range +- [deg]")
      ->check(cli::RealNumber())
      ->capture_default_str();
  app.add_option("--table-rate", o->table_rate_deg_s, "the table's pitch-rate range +- [deg/s]")
      ->check(cli::RealNumber())
      ->capture_default_str();
  app.add_option("--table-nodes", o->table.pitch_nodes, "the table's nodes in pitch")
      ->capture_default_str();
  app.add_option("--table-rate-nodes", o->table.rate_nodes, "the table's nodes in pitch rate")
      ->capture_default_str();
  app.add_option("--log", o->log, "CSV: one row per sample")->check(cli::NonEmpty());
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "nfoc-ev3: error: " << cli::OneLine(e.what()) << "\n";
    return cli::kExitInput;
  }
  try {
    return Run(*o);
  } catch (const InputError& e) {
    std::cerr << "nfoc-ev3: error: " << cli::OneLine(e.what()) << "\n";
    return cli::kExitInput;
  } catch (const std::exception& e) {
    std::cerr << "nfoc-ev3: internal error: " << cli::OneLine(e.what()) << "\n";
    return cli::kExitNumerical;
  }
}
