#pragma once
// Runs the built nfoc binary (NFOC_CLI_PATH) for the command-line tests: arguments shell-quoted,
// stdout and stderr captured through files in a test's directory, stdin empty.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace nfoc::testing_cli {

struct CliResult {
  int code = -1;  ///< a signal (a crash) leaves -1, which no expectation accepts
  std::string out, err;
};

inline std::string ReadAll(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

inline std::string ShellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

inline CliResult RunCli(const std::filesystem::path& dir, const std::vector<std::string>& args) {
  std::string cmd = ShellQuote(NFOC_CLI_PATH);
  // Appended piece by piece: GCC 12 warns (-Wrestrict, a false positive) on "x" + string.
  for (const auto& a : args) cmd.append(" ").append(ShellQuote(a));
  const std::filesystem::path out = dir / "stdout.txt", err = dir / "stderr.txt";
  cmd.append(" >").append(ShellQuote(out.string()));
  cmd.append(" 2>").append(ShellQuote(err.string())).append(" </dev/null");
  const int status = std::system(cmd.c_str());
  CliResult r;
  if (status != -1 && WIFEXITED(status)) r.code = WEXITSTATUS(status);
  r.out = ReadAll(out);
  r.err = ReadAll(err);
  return r;
}

}  // namespace nfoc::testing_cli
