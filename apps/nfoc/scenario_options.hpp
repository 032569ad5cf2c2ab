#pragma once
// The flags that pick an experiment of Section 4: controller, voltage limit and its reading,
// the design robot and the robot it runs on. Shared by range, simulate-like sweeps and maps.
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "common.hpp"
#include "nfoc/twr/scenario.hpp"

namespace nfoc::cli {

struct ScenarioOptions {
  std::string controller = "nfoc";
  std::string saturation;  ///< empty, "ev3" (8.3 V), "maxon" (48 V) or a number of volts
  std::string saturation_model = "augmented";
  std::string qc = "printed";
  bool uncertain = false;
  std::string plant_params, plant_config;
  std::string precision = "auto";
  int max_precision = PrecisionOptions{}.max_bits;
  std::string sdc = "paper", q_schedule = "none";  ///< NFOC's factorisation and Q(x) (issue 20)
  RobotOptions robot;                              ///< the design robot (--params, --config)

  void Add(CLI::App& app);
  /// @throws InputError naming the flag.
  TwrScenario Build() const;
};

/// The robot as it really is (issue 17): the sampled controller (--period, --compute-delay,
/// --loc-design, --nfoc-design) and what it sees and drives (--sensors, --estimator, --battery,
/// --seed). Shared by every command that runs the robot.
struct SamplingOptions {
  std::optional<double> period;
  bool compute_delay = false;
  std::string loc_design = "continuous", nfoc_design = "continuous";
  std::string sensors = "ideal", estimator;  ///< estimator empty: ekf with ev3, else exact
  std::optional<double> battery;
  std::string seed = "1";

  /// @p with_seed false for a command whose own --seed seeds every run (montecarlo).
  void Add(CLI::App& app, bool with_seed = true);
  /// Sets @p sim's period and delay, @p scenario's designs, sensing and seed, and with --battery
  /// and no --saturation the limit lambda; after sim's dt and duration and @p flags.Build().
  /// @p reference_deg is the run's wheel-angle reference (the encoder reads theta, not theta - r).
  /// Validates both. @throws InputError naming the flag.
  void Apply(const ScenarioOptions& flags, TwrScenario& scenario, SimulationOptions& sim,
             double reference_deg = 0.0) const;
  /// True when the controller runs on sensor readings or an estimate.
  bool Sensed() const;
};

/// "ev3" -> 8.3, "maxon" -> 48, else a positive number of volts. @throws InputError.
double ParseSaturationVolts(const std::string& text);

}  // namespace nfoc::cli
