#pragma once
// Shared pieces of the nfoc subcommands: the robot/weights options and JSON helpers.
#include <cstdint>
#include <initializer_list>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"
#include "nfoc/io/care_json.hpp"      // CareSummaryJson
#include "nfoc/io/json.hpp"           // MatrixJson, VectorJson
#include "nfoc/io/matrix_format.hpp"  // FormatMatrix, FormatMatrixExact
#include "nfoc/riccati/care.hpp"
#include "nfoc/twr/config.hpp"
#include "nfoc/twr/run.hpp"
#include "nfoc/twr/sweep_json.hpp"  // NumberOrNull, PrecisionCountsJson, RunNumericsJson

namespace nfoc::cli {

/// Exit codes: 0 success, 1 numerical failure (reported with its cause), 2 bad input.
inline constexpr int kExitNumerical = 1;
inline constexpr int kExitInput = 2;

struct RobotOptions {
  std::string params = "ev3";
  std::string config;
  void Add(CLI::App& app);
  /// The preset, then the TOML file on top. @throws InputError.
  TwrConfig Load() const;
};

/// For every numeric option: the whole argument must be a finite decimal number ("abc", "",
/// "1,2", "0x10", "nan" and "1e400" are refused while parsing, naming the option).
const CLI::Validator& RealNumber();

/// A flag's value that must be finite / positive (and finite): InputError naming the flag.
/// The CLI's own checks: the command line uses only the library's public API.
void RequireFiniteFlag(const std::string& flag, double value);
void RequirePositiveFlag(const std::string& flag, double value);

/// --hold control|rate (SimulationOptions::hold), for the commands that run RK4 steps.
void AddHoldOption(CLI::App& app, std::string& hold);
/// Parses @p hold into @p sim after its integrator and period are set. @throws
/// InputError("--hold") for an unknown name or rate with the adaptive integrator or a period.
void ApplyHold(const std::string& hold, SimulationOptions& sim);

/// For file options: an empty argument is an error, not "option not given".
const CLI::Validator& NonEmpty();

/// Runs @p f; an InputError about the library's field @p field is re-thrown naming the
/// command-line flag @p flag instead (say "dt" -> "--dt"), so the user sees what to change.
template <class F>
decltype(auto) AsFlag(const std::string& field, const std::string& flag, F&& f) {
  try {
    return std::forward<F>(f)();
  } catch (const InputError& e) {
    if (e.field() != field) throw;
    std::string what = e.what();
    if (what.rfind(field + ": ", 0) == 0) what.erase(0, field.size() + 2);
    throw InputError(flag, what);
  }
}

/// AsFlag for several fields at once: @p flags pairs each library field with its flag.
template <class F>
decltype(auto) AsFlags(std::initializer_list<std::pair<const char*, const char*>> flags, F&& f) {
  try {
    return std::forward<F>(f)();
  } catch (const InputError& e) {
    for (const auto& [field, flag] : flags)
      if (e.field() == field) AsFlag(field, flag, [&]() -> int { throw e; });
    throw;
  }
}

/// A message on one line: newlines and other control characters (from a TOML key, a file name,
/// a library message) become spaces, so stderr holds exactly one line per error.
std::string OneLine(std::string text);

/// A fixed layout of doubles for gathering over processes, and back.
std::vector<double> PackNumerics(const RunNumerics& n);
/// @throws std::runtime_error on a vector PackNumerics did not make.
RunNumerics UnpackNumerics(const std::vector<double>& w);
/// --seed: a whole number in [0, 2^64), digits only. @throws InputError("--seed").
std::uint64_t ParseSeed(const std::string& text);

}  // namespace nfoc::cli
