#include <charconv>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "commands.hpp"
#include "common.hpp"
#include "nfoc/error.hpp"
#include "nfoc/io/csv.hpp"
#include "nfoc/twr/monte_carlo.hpp"
#include "scenario_options.hpp"

namespace nfoc::cli {
namespace {

namespace fs = std::filesystem;

// Runs f; an InputError about one of the library's fields is re-thrown naming its flag.
template <class F>
decltype(auto) Flagged(F&& f) {
  static const std::map<std::string, std::string> flags = {
      {"controller", "--controller"},
      {"saturation", "--saturation"},
      {"saturation-model", "--saturation-model"},
      {"runs", "--runs"},
      {"spread", "--spread"},
      {"noise.pitch_deg", "--noise"},
      {"noise.pitch_rate_deg_s", "--noise"},
      {"delay", "--delay"},
      {"delay_steps", "--delay"},
      {"dt", "--dt"},
      {"duration", "--duration"},
      {"pitch", "--pitch"},
      {"lo", "--lo"},
      {"hi", "--hi"},
      {"resolution", "--resolution"},
      {"scan_step", "--scan-step"},
  };
  try {
    return std::forward<F>(f)();
  } catch (const InputError& e) {
    const auto it = flags.find(e.field());
    if (it == flags.end()) throw;
    std::string what = e.what();
    if (what.rfind(e.field() + ": ", 0) == 0) what.erase(0, e.field().size() + 2);
    throw InputError(it->second, what);
  }
}

// "10" sets every parameter, "M=20" one; items may be comma-separated and repeated.
ParameterSpread ParseSpread(const std::vector<std::string>& items) {
  ParameterSpread spread;
  for (const std::string& item : items) {
    const auto eq = item.find('=');
    std::string value = eq == std::string::npos ? item : item.substr(eq + 1);
    if (const std::string bad = RealNumber()(value); !bad.empty())
      throw InputError("--spread", fmt::format("'{}': {}", item, bad));
    const double pct = std::stod(value);
    if (eq == std::string::npos) {
      spread.percent.fill(pct);
    } else {
      double* p = spread.Find(item.substr(0, eq));
      if (!p)
        throw InputError("--spread", fmt::format("unknown parameter '{}' in '{}', expected M, H, "
                                                 "R, m, Kt, Kb or Rm",
                                                 item.substr(0, eq), item));
      *p = pct;
    }
  }
  AsFlag("spread", "--spread", [&] { spread.Validate(); });
  return spread;
}

// "PSI_DEG,PSI_DOT_DEG_S".
MeasurementOptions ParseNoise(const std::string& text) {
  MeasurementOptions m;
  if (text.empty()) return m;
  const auto comma = text.find(',');
  if (comma == std::string::npos || text.find(',', comma + 1) != std::string::npos)
    throw InputError("--noise", fmt::format("expected PITCH_DEG,PITCH_RATE_DEG_S, got '{}'", text));
  std::string a = text.substr(0, comma), b = text.substr(comma + 1);
  for (std::string* s : {&a, &b})
    if (const std::string bad = RealNumber()(*s); !bad.empty()) throw InputError("--noise", bad);
  m.pitch_noise_deg = std::stod(a);
  m.pitch_rate_noise_deg_s = std::stod(b);
  if (m.pitch_noise_deg < 0 || m.pitch_rate_noise_deg_s < 0)
    throw InputError("--noise", fmt::format("standard deviations must be >= 0, got '{}'", text));
  return m;
}

std::string Params(const RobotSpec& r) {
  std::string out;
  for (const auto& p : SampledParameters())
    out += fmt::format("{}{} {:.4g}", out.empty() ? "" : ", ", p.name, r.*(p.member));
  return out;
}

std::string Margin(double m) {
  return std::isfinite(m) ? fmt::format("{:.3f}", m) : std::string("stopped");
}

}  // namespace

Command AddMontecarlo(CLI::App& app) {
  struct Opts {
    ScenarioOptions scenario;
    SamplingOptions sampling;
    double pitch_deg = 0.0, dt = 1e-3, duration = 10.0, delay = 0.0;
    long long runs = 100;
    std::vector<std::string> spread;
    std::string noise;
    std::string seed = "1";
    long long worst = 5;
    bool no_search = false;
    double lo = 0.0, hi = 90.0, scan_step = 15.0, resolution = 0.5;
    unsigned threads = 0;
    bool json = false;
    std::string out;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand(
      "montecarlo",
      "success rate on N robots drawn around the nominal one (the controller designed on the "
      "nominal), with a 95 % Wilson interval, the worst cases and the largest pitch stabilised in "
      "at least 95 % of them");
  o->scenario.Add(*sub);
  o->sampling.Add(*sub, false);
  sub->add_option("--pitch", o->pitch_deg, "initial pitch x3 [deg]")
      ->check(RealNumber())
      ->required();
  sub->add_option("--runs", o->runs, "number of plants N")->capture_default_str();
  sub->add_option("--spread", o->spread,
                  "half-width in % of the uniform draw: PCT for M, H, R, m, Kt, Kb, Rm alike, or "
                  "NAME=PCT for one (comma-separated, repeatable; later items win); default 10")
      ->delimiter(',');
  sub->add_option("--noise", o->noise,
                  "Gaussian sensor noise std PITCH_DEG,PITCH_RATE_DEG_S on psi and psi_dot; "
                  "none when absent");
  sub->add_option("--delay", o->delay,
                  "control delay [s], a multiple of --dt: u from the state measured that long ago")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--seed", o->seed, "every plant and noise stream derives from (seed, index)")
      ->capture_default_str();
  sub->add_option("--dt", o->dt, "control period and RK4 step [s]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--duration", o->duration, "length of each run [s]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--worst", o->worst, "worst cases listed")->capture_default_str();
  sub->add_flag("--no-search", o->no_search, "skip the search for the largest 95 % pitch");
  sub->add_option("--lo", o->lo, "search: lowest pitch [deg]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--hi", o->hi, "search: highest pitch [deg]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--scan-step", o->scan_step, "search: coarse scan spacing [deg]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--resolution", o->resolution, "search: answer resolution [deg]")
      ->check(RealNumber())
      ->capture_default_str();
  sub->add_option("--threads", o->threads, "worker threads (0: every core); same output for any")
      ->capture_default_str();
  sub->add_flag("--json", o->json, "print the result as JSON");
  sub->add_option("--out", o->out,
                  "also write plants.csv (one row per plant), levels.csv (the search) and "
                  "summary.json (the JSON) into this directory")
      ->check(NonEmpty());
  return [o]() {
    MonteCarloOptions mc;
    mc.scenario = Flagged([&] { return o->scenario.Build(); });
    if (o->runs < 1) throw InputError("--runs", fmt::format("must be at least 1, got {}", o->runs));
    if (o->worst < 0) throw InputError("--worst", fmt::format("must be >= 0, got {}", o->worst));
    mc.runs = static_cast<std::size_t>(o->runs);
    mc.worst = static_cast<std::size_t>(o->worst);
    mc.spread = ParseSpread(o->spread);
    mc.measurement = ParseNoise(o->noise);
    mc.run.pitch_deg = o->pitch_deg;
    mc.run.sim.dt = o->dt;
    mc.run.sim.duration = o->duration;
    Flagged([&] { mc.run.sim.Validate(); });
    o->sampling.Apply(o->scenario, mc.scenario, mc.run.sim);
    mc.measurement.delay_steps = Flagged([&] { return DelayInSteps(o->delay, o->dt); });
    mc.seed = ParseSeed(o->seed);
    mc.search.enabled = !o->no_search;
    mc.search.lo_deg = o->lo;
    mc.search.hi_deg = o->hi;
    mc.search.scan_step_deg = o->scan_step;
    mc.search.resolution_deg = o->resolution;
    mc.parallel.threads = o->threads;
    mc.parallel.progress_label = "montecarlo";
    Flagged([&] { mc.Validate(); });
    if (!o->out.empty()) {
      std::error_code ec;
      fs::create_directories(o->out, ec);
      if (ec)
        throw InputError("--out", fmt::format("cannot create '{}': {}", o->out, ec.message()));
    }

    const MonteCarloResult r = Flagged([&] { return RunMonteCarlo(mc); });
    const nlohmann::json j = MonteCarloJson(mc, r);
    if (!o->out.empty()) {
      const fs::path dir(o->out);
      WriteFileAtomically((dir / "plants.csv").string(), MonteCarloPlantsCsv(r), "--out");
      WriteFileAtomically((dir / "levels.csv").string(), MonteCarloLevelsCsv(r), "--out");
      WriteFileAtomically((dir / "summary.json").string(), j.dump(2) + "\n", "--out");
    }
    if (o->json) {
      std::cout << j.dump(2) << "\n";
      return 0;
    }
    std::cout << fmt::format("{}; {}\ncriterion: {}\n", mc.scenario.Describe(),
                             DescribeMonteCarlo(mc), mc.run.criterion.Describe());
    std::cout << fmt::format(
        "from {:g} deg: {} of {} stabilised, success rate {:.3f}, 95 % CI [{:.3f}, {:.3f}] "
        "(Wilson score)\n",
        mc.run.pitch_deg, r.successes, r.runs, r.success_rate, r.ci95.lo, r.ci95.hi);
    std::cout << fmt::format("  nominal robot: {}\n", r.nominal.verdict);
    if (const std::string n = DescribeRunNumerics(r.numerics); !n.empty())
      std::cout << "  over the runs from " << mc.run.pitch_deg << " deg: " << n << "\n";
    if (!r.worst.empty()) {
      std::cout << "  worst cases (unstable first, then the largest criterion margin "
                   "max(peak|psi|/max, |psi(T)|/final, |psi_dot(T)|/final rate), then the "
                   "latest pitch settling):\n";
      for (std::size_t i : r.worst) {
        const MonteCarloRun& w = r.plants[i];
        std::cout << fmt::format(
            "    #{:<5} {}; margin {}, psi settles {}; {}\n", w.index, Params(w.plant),
            Margin(w.margin),
            w.pitch_settling_time_s ? fmt::format("{:.3f} s", *w.pitch_settling_time_s) : "never",
            w.verdict);
      }
    }
    if (r.searched) {
      const int pct = static_cast<int>(std::lround(100 * mc.required_fraction));
      std::cout << fmt::format(
          "largest initial pitch stabilised in >= {} % of the plants: {}", pct,
          r.max_pitch_deg ? fmt::format("{:g} deg", *r.max_pitch_deg) : std::string("none"));
      if (r.first_failing_deg)
        std::cout << fmt::format(" (fails at {:g} deg)", *r.first_failing_deg);
      std::cout << "\n  " << DescribePitchSearch(mc) << "\n";
      for (const auto& l : r.levels)
        std::cout << fmt::format("    {:>7g} deg: {:>4} of {:>4}{} {}\n", l.pitch_deg, l.successes,
                                 l.evaluated, l.evaluated < r.runs ? " (stopped early)" : "",
                                 l.passed ? "pass" : "fail");
      if (!r.passing_above_failure.empty())
        std::cout << fmt::format("  note: passing again above the failure at {} deg\n",
                                 fmt::join(r.passing_above_failure, ", "));
    }
    return 0;
  };
}

}  // namespace nfoc::cli
