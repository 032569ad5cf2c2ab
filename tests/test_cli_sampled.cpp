// `nfoc simulate --period / --compute-delay / --loc-design`: bad input is one stderr line naming
// the flag with exit 2; a sampled run reports its period and differs from the unsampled one.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"

namespace {

namespace fs = std::filesystem;
using nfoc::testing_cli::CliResult;
using nlohmann::json;

class SampledCli : public nfoc::testing_cli::CliTest {};

using nfoc::testing_cli::ExpectInputError;

struct Bad {
  const char* name;
  std::vector<std::string> args;
  const char* field;
};

TEST_F(SampledCli, BadPeriodsAreOneLineNamingTheFlagWithExitTwo) {
  const std::vector<Bad> cases = {
      {"zero_period", {"--period", "0"}, "--period"},
      {"negative_period", {"--period", "-0.004"}, "--period"},
      {"nan_period", {"--period", "nan"}, "--period"},
      {"fractional_steps", {"--period", "0.0045"}, "--period"},
      {"below_one_step", {"--period", "0.0005"}, "--period"},
      {"dt_above_1ms", {"--period", "0.004", "--dt", "0.002"}, "--dt"},
      {"delay_without_period", {"--compute-delay"}, "--compute-delay"},
      {"discrete_without_period",
       {"--controller", "loc", "--loc-design", "discrete"},
       "--loc-design"},
      {"discrete_nfoc", {"--period", "0.004", "--loc-design", "discrete"}, "--loc-design"},
      {"unknown_design", {"--controller", "loc", "--loc-design", "z"}, "--loc-design"},
  };
  for (const Bad& c : cases) {
    SCOPED_TRACE(c.name);
    std::vector<std::string> args = {"simulate", "--pitch", "5", "--duration", "0.1"};
    args.insert(args.end(), c.args.begin(), c.args.end());
    ExpectInputError(Run(args), c.field);
  }
}

TEST_F(SampledCli, SampledRunReportsItsPeriodAndDiffersFromTheUnsampledOne) {
  auto run = [&](const std::vector<std::string>& extra) {
    std::vector<std::string> args = {"simulate", "--controller", "loc", "--pitch",
                                     "20",       "--duration",   "2",   "--json"};
    args.insert(args.end(), extra.begin(), extra.end());
    const CliResult r = Run(args);
    EXPECT_EQ(r.code, 0) << r.err;
    return json::parse(r.out);
  };
  const json plain = run({});
  const json sampled = run({"--period", "0.004"});
  const json late = run({"--period", "0.004", "--compute-delay"});
  const json discrete = run({"--period", "0.004", "--loc-design", "discrete"});
  EXPECT_TRUE(plain["period"].is_null());
  EXPECT_EQ(sampled["period"].get<double>(), 0.004);
  EXPECT_TRUE(late["compute_delay"].get<bool>());
  EXPECT_EQ(discrete["loc_design"], "discrete");
  EXPECT_NE(discrete["scenario"].get<std::string>().find("discrete LQR at 4 ms"),
            std::string::npos);
  // One update per 4 ms sample over 2 s (500), against one per 1 ms step (2000).
  EXPECT_EQ(plain["control_updates"].get<long>(), 2000);
  EXPECT_EQ(sampled["control_updates"].get<long>(), 500);
  // All three balance from 20 deg, each on its own trajectory.
  for (const json* j : {&plain, &sampled, &late, &discrete}) EXPECT_TRUE((*j)["stable"]);
  // The first sample is the same law at the same state (peak |v| at t = 0 agrees); the peak
  // pitch rate comes later and shows the hold, the delay and the other gain.
  EXPECT_NE(plain["peak_pitch_rate_deg_s"], sampled["peak_pitch_rate_deg_s"]);
  EXPECT_NE(sampled["peak_pitch_rate_deg_s"], late["peak_pitch_rate_deg_s"]);
  EXPECT_NE(sampled["peak_pitch_rate_deg_s"], discrete["peak_pitch_rate_deg_s"]);
}

}  // namespace

namespace {

TEST_F(SampledCli, RangeBasinAndMonteCarloTakeThePeriodFlags) {
  // A period that is not a whole number of steps is refused by each sweep, naming --period.
  for (const std::vector<std::string>& cmd :
       {std::vector<std::string>{"range", "--controller", "loc", "--dt", "1e-3"},
        std::vector<std::string>{"basin", "--controller", "loc", "--out", "b"},
        std::vector<std::string>{"montecarlo", "--controller", "loc", "--runs", "2", "--pitch", "5",
                                 "--no-search"}}) {
    std::vector<std::string> args = cmd;
    args.insert(args.end(), {"--period", "0.0045"});
    SCOPED_TRACE(cmd[0]);
    ExpectInputError(Run(args), "--period");
    args = cmd;
    args.insert(args.end(), {"--loc-design", "discrete"});  // without a period
    ExpectInputError(Run(args), "--loc-design");
  }
  // LOC's range over 40-70 deg at 0.5 deg: a 16 ms zero-order hold must cost it some of its
  // range (measured here: 66.0 deg continuous, 64.0 deg at 16 ms); the same flags reach the
  // search's every run.
  auto range = [&](std::vector<std::string> extra) {
    std::vector<std::string> args = {
        "range", "--controller", "loc", "--dt",         "1e-3", "--lo",       "40", "--hi",
        "70",    "--scan-step",  "2.5", "--resolution", "0.5",  "--duration", "5",  "--json"};
    args.insert(args.end(), extra.begin(), extra.end());
    const CliResult r = Run(args);
    EXPECT_EQ(r.code, 0) << r.err;
    return json::parse(r.out).at("last_stable_deg").get<double>();
  };
  const double continuous = range({});
  const double sampled = range({"--period", "0.016"});
  EXPECT_LT(sampled, continuous - 0.5) << "continuous " << continuous << ", 16 ms " << sampled;
}

}  // namespace
