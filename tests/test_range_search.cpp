// The range search on probes whose boundary is known exactly.
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "nfoc/error.hpp"
#include "nfoc/twr/range.hpp"

namespace nfoc {
namespace {

StabilityProbe Threshold(double boundary, std::atomic<int>* calls = nullptr) {
  return [boundary, calls](double pitch, unsigned) {
    if (calls) ++*calls;
    return RangeProbe{pitch, pitch < boundary, pitch < boundary ? "stable" : "fell", {}};
  };
}

TEST(RangeSearch, FindsAnAnalyticBoundaryToTheResolution) {
  RangeSearchOptions o;
  for (double boundary : {37.123, 0.005 + 12.0, 89.999, 65.75}) {
    const RangeResult r = FindStabilisationLimit(Threshold(boundary), o);
    ASSERT_TRUE(r.last_stable_deg && r.first_unstable_deg);
    // The answer is the grid point just below the boundary, and the next one up.
    EXPECT_NEAR(*r.last_stable_deg, std::floor(boundary / 0.01 - 1e-9) * 0.01, 1e-9) << boundary;
    EXPECT_NEAR(*r.first_unstable_deg - *r.last_stable_deg, 0.01, 1e-9);
    EXPECT_EQ(r.failure_verdict, "fell");
  }
}

TEST(RangeSearch, NoProbeLiesPastHi) {
  // lo + i res rounds past hi for these (0.3 + 1347 x 0.1 = 135.00000000000003): a probe there
  // would be a start outside the stability criterion, which RunTwr refuses.
  for (const double res : {0.1, 0.05}) {
    RangeSearchOptions o;
    o.lo_deg = 0.3;
    o.hi_deg = 135.0;
    o.resolution_deg = res;
    o.scan_step_deg = 15.0;
    const RangeResult r = FindStabilisationLimit(Threshold(1e9), o);  // every probe stable
    ASSERT_TRUE(r.last_stable_deg) << res;
    EXPECT_EQ(*r.last_stable_deg, 135.0) << res;
    ASSERT_FALSE(r.probes.empty());
    for (const RangeProbe& p : r.probes) EXPECT_LE(p.pitch_deg, 135.0) << res;
  }
}

TEST(RangeSearch, TheResultTotalsItsProbesNumerics) {
  // Each probe reports one double update, one at 128 bits above 40 deg, and |x6| = its pitch:
  // the totals are then the probe count, the count above 40 deg, and the largest pitch probed.
  const StabilityProbe probe = [](double pitch, unsigned) {
    RunNumerics n;
    n.precision = PrecisionCounts{.double_updates = 1, .multiprecision = {}, .max_bits = 53};
    if (pitch > 40.0) {
      n.precision->multiprecision = {{128, 1}};
      n.precision->max_bits = 128;
    }
    n.peak_abs_x6 = ScaledValue{pitch, 0};
    return RangeProbe{pitch, pitch < 52.3, "", n};
  };
  const RangeResult r = FindStabilisationLimit(probe, RangeSearchOptions{});
  ASSERT_TRUE(r.numerics.precision);
  long above = 0;
  double highest = 0.0;
  for (const RangeProbe& p : r.probes) {
    above += p.pitch_deg > 40.0 ? 1 : 0;
    highest = std::max(highest, p.pitch_deg);
  }
  EXPECT_EQ(r.numerics.precision->double_updates, static_cast<long>(r.probes.size()));
  ASSERT_EQ(r.numerics.precision->multiprecision.size(), 1u);
  EXPECT_EQ(r.numerics.precision->multiprecision[0].second, above);
  EXPECT_EQ(r.numerics.precision->max_bits, 128);
  ASSERT_TRUE(r.numerics.peak_abs_x6);
  EXPECT_EQ(r.numerics.peak_abs_x6->ToDouble(), highest);
}

TEST(RangeSearch, SameAnswerWithOneOrTwoThreadsAndWithAHint) {
  RangeSearchOptions o;
  o.parallel.threads = 1;
  const RangeResult one = FindStabilisationLimit(Threshold(52.347), o);
  o.parallel.threads = 2;
  const RangeResult two = FindStabilisationLimit(Threshold(52.347), o);
  EXPECT_EQ(*one.last_stable_deg, *two.last_stable_deg);
  ASSERT_EQ(one.probes.size(), two.probes.size());
  for (std::size_t i = 0; i < one.probes.size(); ++i)
    EXPECT_EQ(one.probes[i].pitch_deg, two.probes[i].pitch_deg);
  // A hint far off (10 deg) still lands on the same answer: the bracket widens until it holds.
  for (double hint : {52.3, 42.0, 62.0, 0.0, 90.0}) {
    o.hint_deg = hint;
    std::atomic<int> calls{0};
    const RangeResult h = FindStabilisationLimit(Threshold(52.347, &calls), o);
    EXPECT_EQ(*h.last_stable_deg, *one.last_stable_deg) << "hint " << hint;
  }
  // A good hint saves most of the scan.
  o.hint_deg = 52.3;
  std::atomic<int> calls{0};
  FindStabilisationLimit(Threshold(52.347, &calls), o);
  EXPECT_LT(calls.load(), static_cast<int>(one.probes.size()) / 2);
}

TEST(RangeSearch, NoPitchRunsTwice) {
  // A hint 10 deg off widens the bracket several times, each time keeping one end of the last.
  for (double hint : {42.0, 62.0, 52.3}) {
    RangeSearchOptions o;
    o.hint_deg = hint;
    const RangeResult r = FindStabilisationLimit(Threshold(52.347), o);
    std::vector<double> pitches;
    for (const RangeProbe& p : r.probes) pitches.push_back(p.pitch_deg);
    std::sort(pitches.begin(), pitches.end());
    EXPECT_EQ(std::adjacent_find(pitches.begin(), pitches.end()), pitches.end()) << hint;
    EXPECT_NEAR(*r.last_stable_deg, 52.34, 1e-9) << hint;
  }
}

TEST(RangeSearch, EdgesOfTheInterval) {
  RangeSearchOptions o;
  const RangeResult all = FindStabilisationLimit(Threshold(1000.0), o);
  EXPECT_EQ(*all.last_stable_deg, 90.0);
  EXPECT_FALSE(all.first_unstable_deg);
  const RangeResult none = FindStabilisationLimit(Threshold(-1.0), o);
  EXPECT_FALSE(none.last_stable_deg);
  EXPECT_EQ(*none.first_unstable_deg, 0.0);
}

TEST(RangeSearch, ReportsStableIslandsAboveTheFirstFailure) {
  // Stable below 30 and again in [60, 70): the scan sees the island and says so.
  StabilityProbe probe = [](double p, unsigned) {
    const bool ok = p < 30.0 || (p >= 60.0 && p < 70.0);
    return RangeProbe{p, ok, ok ? "ok" : "fell", {}};
  };
  const RangeResult r = FindStabilisationLimit(probe, RangeSearchOptions{});
  EXPECT_NEAR(*r.last_stable_deg, 29.99, 1e-9);
  ASSERT_FALSE(r.stable_above_failure.empty());
  EXPECT_GE(r.stable_above_failure.front(), 60.0);
  EXPECT_LT(r.stable_above_failure.back(), 70.0);
}

TEST(RangeSearch, AscendingFindsTheBoundaryWithAtMostTwoFailures) {
  // A failure costs most: the walk up stops at the first, so it makes one or two (the pair).
  for (double boundary : {52.347, 52.351, 50.0001}) {
    RangeSearchOptions o;
    o.lo_deg = 50.0;
    o.hi_deg = 55.0;
    o.resolution_deg = 0.1;
    o.ascend = true;
    for (unsigned threads : {1u, 2u}) {
      o.parallel.threads = threads;
      const RangeResult r = FindStabilisationLimit(Threshold(boundary), o);
      ASSERT_TRUE(r.last_stable_deg && r.first_unstable_deg) << boundary;
      EXPECT_NEAR(*r.last_stable_deg, std::floor((boundary - 50.0) / 0.1) * 0.1 + 50.0, 1e-9);
      EXPECT_NEAR(*r.first_unstable_deg - *r.last_stable_deg, 0.1, 1e-9);
      const auto failures = std::count_if(r.probes.begin(), r.probes.end(),
                                          [](const RangeProbe& p) { return !p.stable; });
      EXPECT_GE(failures, 1);
      EXPECT_LE(failures, 2) << boundary;
      // Every grid point up to the failure, in order, each once.
      for (std::size_t i = 0; i < r.probes.size(); ++i)
        EXPECT_NEAR(r.probes[i].pitch_deg, 50.0 + 0.1 * static_cast<double>(i), 1e-9);
    }
  }
  RangeSearchOptions o;
  o.ascend = true;
  EXPECT_FALSE(FindStabilisationLimit(Threshold(-1.0), o).last_stable_deg);  // lo fails
  EXPECT_EQ(*FindStabilisationLimit(Threshold(1e3), o).last_stable_deg, 90.0);
  // An island above the failure in its pair is reported.
  const StabilityProbe island = [](double p, unsigned) {
    const bool ok = p < 1.0 || (p > 1.05 && p < 1.15);
    return RangeProbe{p, ok, ok ? "ok" : "fell", {}};
  };
  o.resolution_deg = 0.1;
  const RangeResult r = FindStabilisationLimit(island, o);
  EXPECT_NEAR(*r.first_unstable_deg, 1.0, 1e-9);
  ASSERT_EQ(r.stable_above_failure.size(), 1u);
  EXPECT_NEAR(r.stable_above_failure[0], 1.1, 1e-9);
  o.hint_deg = 1.0;
  EXPECT_THROW(FindStabilisationLimit(island, o), InputError);
}

TEST(RangeSearch, RejectsBadOptionsByField) {
  RangeSearchOptions o;
  o.resolution_deg = 0.0;
  EXPECT_THROW(FindStabilisationLimit(Threshold(1.0), o), InputError);
  o = RangeSearchOptions{};
  o.hi_deg = -5;
  try {
    FindStabilisationLimit(Threshold(1.0), o);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "hi");
  }
}

// A TWR probe holds one experiment per worker; a worker beyond its pool is refused, not an
// out-of-bounds read (AddressSanitizer found a test calling it so).
TEST(RangeSearch, TwrProbeRefusesWorkersBeyondItsPool) {
  TwrScenario s;
  s.controller = ControllerKind::kLoc;
  TwrRunOptions run;
  run.sim.duration = 0.5;
  const StabilityProbe probe = MakeTwrProbe(s, run, 1);
  EXPECT_NO_THROW(probe(10.0, 0));
  EXPECT_THROW(probe(10.0, 1), InputError);
}

TEST(RangeSearch, OnProbeSeesEveryProbeOnceAndOneAtATime) {
  RangeSearchOptions o;
  o.parallel.threads = 2;
  std::atomic<int> inside{0};
  int most_inside = 0;
  std::vector<double> seen;  // unguarded: the search must serialise the calls
  o.on_probe = [&](const RangeProbe& p) {
    most_inside = std::max(most_inside, ++inside);
    seen.push_back(p.pitch_deg);
    // Held open a while, so that unserialised calls from the two workers would overlap here.
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    --inside;
  };
  const RangeResult r = FindStabilisationLimit(Threshold(52.347), o);
  EXPECT_EQ(most_inside, 1);
  std::vector<double> probed;
  for (const RangeProbe& p : r.probes) probed.push_back(p.pitch_deg);
  std::sort(seen.begin(), seen.end());
  std::sort(probed.begin(), probed.end());
  EXPECT_EQ(seen, probed);
}

TEST(RangeSearch, TheLadderLogsEachProbeWithItsStep) {
  TwrScenario s;
  s.controller = ControllerKind::kLoc;
  TwrRunOptions run;
  run.sim.duration = 0.5;
  RangeSearchOptions o;
  o.lo_deg = 20.0;
  o.hi_deg = 80.0;
  o.resolution_deg = 5.0;
  o.scan_step_deg = 20.0;
  o.parallel.threads = 1;
  StepLadderOptions ladder;
  ladder.first_dt = 1e-3;
  ladder.min_dt = 5e-4;
  std::vector<double> steps;
  ladder.on_probe = [&](double dt, const RangeProbe&) { steps.push_back(dt); };
  const RangeLadderResult r = FindStabilisationLimitOverSteps(s, run, o, ladder);
  ASSERT_EQ(r.steps.size(), 2u);
  std::vector<double> expected;
  for (const RangeAtStep& rung : r.steps)
    expected.insert(expected.end(), rung.range.probes.size(), rung.dt);
  EXPECT_EQ(steps, expected);
}

TEST(RangeSearch, ExceptionsInAProbeReachTheCaller) {
  StabilityProbe bad = [](double p, unsigned) -> RangeProbe {
    if (p > 40) throw InputError("probe", "boom");
    return {p, true, "ok", {}};
  };
  EXPECT_THROW(FindStabilisationLimit(bad, RangeSearchOptions{}), InputError);
}

}  // namespace
}  // namespace nfoc
