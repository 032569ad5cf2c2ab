// One run's JSON and text from the library (what `nfoc simulate` prints under its flags).
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "nfoc/model/saturation.hpp"
#include "nfoc/twr/scenario.hpp"
#include "nfoc/twr/sweep_json.hpp"

namespace nfoc {
namespace {

TwrRunResult RunFrom(const TwrScenario& s, double pitch_deg, double dt, double duration) {
  CareSummary why;
  auto e = TwrExperiment::Build(s, &why);
  EXPECT_TRUE(e) << why.BriefReport();
  TwrRunOptions o;
  o.pitch_deg = pitch_deg;
  o.sim.dt = dt;
  o.sim.duration = duration;
  return e->Run(o);
}

TEST(RunJson, AStableRunSaysSoWithItsSettlingAndNoWindupFields) {
  TwrScenario s;
  s.controller = ControllerKind::kLoc;
  const TwrRunResult r = RunFrom(s, 30.0, 1e-3, 10.0);
  const nlohmann::json j = TwrRunResultJson(r);
  EXPECT_TRUE(j["stable"].get<bool>());
  EXPECT_EQ(j["status"], "completed");
  EXPECT_FALSE(j.contains("reason"));
  EXPECT_TRUE(j["settling_time_s"].is_number());
  EXPECT_EQ(j["final_state"].size(), 5u);
  EXPECT_FALSE(j.contains("peak_abs_x6"));
  EXPECT_FALSE(j.contains("max_x6_step"));
  EXPECT_FALSE(j.contains("precision")) << "LOC has no Riccati updates to count";
  const std::string text = TwrRunReport(r);
  std::istringstream lines(text);
  int n = 0;
  for (std::string line; std::getline(lines, line); ++n) EXPECT_EQ(line.rfind("  ", 0), 0u) << line;
  EXPECT_EQ(n, 4);
  EXPECT_NE(text.find("stable: at t = 10 s"), std::string::npos) << text;
}

TEST(RunJson, AWoundUpRunGivesItsPeakX6AndItsPrecisionCounts) {
  // 48 V, printed Q_c, from 88 deg for 30 ms at 2.5e-4 s: x6 passes 1e30 and double gives up,
  // so the counts have multiprecision updates.
  TwrScenario s;
  s.saturation_V = kMaxonEc60Volts;
  const TwrRunResult r = RunFrom(s, 88.0, 2.5e-4, 0.03);
  const nlohmann::json j = TwrRunResultJson(r);
  ASSERT_TRUE(j.contains("log10_peak_abs_x6"));
  EXPECT_GT(j["log10_peak_abs_x6"].get<double>(), 30.0);
  EXPECT_NEAR(j["peak_abs_x6"].get<double>(), r.metrics.peak_abs_x6->ToDouble(),
              1e-12 * r.metrics.peak_abs_x6->ToDouble());
  ASSERT_TRUE(j.contains("precision"));
  EXPECT_FALSE(j["precision"]["multiprecision"].empty());
  EXPECT_EQ(j["final_state"].size(), 6u);
  ASSERT_TRUE(j.contains("max_x6_step"));
  const double step = j["max_x6_step"].get<double>();
  EXPECT_GT(step, 0.0);
  EXPECT_EQ(j["x6_step_resolved"].get<bool>(), step <= kResolvedX6Step);
  EXPECT_GE(j["x6_step_reversals"].get<long>(), 0);
  EXPECT_NE(TwrRunReport(r).find("peak |x6| = "), std::string::npos);
  EXPECT_EQ(DescribePrecisionCounts(*r.precision).rfind("updates: ", 0), 0u);
}

}  // namespace
}  // namespace nfoc
