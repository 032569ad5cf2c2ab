// The robot as it really is on every command that runs it (issue 17): the discrete SDRE
// (--nfoc-design), the sensor flags on range, basin and montecarlo as on simulate, --battery as
// the limit, and seeded sensor noise that gives the same bytes for any thread count.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"

namespace {

using nfoc::testing_cli::CliResult;
using nfoc::testing_cli::ExpectInputError;
using nlohmann::json;

class RealCli : public nfoc::testing_cli::CliTest {};

std::vector<std::string> With(std::vector<std::string> args, const std::vector<std::string>& more) {
  args.insert(args.end(), more.begin(), more.end());
  return args;
}

const std::vector<std::string> kNfoc = {"simulate", "--controller", "nfoc",  "--pitch",
                                        "30",       "--period",     "0.004", "--duration",
                                        "5",        "--json"};

TEST_F(RealCli, DiscreteSdreBalancesAndDiffersFromTheFrozenCare) {
  const CliResult d = Run(With(kNfoc, {"--nfoc-design", "discrete"}));
  ASSERT_EQ(d.code, 0) << d.err;
  const json jd = json::parse(d.out);
  EXPECT_EQ(jd["nfoc_design"], "discrete");
  EXPECT_TRUE(jd["stable"].get<bool>()) << jd["verdict"];
  const CliResult c = Run(kNfoc);
  ASSERT_EQ(c.code, 0) << c.err;
  const json jc = json::parse(c.out);
  EXPECT_EQ(jc["nfoc_design"], "continuous");
  // Two designs of one loop: the same sign of answer, not the same run.
  EXPECT_NE(jd["peak_voltage_V"], jc["peak_voltage_V"]);
  // Under the 8.3 V limit the discrete SDRE runs on the augmented model with Q_66(x6), from
  // 10 deg (from 20 deg x6 winds up until the DARE is no longer accurate in double: exit 1).
  const CliResult s = Run({"simulate", "--controller", "nfoc", "--pitch", "10", "--period", "0.004",
                           "--nfoc-design", "discrete", "--saturation", "ev3", "--json"});
  ASSERT_EQ(s.code, 0) << s.err;
  EXPECT_TRUE(json::parse(s.out)["stable"].get<bool>());
  EXPECT_LE(json::parse(s.out)["peak_voltage_V"].get<double>(), 8.3 + 1e-9);
}

TEST_F(RealCli, BadDesignAndSensorFlagsAreOneLineWithExitTwo) {
  ExpectInputError(Run({"simulate", "--pitch", "5", "--nfoc-design", "discrete"}), "--nfoc-design");
  ExpectInputError(Run(With(kNfoc, {"--nfoc-design", "sampled"})), "--nfoc-design");
  ExpectInputError(Run({"simulate", "--controller", "loc", "--pitch", "5", "--period", "0.004",
                        "--nfoc-design", "discrete"}),
                   "--nfoc-design");
  // The sweeps take the same flags with the same checks.
  for (const std::vector<std::string>& cmd :
       {std::vector<std::string>{"range", "--controller", "loc", "--dt", "1e-3"},
        std::vector<std::string>{"basin", "--controller", "loc", "--out", "b"},
        std::vector<std::string>{"montecarlo", "--controller", "loc", "--runs", "2", "--pitch", "5",
                                 "--no-search"}}) {
    SCOPED_TRACE(cmd[0]);
    ExpectInputError(Run(With(cmd, {"--sensors", "kinect"})), "--sensors");
    ExpectInputError(Run(With(cmd, {"--estimator", "oracle"})), "--estimator");
    ExpectInputError(Run(With(cmd, {"--battery", "0"})), "--battery");
    ExpectInputError(Run(With(cmd, {"--battery", "20.5"})), "--battery");
    ExpectInputError(Run(With(cmd, {"--nfoc-design", "discrete"})), "--nfoc-design");
  }
}

TEST_F(RealCli, BatterySetsTheLimitWhenNoSaturationIsGiven) {
  const CliResult r = Run({"simulate", "--controller", "loc", "--pitch", "20", "--period", "0.004",
                           "--duration", "3", "--battery", "6.5", "--json"});
  ASSERT_LE(r.code, 1) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["saturation_V"], 6.5);
  EXPECT_LE(j["peak_voltage_V"].get<double>(), 6.5 + 1e-9);
  // NFOC on the EV3's sensors (the EKF by default) at a tired battery: its augmented design's
  // x6 is the controller's own, the EKF estimates the rest.
  const CliResult n = Run({"simulate", "--controller", "nfoc", "--pitch", "10", "--period", "0.004",
                           "--duration", "5", "--sensors", "ev3", "--battery", "6.5", "--json"});
  ASSERT_EQ(n.code, 0) << n.err;
  const json jn = json::parse(n.out);
  EXPECT_EQ(jn["estimator"], "ekf");
  EXPECT_EQ(jn["battery_V"], 6.5);
  EXPECT_EQ(jn["saturation_V"], 6.5);
  EXPECT_TRUE(jn.contains("estimation"));
  // A design limit above the battery would reach the motors unclipped on that path.
  ExpectInputError(Run({"simulate", "--controller", "nfoc", "--pitch", "10", "--period", "0.004",
                        "--sensors", "ev3", "--battery", "6.5", "--saturation", "maxon"}),
                   "--saturation");
}

std::string Slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A run's sensor noise derives from the seed and its initial condition only, so the order and
// the thread a sweep's runs take cannot change a byte.
TEST_F(RealCli, SeededSensorNoiseGivesTheSameBytesForAnyThreadCount) {
  const std::vector<std::string> sensed = {"--period", "0.004", "--sensors", "ev3", "--seed", "5"};
  auto range = [&](const char* threads) {
    const CliResult r = Run(With(
        {"range", "--controller", "loc", "--dt", "1e-3", "--lo", "0", "--hi", "40", "--scan-step",
         "10", "--resolution", "2", "--duration", "3", "--json", "--threads", threads},
        sensed));
    EXPECT_EQ(r.code, 0) << r.err;
    return r.out;
  };
  const std::string r1 = range("1");
  EXPECT_EQ(r1, range("2"));
  EXPECT_GT(json::parse(r1)["last_stable_deg"].get<double>(), 0.0);

  auto basin = [&](const char* threads, const char* out) {
    const CliResult r = Run(With({"basin", "--controller", "loc", "--pitch-range", "0:30:4",
                                  "--pitch-rate-range", "-50:50:3", "--duration", "2", "--dt",
                                  "1e-3", "--threads", threads, "--out", (dir_ / out).string()},
                                 sensed));
    EXPECT_EQ(r.code, 0) << r.err;
    return Slurp(dir_ / out / "basin.csv");
  };
  const std::string b1 = basin("1", "b1");
  EXPECT_FALSE(b1.empty());
  EXPECT_EQ(b1, basin("2", "b2"));

  auto mc = [&](const char* threads) {
    const CliResult r = Run({"montecarlo", "--controller", "loc", "--runs", "4", "--pitch", "10",
                             "--no-search", "--duration", "2", "--period", "0.004", "--sensors",
                             "ev3", "--seed", "5", "--threads", threads, "--json"});
    EXPECT_EQ(r.code, 0) << r.err;
    return r.out;
  };
  EXPECT_EQ(mc("1"), mc("2"));
}

}  // namespace
