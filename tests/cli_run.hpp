#pragma once
// Runs the built nfoc binary (NFOC_CLI_PATH) for the command-line tests: arguments shell-quoted,
// stdout and stderr captured through files in a test's directory, stdin empty. CliTest gives each
// test its own directory; ExpectInputError is the contract for bad input.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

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

/// A fresh directory per test (under the system's temporary directory, removed afterwards) and
/// Run() inside it.
class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    static std::atomic<int> counter{0};
    dir_ = std::filesystem::temp_directory_path() /
           ("nfoc_test_cli_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  CliResult Run(const std::vector<std::string>& args) const { return RunCli(dir_, args); }

  std::filesystem::path dir_;
};

/// The contract for bad input: exit 2, nothing on stdout, exactly one line on stderr that names
/// the field.
inline void ExpectInputError(const CliResult& r, const std::string& field) {
  EXPECT_EQ(r.code, 2) << "stderr: " << r.err;
  EXPECT_EQ(r.out, "");
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.back(), '\n');
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_NE(r.err.find(field), std::string::npos) << "'" << field << "' not named in: " << r.err;
}

}  // namespace nfoc::testing_cli
