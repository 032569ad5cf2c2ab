// The same command gives byte-identical output: on repeated runs, and with one or two threads
// for the sweeps (results are stored by index; searches cut their brackets the same way).
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace {

namespace fs = std::filesystem;

class Determinism : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        fs::temp_directory_path() /
        ("nfoc-determinism-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
         "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Runs `nfoc args` with stdout to a file; returns the file's bytes. Fails the test on a
  // non-zero exit.
  std::string Stdout(const std::string& args, const std::string& name) {
    const fs::path out = dir_ / name;
    const std::string cmd =
        std::string(NFOC_CLI_PATH) + " " + args + " > " + out.string() + " 2>/dev/null";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    return Read(out);
  }
  static std::string Read(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    return ss.str();
  }
  fs::path dir_;
};

TEST_F(Determinism, SimulateCsvAndJsonAreByteIdenticalAcrossRuns) {
  std::string csv[2], json[2];
  for (int i = 0; i < 2; ++i) {
    const fs::path c = dir_ / ("run" + std::to_string(i) + ".csv");
    json[i] =
        Stdout("simulate --controller nfoc --pitch 45 --duration 3 --json --csv " + c.string(),
               "run" + std::to_string(i) + ".json");
    csv[i] = Read(c);
  }
  ASSERT_GT(csv[0].size(), 1000u);
  EXPECT_EQ(csv[0], csv[1]);
  EXPECT_EQ(json[0], json[1]);
}

TEST_F(Determinism, RangeAnswerDoesNotDependOnTheThreadCount) {
  // LOC at a fixed step keeps this quick (~1 s); the search visits the same grid either way.
  const std::string args = "range --controller loc --dt 1e-3 --resolution 0.05 --json --threads ";
  const std::string one = Stdout(args + "1", "one.json");
  const std::string two = Stdout(args + "2", "two.json");
  ASSERT_NE(one.find("last_stable_deg"), std::string::npos);
  EXPECT_EQ(one, two);
}

// NFOC carries a warm start from update to update; a worker reusing its controller for the next
// probe must not carry it into that run (Simulate resets the controller), or the answer would
// depend on which worker ran what.
TEST_F(Determinism, NfocRangeAnswerDoesNotDependOnTheThreadCount) {
  const std::string args =
      "range --controller nfoc --dt 1e-3 --duration 3 --lo 80 --hi 90 --scan-step 2.5 "
      "--resolution 0.1 --json --threads ";
  const std::string one = Stdout(args + "1", "one.json");
  const std::string two = Stdout(args + "2", "two.json");
  ASSERT_NE(one.find("last_stable_deg"), std::string::npos);
  EXPECT_EQ(one, two);
}

TEST_F(Determinism, ControllabilityMapCsvDoesNotDependOnTheThreadCount) {
  const fs::path a = dir_ / "a", b = dir_ / "b";
  const std::string grid = "ctrb --x3-range -90:90:19 --x4-range -30000:30000:21 --no-plot --out ";
  Stdout(grid + a.string() + " --threads 1", "a.txt");
  Stdout(grid + b.string() + " --threads 2", "b.txt");
  int compared = 0;
  for (const auto& entry : fs::directory_iterator(a)) {
    if (entry.path().extension() != ".csv") continue;
    EXPECT_EQ(Read(entry.path()), Read(b / entry.path().filename())) << entry.path().filename();
    ++compared;
  }
  EXPECT_GT(compared, 0);
}

}  // namespace
