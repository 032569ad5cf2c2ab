// nfoc: nonlinear freezing optimal control of a two-wheel robot, from the command line.
// Exit codes: 0 done, 1 numerical failure (with its cause), 2 bad input (a one-line error).
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "build_commit.hpp"
#include "commands.hpp"
#include "common.hpp"
#include "nfoc/error.hpp"
#include "nfoc/version.hpp"

namespace {

// CLI11 reports "nfoc frobnicate" as "A subcommand is required"; say what was wrong instead.
std::string ParseErrorMessage(const CLI::App& app, const CLI::ParseError& e, int argc,
                              char** argv) {
  if (argc > 1 && argv[1][0] != '-') {
    std::string names;
    bool known = false;
    for (const CLI::App* sub : app.get_subcommands({})) {
      known = known || sub->get_name() == argv[1];
      names += (names.empty() ? "" : ", ") + sub->get_name();
    }
    if (!known) return "unknown command '" + std::string(argv[1]) + "', expected one of " + names;
  }
  return e.what();
}

}  // namespace

int main(int argc, char** argv) {
  using namespace nfoc::cli;
  CLI::App app{"nfoc: nonlinear freezing optimal control (SDRE) of a two-wheel robot"};
  app.set_version_flag("--version",
                       std::string("nfoc ") + nfoc::kVersion + " (commit " + BuildCommit() + ")");
  app.require_subcommand(1);
  std::vector<std::pair<CLI::App*, Command>> commands;
  auto add = [&](Command c) {
    commands.emplace_back(app.get_subcommands({}).back(), std::move(c));
  };
  add(AddGains(app));
  add(AddSimulate(app));
  add(AddCare(app));
  add(AddRange(app));
  add(AddCtrb(app));
  add(AddReproduce(app));
  add(AddMontecarlo(app));
  add(AddBasin(app));
  add(AddBound(app));
  add(AddSdc(app));
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);  // prints the version on stdout, exit 0
  } catch (const CLI::ParseError& e) {
    std::cerr << "nfoc: error: " << OneLine(ParseErrorMessage(app, e, argc, argv)) << "\n";
    return kExitInput;
  }
  int code = kExitInput;
  try {
    for (auto& [sub, run] : commands)
      if (sub->parsed()) {
        code = run();
        break;
      }
  } catch (const nfoc::InputError& e) {
    std::cerr << "nfoc: error: " << OneLine(e.what()) << "\n";
    return kExitInput;
  } catch (const std::exception& e) {
    std::cerr << "nfoc: internal error: " << OneLine(e.what()) << "\n";
    return kExitNumerical;
  } catch (...) {
    std::cerr << "nfoc: internal error: unknown exception\n";
    return kExitNumerical;
  }
  // A result that never reached its reader (a full disk, a closed pipe) is not a success.
  std::cout.flush();
  if (!std::cout) {
    std::cerr << "nfoc: error: stdout: cannot write the result\n";
    return kExitInput;
  }
  return code;
}
