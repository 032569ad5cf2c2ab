// `nfoc simulate --sensors / --estimator / --battery / --seed`: bad input is one stderr line
// naming the flag or the TOML field with exit 2; an EV3 run reports its estimation error and a
// seed gives the same output every time.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"

namespace {

namespace fs = std::filesystem;
using nfoc::testing_cli::CliResult;
using nlohmann::json;

class SensorsCli : public nfoc::testing_cli::CliTest {};

using nfoc::testing_cli::ExpectInputError;

const std::vector<std::string> kLoc = {"simulate", "--controller", "loc",        "--pitch", "5",
                                       "--period", "0.004",        "--duration", "2"};

std::vector<std::string> With(std::vector<std::string> args, const std::vector<std::string>& more) {
  args.insert(args.end(), more.begin(), more.end());
  return args;
}

TEST_F(SensorsCli, BadFlagsAreOneLineNamingTheFlagWithExitTwo) {
  struct Bad {
    std::vector<std::string> args;
    const char* field;
  };
  const std::vector<Bad> cases = {
      {{"--sensors", "kinect"}, "--sensors"},
      {{"--estimator", "oracle"}, "--estimator"},
      {{"--sensors", "ev3", "--battery", "0"}, "--battery"},
      {{"--sensors", "ev3", "--battery", "-3"}, "--battery"},
      {{"--sensors", "ev3", "--battery", "20.5"}, "--battery"},
      // With --saturation the battery sets nothing: ideal sensors have no drive model.
      {{"--battery", "8", "--saturation", "ev3"}, "--battery"},
      {{"--sensors", "ev3", "--seed", "-1"}, "--seed"},
      // The augmented design's phi(x6) up to 48 V would pass a 8.3 V drive unclipped.
      {{"--sensors", "ev3", "--saturation", "48"}, "--saturation"},
  };
  for (const Bad& c : cases) {
    SCOPED_TRACE(c.args[0] + " " + c.args[1]);
    ExpectInputError(Run(With(kLoc, c.args)), c.field);
  }
}

TEST_F(SensorsCli, BadSensorsTableIsOneLineNamingTheField) {
  struct Bad {
    const char* toml;
    const char* field;
  };
  const std::vector<Bad> cases = {
      {"[sensors]\ngyro_range_deg_s = 0\n", "sensors.gyro_range_deg_s"},
      {"[sensors]\ngyro_range_deg_s = -440\n", "sensors.gyro_range_deg_s"},
      {"[sensors]\ngyro_noise_deg_s = -0.5\n", "sensors.gyro_noise_deg_s"},
      {"[sensors]\nbattery_V = 25\n", "sensors.battery_V"},
  };
  for (const Bad& c : cases) {
    SCOPED_TRACE(c.toml);
    const fs::path cfg = dir_ / "robot.toml";
    std::ofstream(cfg) << c.toml;
    ExpectInputError(Run(With(kLoc, {"--sensors", "ev3", "--config", cfg.string()})), c.field);
  }
}

TEST_F(SensorsCli, Ev3RunReportsTheEstimationErrorAndRepeatsItsSeed) {
  const auto args =
      With(kLoc, {"--sensors", "ev3", "--estimator", "gyro", "--seed", "7", "--json"});
  const CliResult a = Run(args), b = Run(args);
  ASSERT_EQ(a.code, 0) << a.err;
  EXPECT_EQ(a.out, b.out);  // byte for byte
  const json j = json::parse(a.out);
  EXPECT_EQ(j["sensors"], "ev3");
  EXPECT_EQ(j["estimator"], "gyro");
  EXPECT_EQ(j["battery_V"], 8.3);
  ASSERT_TRUE(j.contains("estimation"));
  EXPECT_GT(j["estimation"]["peak_pitch_error_deg"].get<double>(), 0.0);
  EXPECT_GE(j["estimation"]["peak_pitch_error_deg"].get<double>(),
            j["estimation"]["rms_pitch_error_deg"].get<double>());
  EXPECT_LE(j["peak_voltage_V"].get<double>(), 8.3 + 1e-9);
  const CliResult c =
      Run(With(kLoc, {"--sensors", "ev3", "--estimator", "gyro", "--seed", "8", "--json"}));
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_NE(json::parse(c.out)["final_state"], j["final_state"]);
  // The exact estimator reports no estimation error.
  const CliResult d = Run(With(kLoc, {"--sensors", "ev3", "--estimator", "exact", "--json"}));
  ASSERT_EQ(d.code, 0) << d.err;
  EXPECT_FALSE(json::parse(d.out).contains("estimation"));
}

TEST_F(SensorsCli, TiredBatteryLowersThePeakVoltage) {
  const CliResult r = Run({"simulate", "--controller", "loc", "--pitch", "20", "--period", "0.004",
                           "--duration", "2", "--sensors", "ev3", "--battery", "6.5", "--json"});
  ASSERT_LE(r.code, 1) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["battery_V"], 6.5);
  EXPECT_LE(j["peak_voltage_V"].get<double>(), 6.5 + 1e-9);
}

}  // namespace
