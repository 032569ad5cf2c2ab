// `nfoc bound`: the bound with its JSON, CSV and figure, and bad input as one line with exit 2.
#include <algorithm>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "cli_run.hpp"

namespace {

namespace fs = std::filesystem;
using nfoc::testing_cli::ExpectInputError;
using nlohmann::json;

class BoundCli : public nfoc::testing_cli::CliTest {};

TEST_F(BoundCli, BadInputIsOneLineNamingTheFlagWithExitTwo) {
  struct Bad {
    std::vector<std::string> args;
    const char* field;
  };
  const std::vector<Bad> cases = {
      {{"bound", "--saturation", "0"}, "--saturation"},
      {{"bound", "--saturation", "-8.3"}, "--saturation"},
      {{"bound", "--saturation", "volts"}, "--saturation"},
      {{"bound", "--saturation", "8.3", "--box", "10,0,5"}, "--box"},
      {{"bound", "--saturation", "8.3", "--box", "10,-1,5"}, "--box"},
      {{"bound", "--saturation", "8.3", "--box", "10,1"}, "--box"},
      {{"bound", "--saturation", "8.3", "--resolution", "0"}, "--resolution"},
      {{"bound", "--saturation", "8.3", "--horizon", "-1"}, "--horizon"},
      {{"bound", "--saturation", "8.3", "--intervals", "1"}, "--intervals"},
      {{"bound", "--saturation", "8.3", "--params", "nope"}, "--params"},
  };
  for (const Bad& c : cases) {
    SCOPED_TRACE(c.args.back());
    ExpectInputError(Run(c.args), c.field);
  }
}

// The linearised model: cheap (its NLPs are convex) and checked against the closed form.
TEST_F(BoundCli, LinearisedBoundJsonCsvAndFigure) {
  const fs::path out = dir_ / "b";
  const auto r = Run({"bound", "--saturation", "8.3", "--linearised", "--resolution", "0.05",
                      "--json", "--out", out.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j.at("status"), "bracketed");
  const double bound = j.at("bound_deg").get<double>(), slab = j.at("slab_deg").get<double>();
  EXPECT_LE(bound, slab + 1e-6);
  EXPECT_GE(j.at("first_unrecoverable_deg").get<double>(), slab - 1e-6);
  // The minimum-time solve, warm then (if that fails) cold, converges here; on CI's machine it
  // once did not (IPOPT's path follows the last bits), and then the feasible recovery at the
  // limit is the history written. Either way there is one, and it is said which.
  const json& mt = j.at("minimum_time");
  EXPECT_LE(mt.at("attempts").get<int>(), 2);
  ASSERT_TRUE(j.contains("history"));
  if (mt.at("status") == "recoverable") {
    EXPECT_EQ(j.at("history"), "minimum time");
    EXPECT_GT(mt.at("time_s").get<double>(), 0.0);
    EXPECT_LE(mt.at("max_defect").get<double>(), 1e-9);  // 10x IPOPT's constraint tolerance
  } else {
    EXPECT_EQ(j.at("history"), "feasible, not minimum time");
    std::cerr << "note: the minimum-time solve failed: " << mt.at("solver_status") << "\n";
  }
  EXPECT_TRUE(j.at("box").at("lqr_certified").get<bool>());
  const std::string csv = nfoc::testing_cli::ReadAll(out / "bound.csv");
  EXPECT_EQ(csv.rfind("t,v,theta_dot,psi,psi_dot\n", 0), 0u);
  EXPECT_GT(std::count(csv.begin(), csv.end(), '\n'), 100);
  if (j.at("figure_problem").get<std::string>().empty()) {
    EXPECT_TRUE(fs::exists(out / "bound.png"));
    EXPECT_TRUE(fs::exists(out / "bound.svg"));
  }
}

}  // namespace
