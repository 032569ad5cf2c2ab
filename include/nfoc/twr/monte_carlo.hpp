#pragma once
// Robustness as a number (issue 5 item 5): the controller, designed on the nominal robot, run on
// N robots drawn around it, optionally with sensor noise and a control delay. Reports the success
// rate with its 95 % Wilson score interval, the worst cases, and the largest initial pitch from
// which at least 95 % of the same N plants are stabilised.
//
// Reproducible: plant i's parameters and its noise come from (seed, i) only (StreamSeed), each
// run builds its own experiment, and results are stored by index, so the output does not depend
// on the number of threads or on the order the runs happen to finish in.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "nfoc/experiments/parallel.hpp"
#include "nfoc/experiments/success_rate.hpp"  // Interval, WilsonInterval, CountSuccesses
#include "nfoc/twr/measured_controller.hpp"
#include "nfoc/twr/parameters.hpp"
#include "nfoc/twr/run.hpp"
#include "nfoc/twr/scenario.hpp"

namespace nfoc {

/// The parameters drawn per plant, in draw order: M, H, R, m, Kt, Kb, Rm.
struct SampledParameter {
  const char* name;  ///< as in RobotSpec and the TOML file
  double RobotSpec::*member;
  const char* unit;
};
inline constexpr std::size_t kSampledParameterCount = 7;
const std::array<SampledParameter, kSampledParameterCount>& SampledParameters();

/// Half-widths in percent: parameter p of a plant is centre_p (1 + s_p/100 (2U - 1)), U uniform
/// in [0, 1), independently per parameter. L, Jw and Jpsi are then derived from the drawn M, H,
/// m, R as RobotSpec::Resolve() does (L = H/2, Jw = m R^2/2, Jpsi = M L^2/3), unless the centre
/// robot pins them, in which case they stay as pinned.
struct ParameterSpread {
  std::array<double, kSampledParameterCount> percent{10, 10, 10, 10, 10, 10, 10};

  static ParameterSpread Uniform(double percent);
  /// The entry for @p name (M, H, R, m, Kt, Kb, Rm); null for any other name.
  double* Find(std::string_view name);
  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range; Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  /// @throws InputError("spread", ...) naming the parameter: each in [0, 100).
  void Validate() const;
  bool is_zero() const;
};

/// Plant @p run of an experiment seeded @p seed: the centre robot with every sampled parameter
/// drawn within its spread. Each parameter uses its own draw of the stream (seed, run), so
/// changing one spread leaves the others' draws alone.
RobotSpec SamplePlant(const RobotSpec& centre, const ParameterSpread& spread, std::uint64_t seed,
                      std::uint64_t run);

/// The noise stream of run @p run (the plant stream is StreamSeed(seed, run, 0)).
std::uint64_t NoiseSeed(std::uint64_t seed, std::uint64_t run);

/// A delay in seconds as a whole number of control steps.
/// @throws InputError("delay", ...) when negative or not a multiple of dt (to 1e-6 dt).
int DelayInSteps(double delay_s, double dt);

struct PitchSearchOptions {
  bool enabled = true;
  double lo_deg = 0.0;
  double hi_deg = 90.0;
  double scan_step_deg = 15.0;
  double resolution_deg = 0.5;

  /// When enabled: hi > lo, a positive resolution and scan step, the step at least the
  /// resolution, at most 1e6 grid points. False, and "field: what" in *why (when given),
  /// otherwise; Validate() throws that as InputError(field, what). That both ends are starts the
  /// stability criterion can judge is MonteCarloOptions' to check.
  bool IsValid(std::string* why) const;
  void Validate() const;
};

struct MonteCarloOptions {
  /// The controller is designed on scenario.design; the plants are drawn around scenario.plant
  /// when set (say Section 4.3's uncertain robot), else around the design robot.
  TwrScenario scenario;
  /// pitch_deg is the initial pitch of the main experiment; dt, duration, criterion for all
  /// runs. Fixed step (RK4) only: the delay is counted in steps.
  TwrRunOptions run;
  std::size_t runs = 100;
  ParameterSpread spread;
  MeasurementOptions measurement;
  std::uint64_t seed = 1;
  double required_fraction = 0.95;  ///< for the pitch search
  std::size_t worst = 5;            ///< worst cases listed
  PitchSearchOptions search;
  ParallelOptions parallel;

  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range; Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  /// @throws InputError naming the field.
  void Validate() const;
};

struct MonteCarloRun {
  std::size_t index = 0;  ///< plant index; SIZE_MAX for the nominal (centre) plant
  RobotSpec plant;
  bool stable = false;
  std::string verdict;
  /// How close to the stability criterion's edges: the largest of peak|psi| / max_pitch,
  /// |psi(T)| / final_pitch and |psi_dot(T)| / final_pitch_rate; below 1 for a stable run.
  /// Infinite for a run that stopped (diverged, non-finite, no control).
  double margin = 0.0;
  double peak_pitch_deg = 0.0;
  double final_pitch_deg = 0.0;
  double final_pitch_rate_deg_s = 0.0;
  double stop_time_s = 0.0;
  /// The last time |psi| leaves its 2 % band (TwrMetrics); none when it never settles.
  std::optional<double> pitch_settling_time_s;
  RunNumerics numerics;
};

/// One pitch of the search: how many of the N plants were run there and how many were
/// stabilised. A level that cannot reach the required fraction any more stops early (checked
/// after each batch of 32 plants, in index order), so evaluated < N there.
struct PitchLevel {
  double pitch_deg = 0.0;
  std::size_t evaluated = 0;
  std::size_t successes = 0;
  bool passed = false;
};

struct MonteCarloResult {
  std::size_t runs = 0;
  std::size_t successes = 0;
  double success_rate = 0.0;
  Interval ci95;
  MonteCarloRun nominal;              ///< the centre robot itself, same noise settings
  std::vector<MonteCarloRun> plants;  ///< by index, at run.pitch_deg
  /// Indices into plants: the unstable ones first (earliest stop, then largest margin), then
  /// the stable ones with the largest margin, ties (the peak is often the initial pitch itself)
  /// broken by the later pitch settling time; at most options.worst.
  std::vector<std::size_t> worst;

  // Largest pitch with at least required_fraction of the plants stabilised.
  bool searched = false;
  std::optional<double> max_pitch_deg;        ///< none when even lo_deg fails
  std::optional<double> first_failing_deg;    ///< none when every scanned pitch passes
  std::vector<double> passing_above_failure;  ///< scan pitches passing beyond the first failure
  std::vector<PitchLevel> levels;             ///< every pitch evaluated, ascending
  /// Over the plants at run.pitch_deg and the nominal run (the search's levels keep counts only).
  RunNumerics numerics;
};

/// @throws InputError for invalid options or when the nominal design has no stabilising
/// solution (field "design").
MonteCarloResult RunMonteCarlo(const MonteCarloOptions& options);

/// One line on how the plants were drawn, noise and delay: for reports.
std::string DescribeMonteCarlo(const MonteCarloOptions& options);
/// How the largest 95 % pitch is searched, in one sentence.
std::string DescribePitchSearch(const MonteCarloOptions& options);

/// The result as JSON: success_rate, ci95 [lo, hi], runs, successes and the settings, the
/// nominal run, the worst cases, the search and RunNumericsJson(result.numerics). Same bytes for
/// the same options, any threads.
nlohmann::json MonteCarloJson(const MonteCarloOptions& options, const MonteCarloResult& result);
/// One row per plant at run.pitch_deg: index, parameters, outcome, margin, verdict.
std::string MonteCarloPlantsCsv(const MonteCarloResult& result);
/// One row per pitch level of the search.
std::string MonteCarloLevelsCsv(const MonteCarloResult& result);

}  // namespace nfoc
