// The region-of-attraction map (nfoc basin): the grid is split without gaps or overlaps, the
// result does not depend on threads, shares or order (each run starts from a reset controller),
// the map agrees with single runs and with physics at its corners, and the command's interface.
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cli_run.hpp"

#include "nfoc/error.hpp"
#include "nfoc/twr/basin.hpp"

namespace nfoc {
namespace {

namespace fs = std::filesystem;

BasinOptions SmallMap(ControllerKind kind) {
  BasinOptions o;
  o.scenario.controller = kind;
  o.pitch_deg = GridAxis::Linear(-100.0, 100.0, 9);  // 25 deg apart, 0 included
  o.pitch_rate_deg_s = GridAxis::Linear(-400.0, 400.0, 5);
  o.run.sim.dt = 1e-3;
  o.run.sim.duration = 3.0;
  return o;
}

TEST(Basin, SharesCoverTheGridOnce) {
  for (int shares : {1, 2, 3, 7}) {
    std::multiset<std::size_t> seen;
    for (int s = 0; s < shares; ++s)
      for (std::size_t i : BasinShare(100, s, shares)) seen.insert(i);
    ASSERT_EQ(seen.size(), 100u) << shares << " shares";
    for (std::size_t i = 0; i < 100; ++i) EXPECT_EQ(seen.count(i), 1u) << "cell " << i;
  }
  EXPECT_THROW(BasinShare(10, 2, 2), InputError);
}

// Byte-identical CSV with 1 and 2 threads, and when the map is assembled from two shares
// computed separately (what the MPI ranks do).
TEST(Basin, IndependentOfThreadsAndShares) {
  BasinOptions o = SmallMap(ControllerKind::kNfoc);
  o.parallel.threads = 1;
  const BasinMap one = MapBasin(o);
  o.parallel.threads = 2;
  const BasinMap two = MapBasin(o);
  EXPECT_EQ(BasinCsv(one), BasinCsv(two));

  BasinMap merged = MapBasin(o, BasinShare(one.size(), 0, 2));
  const BasinMap other = MapBasin(o, BasinShare(one.size(), 1, 2));
  for (std::size_t i : BasinShare(one.size(), 1, 2)) merged.cells[i] = other.cells[i];
  EXPECT_EQ(BasinCsv(merged), BasinCsv(one));
}

// The map's cells are the single runs they stand for, and its corners are what physics says:
// upright at rest settles at once; 100 deg of pitch falling further at 400 deg/s is lost.
TEST(Basin, CellsAreTheRunsTheyStandFor) {
  const BasinOptions o = SmallMap(ControllerKind::kLoc);
  const BasinMap map = MapBasin(o);
  ASSERT_EQ(map.size(), 45u);
  const std::size_t origin = 2 * 9 + 4;  // rate index 2 (0 deg/s), pitch index 4 (0 deg)
  EXPECT_EQ(map.PitchDeg(origin), 0.0);
  EXPECT_EQ(map.PitchRateDegS(origin), 0.0);
  EXPECT_TRUE(map.cells[origin].stable);
  ASSERT_TRUE(map.cells[origin].settle_time_s);
  EXPECT_EQ(*map.cells[origin].settle_time_s, 0.0);
  const std::size_t lost = 4 * 9 + 8;  // +100 deg at +400 deg/s
  EXPECT_FALSE(map.cells[lost].stable);
  EXPECT_EQ(map.cells[lost].status, RunStatus::kDiverged);
  EXPECT_LT(map.cells[lost].stop_time_s, 1.0) << "a fall past 135 deg stops the run early";

  CareSummary why;
  auto e = TwrExperiment::Build(o.scenario, &why);
  ASSERT_TRUE(e);
  for (std::size_t i : {std::size_t{3}, std::size_t{21}, std::size_t{30}, lost}) {
    TwrRunOptions run = o.run;
    run.pitch_deg = map.PitchDeg(i);
    run.pitch_rate_deg_s = map.PitchRateDegS(i);
    const TwrRunResult r = e->Run(run);
    EXPECT_EQ(r.stable, map.cells[i].stable) << "cell " << i;
    EXPECT_EQ(r.sim.stop_time, map.cells[i].stop_time_s) << "cell " << i;
  }
  // Symmetry of the model: (psi, psi_dot) and (-psi, -psi_dot) have the same fate.
  for (std::size_t i = 0; i < map.size(); ++i)
    EXPECT_EQ(map.cells[i].stable, map.cells[map.size() - 1 - i].stable) << "cell " << i;
}

TEST(Basin, PaperRangesForTheMarks) {
  TwrScenario s;
  EXPECT_EQ(PaperRangeDeg(s), 87.2);
  s.controller = ControllerKind::kLoc;
  EXPECT_EQ(PaperRangeDeg(s), 65.7);
  s.saturation_V = 48.0;
  EXPECT_EQ(PaperRangeDeg(s), 56.3);
  s.saturation_V = 8.3;
  EXPECT_FALSE(PaperRangeDeg(s));
}

using testing_cli::CliResult;
using testing_cli::ReadAll;

// The basin tests write arguments as one string, split at spaces (their temp paths have none).
CliResult RunCli(const fs::path& dir, const std::string& args) {
  std::vector<std::string> split;
  std::istringstream in(args);
  for (std::string word; in >> word;) split.push_back(word);
  return testing_cli::RunCli(dir, split);
}

class BasinCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("nfoc_test_basin_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  fs::path dir_;
};

TEST_F(BasinCli, WritesTheCsvTheLibraryComputes) {
  const fs::path out = dir_ / "map";
  const CliResult r = RunCli(dir_,
                             "basin --controller loc --pitch-range -100:100:9 "
                             "--pitch-rate-range -400:400:5 --duration 3 --threads 2 --out " +
                                 out.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("45 initial states"), std::string::npos) << r.out;
  EXPECT_EQ(ReadAll(out / "basin.csv"), BasinCsv(MapBasin(SmallMap(ControllerKind::kLoc))));
  EXPECT_TRUE(fs::exists(out / "basin_grid.dat"));
}

TEST_F(BasinCli, BadInputIsOneLineExitTwo) {
  const std::string out = " --out " + (dir_ / "x").string();
  for (const auto& [args, field] : std::vector<std::pair<std::string, std::string>>{
           {"basin --pitch-range 1:2" + out, "--pitch-range"},
           {"basin --pitch-range 10:-10:5" + out, "--pitch-range"},
           {"basin --pitch-rate-range a:1:5" + out, "--pitch-rate-range"},
           {"basin --pitch-range -200:0:5" + out, "pitch-range"},
           {"basin --dt 0" + out, "dt"},
           {"basin --controller pid" + out, "controller"},
           {"basin --out /proc/nfoc_cannot_be_here", "--out"},  // refused before the sweep
       }) {
    const CliResult r = RunCli(dir_, args);
    EXPECT_EQ(r.code, 2) << args << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << args << ": " << r.err;
    EXPECT_NE(r.err.find(field), std::string::npos) << args << ": " << r.err;
  }
}

}  // namespace
}  // namespace nfoc
