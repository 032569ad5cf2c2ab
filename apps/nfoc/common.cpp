#include "common.hpp"

#include <charconv>
#include <cmath>
#include <system_error>

#include <fmt/format.h>

namespace nfoc::cli {

void RequireFiniteFlag(const std::string& flag, double value) {
  if (!std::isfinite(value)) throw InputError(flag, fmt::format("must be finite, got {}", value));
}

void RequirePositiveFlag(const std::string& flag, double value) {
  RequireFiniteFlag(flag, value);
  if (!(value > 0.0)) throw InputError(flag, fmt::format("must be > 0, got {}", value));
}

void AddHoldOption(CLI::App& app, std::string& hold) {
  app.add_option("--hold", hold,
                 "what each RK4 step holds: control (the paper's procedure), rate (past the "
                 "voltage limit, x6's input w as a rate of x6: the same dt -> 0 limit at a "
                 "coarser step, BENCHMARKS.md section 4) or stage (nothing: the law at every "
                 "RK4 stage, the continuous closed loop to fourth order, four updates a step)")
      ->capture_default_str();
}

void ApplyHold(const std::string& hold, SimulationOptions& sim) {
  sim.hold = ParseControlHold(hold, "--hold");
  if (sim.hold != ControlHold::kControl &&
      (sim.integrator != Integrator::kRk4 || sim.control_period != 0.0))
    throw InputError("--hold",
                     std::string(ToString(sim.hold)) + " needs --integrator rk4 and no --period");
}

const CLI::Validator& RealNumber() {
  static const CLI::Validator v(
      [](std::string& s) -> std::string {
        // from_chars reads decimal and scientific notation only (no hex, no locale), and
        // reports overflow, which stream conversion would not.
        const char* first = s.data();
        const char* last = s.data() + s.size();
        if (first != last && *first == '+') ++first;  // from_chars refuses a leading '+'
        double value = 0.0;
        const auto [end, ec] = std::from_chars(first, last, value);
        if (s.empty() || ec == std::errc::invalid_argument || end != last)
          return fmt::format("expected a number, got '{}'", s);
        if (ec == std::errc::result_out_of_range)
          return fmt::format("'{}' is out of the range of a double", s);
        if (!std::isfinite(value)) return fmt::format("expected a finite number, got '{}'", s);
        return {};
      },
      "NUMBER");
  return v;
}

const CLI::Validator& NonEmpty() {
  static const CLI::Validator v(
      [](std::string& s) { return s.empty() ? std::string("expected a path, got ''") : ""; },
      "PATH");
  return v;
}

std::string OneLine(std::string text) {
  for (char& c : text)
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) c = ' ';
  while (!text.empty() && text.back() == ' ') text.pop_back();
  return text;
}

void RobotOptions::Add(CLI::App& app) {
  app.add_option("--params", params, "built-in parameter set: ev3 (the paper's robot) or nxtway-gs")
      ->capture_default_str();
  app.add_option("--config", config, "TOML file with [robot] and [weights] on top of --params")
      ->check(NonEmpty());
}

TwrConfig RobotOptions::Load() const {
  TwrConfig cfg;
  cfg.robot = AsFlag("params", "--params", [&] { return PresetSpec(params); });
  if (!config.empty()) cfg = LoadTwrConfig(config, cfg);
  cfg.robot.Resolve();
  cfg.weights.Validate();
  return cfg;
}

// Digits only, as a whole number in [0, 2^64): digits only (CLI11 would wrap "-1" round to 2^64 -
// 1).
std::uint64_t ParseSeed(const std::string& text) {
  std::uint64_t v = 0;
  const char* last = text.data() + text.size();
  const auto [end, ec] = std::from_chars(text.data(), last, v);
  if (text.empty() || ec != std::errc() || end != last)
    throw InputError("--seed", fmt::format("expected a whole number in [0, 2^64), got '{}'", text));
  return v;
}

// [has counts, double updates, max bits, has x6, peak x6's mantissa, pairs, its exponent,
// control failures, proved falls, has the x6 step, max x6 step, x6 step reversals, (bits,
// count) * pairs]: every count is below 2^53, so doubles carry them exactly.
std::vector<double> PackNumerics(const RunNumerics& n) {
  const ScaledValue x6 = n.peak_abs_x6.value_or(ScaledValue{});
  std::vector<double> w = {n.precision ? 1.0 : 0.0,
                           0.0,
                           0.0,
                           n.peak_abs_x6 ? 1.0 : 0.0,
                           x6.mantissa,
                           0.0,
                           static_cast<double>(x6.exponent),
                           static_cast<double>(n.control_failures),
                           static_cast<double>(n.proved_falls),
                           n.max_x6_step ? 1.0 : 0.0,
                           n.max_x6_step.value_or(0.0),
                           static_cast<double>(n.x6_step_reversals)};
  if (n.precision) {
    w[1] = static_cast<double>(n.precision->double_updates);
    w[2] = n.precision->max_bits;
    w[5] = static_cast<double>(n.precision->multiprecision.size());
    for (const auto& [bits, count] : n.precision->multiprecision) {
      w.push_back(bits);
      w.push_back(static_cast<double>(count));
    }
  }
  return w;
}

RunNumerics UnpackNumerics(const std::vector<double>& w) {
  constexpr std::size_t head = 12;
  if (w.size() < head || w.size() != head + 2 * static_cast<std::size_t>(w[5]))
    throw std::runtime_error(fmt::format("a run summary of {} words is malformed", w.size()));
  RunNumerics n;
  if (w[0] != 0.0) {
    PrecisionCounts& c = n.precision.emplace();
    c.double_updates = static_cast<long>(w[1]);
    c.max_bits = static_cast<int>(w[2]);
    for (std::size_t i = head; i < w.size(); i += 2)
      c.multiprecision.emplace_back(static_cast<int>(w[i]), static_cast<long>(w[i + 1]));
  }
  if (w[3] != 0.0) n.peak_abs_x6 = ScaledValue{w[4], static_cast<int>(w[6])};
  n.control_failures = static_cast<long>(w[7]);
  n.proved_falls = static_cast<long>(w[8]);
  if (w[9] != 0.0) n.max_x6_step = w[10];
  n.x6_step_reversals = static_cast<long>(w[11]);
  return n;
}

}  // namespace nfoc::cli
