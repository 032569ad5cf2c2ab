#pragma once
#include <functional>

#include <CLI/CLI.hpp>

namespace nfoc::cli {

/// Each Add* registers a subcommand and returns the function main runs when it is selected.
/// The function returns the exit code; it may throw InputError (exit 2).
using Command = std::function<int()>;

Command AddGains(CLI::App& app);
Command AddSimulate(CLI::App& app);
Command AddCare(CLI::App& app);
Command AddRange(CLI::App& app);
Command AddCtrb(CLI::App& app);
Command AddReproduce(CLI::App& app);
Command AddMontecarlo(CLI::App& app);
Command AddBasin(CLI::App& app);
Command AddBound(CLI::App& app);
Command AddSdc(CLI::App& app);

}  // namespace nfoc::cli
