#include "nfoc/twr/monte_carlo.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <fmt/format.h>

#include "nfoc/error.hpp"
#include "nfoc/twr/sweep_json.hpp"

namespace nfoc {

const std::array<SampledParameter, kSampledParameterCount>& SampledParameters() {
  static const std::array<SampledParameter, kSampledParameterCount> p = {{
      {"M", &RobotSpec::M, "kg"},
      {"H", &RobotSpec::H, "m"},
      {"R", &RobotSpec::R, "m"},
      {"m", &RobotSpec::m, "kg"},
      {"Kt", &RobotSpec::Kt, "N m/A"},
      {"Kb", &RobotSpec::Kb, "V s/rad"},
      {"Rm", &RobotSpec::Rm, "Ohm"},
  }};
  return p;
}

ParameterSpread ParameterSpread::Uniform(double percent) {
  ParameterSpread s;
  s.percent.fill(percent);
  return s;
}

double* ParameterSpread::Find(std::string_view name) {
  const auto& p = SampledParameters();
  for (std::size_t i = 0; i < p.size(); ++i)
    if (name == p[i].name) return &percent[i];
  return nullptr;
}

bool ParameterSpread::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    const auto& p = SampledParameters();
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double s = percent[i];
      if (!std::isfinite(s) || s < 0.0 || s >= 100.0)
        return FieldError{"spread",
                          fmt::format("{} must be in [0, 100) %, got {}", p[i].name, percent[i])};
    }
    return {};
  };
  return internal::ReportValid(check(), why);
}

void ParameterSpread::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

bool ParameterSpread::is_zero() const {
  return std::all_of(percent.begin(), percent.end(), [](double s) { return s == 0.0; });
}

namespace {

constexpr std::uint64_t kPlantStream = 0;
constexpr std::uint64_t kNoiseStream = 1;
constexpr std::uint64_t kSensorStream = 2;
constexpr std::uint64_t kNominalRun = std::numeric_limits<std::uint64_t>::max();
constexpr std::size_t kNominalIndex = std::numeric_limits<std::size_t>::max();
constexpr std::size_t kBatch = 32;

}  // namespace

RobotSpec SamplePlant(const RobotSpec& centre, const ParameterSpread& spread, std::uint64_t seed,
                      std::uint64_t run) {
  spread.Validate();
  SplitMix64 rng(StreamSeed(seed, run, kPlantStream));
  RobotSpec s = centre;
  const auto& p = SampledParameters();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double u = rng.Uniform01();  // drawn whatever the spread: draws stay aligned
    if (spread.percent[i] != 0.0)
      s.*(p[i].member) =
          centre.*(p[i].member) * (1.0 + spread.percent[i] / 100.0 * (2.0 * u - 1.0));
  }
  return s;
}

std::uint64_t NoiseSeed(std::uint64_t seed, std::uint64_t run) {
  return StreamSeed(seed, run, kNoiseStream);
}

int DelayInSteps(double delay_s, double dt) {
  internal::RequireNonNegative("delay", delay_s);
  internal::RequirePositive("dt", dt);
  const double k = std::round(delay_s / dt);
  if (std::abs(k * dt - delay_s) > 1e-6 * dt)
    throw InputError("delay", fmt::format("{:g} s is not a multiple of dt = {:g} s", delay_s, dt));
  if (k > 1e6) throw InputError("delay", fmt::format("{:g} s is more than 1e6 steps", delay_s));
  return static_cast<int>(k);
}

bool PitchSearchOptions::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    if (!enabled) return {};
    if (!(hi_deg > lo_deg))
      return FieldError{"hi", fmt::format("must exceed lo ({} <= {})", hi_deg, lo_deg)};
    if (FieldError e = internal::CheckPositive("resolution", resolution_deg)) return e;
    if (FieldError e = internal::CheckPositive("scan_step", scan_step_deg)) return e;
    if (scan_step_deg < resolution_deg)
      return FieldError{"scan_step", "must be at least the resolution"};
    if ((hi_deg - lo_deg) / resolution_deg > 1e6)
      return FieldError{"resolution", "gives more than 1e6 grid points"};
    return {};
  };
  return internal::ReportValid(check(), why);
}

void PitchSearchOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

bool MonteCarloOptions::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    if (FieldError e = internal::FirstError(scenario)) return e;
    if (runs < 1) return FieldError{"runs", "must be at least 1"};
    if (runs > 10000000) return FieldError{"runs", "must be at most 1e7"};
    if (FieldError e = internal::FirstError(spread)) return e;
    if (FieldError e = internal::FirstError(measurement)) return e;
    if (FieldError e = internal::FirstError(run.sim)) return e;
    if (FieldError e = internal::FirstError(run.criterion)) return e;
    if (FieldError e = run.criterion.CheckInitialPitch(run.pitch_deg)) return e;
    if (run.sim.integrator != Integrator::kRk4)
      return FieldError{"integrator", "the Monte Carlo runs use the fixed-step loop (rk4)"};
    if (!(required_fraction > 0.0 && required_fraction <= 1.0))
      return FieldError{"required_fraction",
                        fmt::format("must be in (0, 1], got {}", required_fraction)};
    if (search.enabled) {
      // Every pitch searched is a run's start.
      if (FieldError e = run.criterion.CheckInitialPitch(search.lo_deg, "lo")) return e;
      if (FieldError e = run.criterion.CheckInitialPitch(search.hi_deg, "hi")) return e;
      if (FieldError e = internal::FirstError(search)) return e;
    }
    return {};
  };
  return internal::ReportValid(check(), why);
}

void MonteCarloOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

namespace {

const RobotSpec& Centre(const TwrScenario& s) {
  return s.plant ? *s.plant : s.design;
}

MonteCarloRun RunPlant(const MonteCarloOptions& o, const RobotSpec& plant, std::size_t index,
                       std::uint64_t noise_seed, double pitch_deg) {
  TwrScenario s = o.scenario;
  s.plant = plant;
  CareSummary why;
  // A fresh experiment per run: the NFOC warm start never carries over from another run, so
  // a run's result depends on (seed, index, pitch) only.
  auto e = TwrExperiment::Build(s, &why);
  if (!e) throw InputError("design", "no stabilising controller: " + why.BriefReport());
  // The EV3 sensors' noise (with --sensors) is a stream of its own, like the measurement's.
  e->SeedSensors(StreamSeed(o.seed, index, kSensorStream));
  MeasuredController measured(e->loop_controller(), o.measurement, noise_seed);
  TwrRunOptions run = o.run;
  run.pitch_deg = pitch_deg;
  run.sim.record = Record::kSummary;  // metrics and verdict only, no trajectory
  TwrRunResult r = RunTwr(e->plant(), measured, run);
  if (const auto* nfoc = dynamic_cast<const NfocController*>(&e->controller()))
    r.precision = nfoc->stats().precision;

  MonteCarloRun out;
  out.index = index;
  out.plant = plant;
  out.stable = r.stable;
  out.verdict = r.verdict;
  out.peak_pitch_deg = r.metrics.peak_pitch_deg;
  out.final_pitch_deg = std::abs(r.metrics.final_state(2)) * kRadToDeg;
  out.final_pitch_rate_deg_s = std::abs(r.metrics.final_state(3)) * kRadToDeg;
  out.stop_time_s = r.sim.stop_time;
  out.pitch_settling_time_s = r.metrics.pitch_settling_time_s;
  out.numerics = r.numerics();
  const StabilityCriterion& c = o.run.criterion;
  out.margin =
      r.sim.status == RunStatus::kCompleted
          ? std::max({out.peak_pitch_deg / c.max_pitch_deg, out.final_pitch_deg / c.final_pitch_deg,
                      out.final_pitch_rate_deg_s / c.final_pitch_rate_deg_s})
          : std::numeric_limits<double>::infinity();
  return out;
}

class Population {
 public:
  explicit Population(const MonteCarloOptions& o) : o_(o) {
    plants_.reserve(o.runs);
    for (std::size_t i = 0; i < o.runs; ++i)
      plants_.push_back(SamplePlant(Centre(o.scenario), o.spread, o.seed, i));
  }

  MonteCarloRun Run(std::size_t i, double pitch_deg) const {
    return RunPlant(o_, plants_[i], i, NoiseSeed(o_.seed, i), pitch_deg);
  }

  std::vector<MonteCarloRun> RunAll(double pitch_deg) const {
    std::vector<MonteCarloRun> out(o_.runs);
    ParallelOptions p = o_.parallel;
    if (!p.progress_label.empty())
      p.progress_label = fmt::format("{} {:g} deg", p.progress_label, pitch_deg);
    ParallelFor(
        o_.runs, [&](std::size_t i, unsigned) { out[i] = Run(i, pitch_deg); }, p);
    return out;
  }

  std::size_t needed() const {
    return static_cast<std::size_t>(
        std::ceil(o_.required_fraction * static_cast<double>(o_.runs) - 1e-9));
  }

  // Batches in index order; stops once the failures exceed what the fraction allows.
  PitchLevel Level(double pitch_deg) const {
    PitchLevel level;
    level.pitch_deg = pitch_deg;
    ParallelOptions p = o_.parallel;
    p.progress_label.clear();
    const SuccessCount c = CountSuccesses(
        o_.runs, [&](std::size_t i, unsigned) { return Run(i, pitch_deg).stable; }, p,
        o_.runs - needed(), kBatch);
    level.successes = c.successes;
    level.evaluated = c.evaluated;
    level.passed = !c.stopped_early && level.successes >= needed();
    return level;
  }

  PitchLevel LevelOf(double pitch_deg, const std::vector<MonteCarloRun>& runs) const {
    PitchLevel level;
    level.pitch_deg = pitch_deg;
    level.evaluated = runs.size();
    for (const auto& r : runs) level.successes += r.stable ? 1 : 0;
    level.passed = level.successes >= needed();
    return level;
  }

 private:
  const MonteCarloOptions& o_;
  std::vector<RobotSpec> plants_;
};

void Search(const MonteCarloOptions& o, const Population& pop, const PitchLevel& main_level,
            MonteCarloResult& result) {
  const PitchSearchOptions& s = o.search;
  const double res = s.resolution_deg;
  const auto grid_max = static_cast<long>(std::floor((s.hi_deg - s.lo_deg) / res + 1e-9));
  const auto stride = std::max(1L, std::lround(s.scan_step_deg / res));
  // lo + i res can round an ulp past hi (lo 0.3, res 0.1, hi 135): the grid ends at hi, whose
  // runs the criterion accepts.
  auto at = [&](long i) { return std::min(s.hi_deg, s.lo_deg + static_cast<double>(i) * res); };
  std::map<long, PitchLevel> seen;
  auto level = [&](long i) -> const PitchLevel& {
    auto it = seen.find(i);
    if (it != seen.end()) return it->second;
    const double pitch = at(i);
    // The main experiment's pitch is on the grid: its full count is already known.
    const PitchLevel l = pitch == main_level.pitch_deg ? main_level : pop.Level(pitch);
    return seen.emplace(i, l).first->second;
  };

  std::vector<long> scan;
  for (long i = 0; i < grid_max; i += stride) scan.push_back(i);
  scan.push_back(grid_max);
  std::size_t first_fail = scan.size();
  for (std::size_t k = 0; k < scan.size(); ++k)
    if (!level(scan[k]).passed && first_fail == scan.size()) first_fail = k;
  for (std::size_t k = first_fail + 1; k < scan.size(); ++k)
    if (level(scan[k]).passed) result.passing_above_failure.push_back(at(scan[k]));

  if (first_fail == scan.size()) {
    result.max_pitch_deg = at(grid_max);
  } else if (first_fail > 0) {
    long good = scan[first_fail - 1], bad = scan[first_fail];
    while (bad - good > 1) {
      const long mid = good + (bad - good) / 2;
      (level(mid).passed ? good : bad) = mid;
    }
    result.max_pitch_deg = at(good);
    result.first_failing_deg = at(bad);
  } else {
    result.first_failing_deg = at(scan[0]);
  }
  for (const auto& [i, l] : seen) result.levels.push_back(l);
  result.searched = true;
}

}  // namespace

MonteCarloResult RunMonteCarlo(const MonteCarloOptions& o) {
  o.Validate();
  {
    // The nominal design, checked once before any run.
    CareSummary why;
    if (!TwrExperiment::Build(o.scenario, &why))
      throw InputError("design", "no stabilising controller: " + why.BriefReport());
  }
  const Population pop(o);
  MonteCarloResult result;
  result.runs = o.runs;
  result.nominal = RunPlant(o, Centre(o.scenario), kNominalIndex, NoiseSeed(o.seed, kNominalRun),
                            o.run.pitch_deg);
  result.plants = pop.RunAll(o.run.pitch_deg);
  for (const auto& r : result.plants) result.successes += r.stable ? 1 : 0;
  result.numerics = result.nominal.numerics;
  for (const auto& r : result.plants) result.numerics.Add(r.numerics);
  result.success_rate = static_cast<double>(result.successes) / static_cast<double>(o.runs);
  result.ci95 = WilsonInterval(result.successes, o.runs);

  std::vector<std::size_t> order(o.runs);
  for (std::size_t i = 0; i < o.runs; ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const MonteCarloRun &x = result.plants[a], &y = result.plants[b];
    if (x.stable != y.stable) return !x.stable;
    if (!x.stable && x.stop_time_s != y.stop_time_s) return x.stop_time_s < y.stop_time_s;
    if (x.margin != y.margin) return x.margin > y.margin;
    const double inf = std::numeric_limits<double>::infinity();
    return x.pitch_settling_time_s.value_or(inf) > y.pitch_settling_time_s.value_or(inf);
  });
  order.resize(std::min(o.worst, order.size()));
  result.worst = order;

  if (o.search.enabled) Search(o, pop, pop.LevelOf(o.run.pitch_deg, result.plants), result);
  return result;
}

std::string DescribeMonteCarlo(const MonteCarloOptions& o) {
  const auto& p = SampledParameters();
  std::string spread;
  const bool same = std::all_of(o.spread.percent.begin(), o.spread.percent.end(),
                                [&](double s) { return s == o.spread.percent[0]; });
  if (same) {
    spread = fmt::format("+-{:g} % each of", o.spread.percent[0]);
    for (std::size_t i = 0; i < p.size(); ++i)
      spread += fmt::format("{} {}", i ? "," : "", p[i].name);
  } else {
    for (std::size_t i = 0; i < p.size(); ++i)
      spread += fmt::format("{}{} +-{:g} %", i ? ", " : "", p[i].name, o.spread.percent[i]);
  }
  const MeasurementOptions& m = o.measurement;
  const std::string noise =
      m.pitch_noise_deg == 0.0 && m.pitch_rate_noise_deg_s == 0.0
          ? std::string("no sensor noise")
          : fmt::format("Gaussian noise std {:g} deg on psi and {:g} deg/s on psi_dot",
                        m.pitch_noise_deg, m.pitch_rate_noise_deg_s);
  const std::string delay = m.delay_steps == 0
                                ? std::string("no delay")
                                : fmt::format("control delay {:g} s ({} steps)",
                                              m.delay_steps * o.run.sim.dt, m.delay_steps);
  return fmt::format(
      "{} plants drawn uniformly and independently within {} around the {} robot (L, Jw, Jpsi "
      "re-derived), controller designed on the nominal one; {}; {}; seed {}; RK4, dt {:g} s, "
      "{:g} s runs",
      o.runs, spread, o.scenario.plant ? "run" : "nominal", noise, delay, o.seed, o.run.sim.dt,
      o.run.sim.duration);
}

std::string DescribePitchSearch(const MonteCarloOptions& o) {
  const PitchSearchOptions& s = o.search;
  return fmt::format(
      "the same {} plants (and noise) at every pitch; a pitch passes when at least {:g} % of them "
      "are stabilised; scan every {:g} deg from {:g} to {:g} deg, then bisection on a {:g} deg "
      "grid between the last passing and the first failing scan pitch (assumes passing is "
      "monotone there; scan pitches passing above the first failure are listed)",
      o.runs, 100.0 * o.required_fraction, s.scan_step_deg, s.lo_deg, s.hi_deg, s.resolution_deg);
}

namespace {

nlohmann::json ParamsJson(const RobotSpec& r) {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& p : SampledParameters()) j[p.name] = r.*(p.member);
  return j;
}

nlohmann::json RunJson(const MonteCarloRun& r) {
  nlohmann::json j;
  if (r.index != kNominalIndex) j["index"] = r.index;
  j["stable"] = r.stable;
  j["verdict"] = r.verdict;
  j["margin"] = NumberOrNull(r.margin);
  j["peak_pitch_deg"] = r.peak_pitch_deg;
  j["final_pitch_deg"] = r.final_pitch_deg;
  j["final_pitch_rate_deg_s"] = r.final_pitch_rate_deg_s;
  j["stop_time_s"] = r.stop_time_s;
  j["pitch_settling_time_s"] = NumberOrNull(r.pitch_settling_time_s);
  j["params"] = ParamsJson(r.plant);
  return j;
}

std::string CsvQuote(const std::string& s) {
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

}  // namespace

nlohmann::json MonteCarloJson(const MonteCarloOptions& o, const MonteCarloResult& r) {
  nlohmann::json j;
  j["scenario"] = o.scenario.Describe();
  j["criterion"] = o.run.criterion.Describe();
  j["pitch_deg"] = o.run.pitch_deg;
  j["runs"] = r.runs;
  j["successes"] = r.successes;
  j["success_rate"] = r.success_rate;
  j["ci95"] = {r.ci95.lo, r.ci95.hi};
  j["ci_method"] = "Wilson score interval, z = 1.959964";
  j["seed"] = o.seed;
  nlohmann::json spread = nlohmann::json::object();
  const auto& p = SampledParameters();
  for (std::size_t i = 0; i < p.size(); ++i) spread[p[i].name] = o.spread.percent[i];
  j["spread_percent"] = spread;
  j["distribution"] =
      "each parameter uniform in centre * [1 - s/100, 1 + s/100], independently; L, Jw, Jpsi "
      "re-derived";
  j["centre"] = o.scenario.plant ? "run robot" : "nominal robot";
  j["noise"] = {{"pitch_deg", o.measurement.pitch_noise_deg},
                {"pitch_rate_deg_s", o.measurement.pitch_rate_noise_deg_s}};
  j["delay_s"] = o.measurement.delay_steps * o.run.sim.dt;
  j["delay_steps"] = o.measurement.delay_steps;
  j["dt"] = o.run.sim.dt;
  j["duration_s"] = o.run.sim.duration;
  j["nominal"] = RunJson(r.nominal);
  nlohmann::json worst = nlohmann::json::array();
  for (std::size_t i : r.worst) worst.push_back(RunJson(r.plants[i]));
  j["worst"] = worst;
  if (r.searched) {
    nlohmann::json s;
    s["required_fraction"] = o.required_fraction;
    s["max_pitch_deg"] = NumberOrNull(r.max_pitch_deg);
    s["first_failing_deg"] = NumberOrNull(r.first_failing_deg);
    s["passing_above_failure_deg"] = r.passing_above_failure;
    s["method"] = DescribePitchSearch(o);
    nlohmann::json levels = nlohmann::json::array();
    for (const auto& l : r.levels)
      levels.push_back({{"pitch_deg", l.pitch_deg},
                        {"evaluated", l.evaluated},
                        {"successes", l.successes},
                        {"passed", l.passed}});
    s["levels"] = levels;
    j["max_pitch_95"] = s;
  } else {
    j["max_pitch_95"] = nullptr;
  }
  j.update(RunNumericsJson(r.numerics));
  return j;
}

std::string MonteCarloPlantsCsv(const MonteCarloResult& r) {
  std::string out = "index";
  for (const auto& p : SampledParameters()) out += fmt::format(",{}", p.name);
  out +=
      ",stable,margin,peak_pitch_deg,final_pitch_deg,final_pitch_rate_deg_s,stop_time_s,"
      "pitch_settling_time_s,verdict\n";
  for (const auto& run : r.plants) {
    out += fmt::format("{}", run.index);
    for (const auto& p : SampledParameters()) out += fmt::format(",{:.17g}", run.plant.*(p.member));
    out += fmt::format(
        ",{},{:.6g},{:.6g},{:.6g},{:.6g},{:g},{},{}\n", run.stable ? 1 : 0, run.margin,
        run.peak_pitch_deg, run.final_pitch_deg, run.final_pitch_rate_deg_s, run.stop_time_s,
        run.pitch_settling_time_s ? fmt::format("{:g}", *run.pitch_settling_time_s) : "",
        CsvQuote(run.verdict));
  }
  return out;
}

std::string MonteCarloLevelsCsv(const MonteCarloResult& r) {
  std::string out = "pitch_deg,evaluated,successes,passed\n";
  for (const auto& l : r.levels)
    out += fmt::format("{:g},{},{},{}\n", l.pitch_deg, l.evaluated, l.successes, l.passed ? 1 : 0);
  return out;
}

}  // namespace nfoc
