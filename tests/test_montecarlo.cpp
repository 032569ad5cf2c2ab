// Monte Carlo robustness (issue 5 item 5): the Wilson interval, the plant sampler, the noise and
// delay wrapper, reproducibility across thread counts, and the command line's bad-input exits.
// LOC runs (a few ms each) keep the file quick; NFOC appears only where the claim is about it.
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include "cli_run.hpp"

#include "nfoc/control/lqr.hpp"
#include "nfoc/error.hpp"
#include "nfoc/twr/measured_controller.hpp"
#include "nfoc/twr/monte_carlo.hpp"
#include "nfoc/twr/range.hpp"
#include "nfoc/twr/scenario.hpp"

#include "alloc_counter.hpp"

namespace nfoc {
namespace {

namespace fs = std::filesystem;

// --- Wilson score interval ---------------------------------------------------------------

TEST(Wilson, MatchesNewcombesPublishedValues) {
  // Newcombe (1998), Stat. Med. 17:857, Table I, method 3 (score interval without continuity
  // correction), printed to 4 decimals: tolerance half a unit of the last digit.
  struct Case {
    std::size_t k, n;
    double lo, hi;
  };
  for (const Case& c : {Case{81, 263, 0.2553, 0.3662}, Case{15, 148, 0.0624, 0.1605},
                        Case{0, 20, 0.0, 0.1611}, Case{1, 29, 0.0061, 0.1718}}) {
    const Interval ci = WilsonInterval(c.k, c.n);
    EXPECT_NEAR(ci.lo, c.lo, 5e-5) << c.k << "/" << c.n;
    EXPECT_NEAR(ci.hi, c.hi, 5e-5) << c.k << "/" << c.n;
  }
}

TEST(Wilson, ClosedFormAtTheEnds) {
  // k = n: [n / (n + z^2), 1]; k = 0: [0, z^2 / (n + z^2)].
  const double z2 = 1.959963984540054 * 1.959963984540054;
  for (std::size_t n : {1u, 10u, 200u}) {
    const Interval all = WilsonInterval(n, n), none = WilsonInterval(0, n);
    EXPECT_NEAR(all.lo, n / (n + z2), 1e-14);
    EXPECT_EQ(all.hi, 1.0);
    EXPECT_EQ(none.lo, 0.0);
    EXPECT_NEAR(none.hi, z2 / (n + z2), 1e-14);
  }
  EXPECT_THROW(WilsonInterval(0, 0), InputError);
  EXPECT_THROW(WilsonInterval(3, 2), InputError);
}

// --- plant sampler ----------------------------------------------------------------------

TEST(SamplePlant, StaysWithinTheSpreadCoversItAndIsReproducible) {
  const RobotSpec c = Ev3Spec();
  ParameterSpread s;
  s.percent = {20, 5, 0, 10, 30, 1, 99.9};  // M, H, R, m, Kt, Kb, Rm
  const auto& params = SampledParameters();
  std::vector<double> lo(params.size(), 1e300), hi(params.size(), -1e300);
  for (std::uint64_t i = 0; i < 2000; ++i) {
    const RobotSpec p = SamplePlant(c, s, 42, i);
    for (std::size_t k = 0; k < params.size(); ++k) {
      const double v = p.*(params[k].member), v0 = c.*(params[k].member);
      const double rel = (v - v0) / v0 * 100.0;
      ASSERT_LE(std::abs(rel), s.percent[k] * (1 + 1e-12)) << params[k].name << " run " << i;
      lo[k] = std::min(lo[k], rel);
      hi[k] = std::max(hi[k], rel);
    }
    // Untouched fields and the derivations of RobotSpec.
    EXPECT_EQ(p.R, c.R);
    EXPECT_EQ(p.Jm, c.Jm);
    const RobotParameters r = p.Resolve();
    EXPECT_DOUBLE_EQ(r.L, p.H / 2);
    EXPECT_DOUBLE_EQ(r.Jw, p.m * p.R * p.R / 2);
    EXPECT_DOUBLE_EQ(r.Jpsi, p.M * r.L * r.L / 3);
    // Same (seed, run): the same plant, bit for bit.
    const RobotSpec again = SamplePlant(c, s, 42, i);
    for (const auto& q : params) ASSERT_EQ(again.*(q.member), p.*(q.member));
  }
  // 2000 uniform draws reach the outer 10 % of each side (miss probability 0.95^2000).
  for (std::size_t k = 0; k < params.size(); ++k) {
    EXPECT_LT(lo[k], -0.9 * s.percent[k] + 1e-12) << params[k].name;
    EXPECT_GT(hi[k], 0.9 * s.percent[k] - 1e-12) << params[k].name;
  }
  // Another seed gives other plants; another spread of H leaves M's draw alone.
  EXPECT_NE(SamplePlant(c, s, 43, 0).M, SamplePlant(c, s, 42, 0).M);
  ParameterSpread s2 = s;
  s2.percent[1] = 15;
  EXPECT_EQ(SamplePlant(c, s2, 42, 7).M, SamplePlant(c, s, 42, 7).M);
  EXPECT_NE(SamplePlant(c, s2, 42, 7).H, SamplePlant(c, s, 42, 7).H);
}

TEST(SamplePlant, RefusesSpreadsOutsideZeroToHundred) {
  for (double bad : {-1.0, 100.0, 150.0, std::numeric_limits<double>::quiet_NaN()}) {
    ParameterSpread s;
    s.percent[4] = bad;
    try {
      s.Validate();
      ADD_FAILURE() << bad;
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "spread");
      EXPECT_NE(std::string(e.what()).find("Kt"), std::string::npos) << e.what();
    }
  }
}

// --- noise and delay wrapper ----------------------------------------------------------------

// Records what it is given; u = x(2).
class Recorder final : public Controller {
 public:
  Eigen::Index state_dim() const override { return 5; }
  Eigen::Index input_dim() const override { return 2; }
  std::string name() const override { return "recorder"; }
  bool Compute(const ConstVecRef& x, VecRef u) override {
    seen.push_back(x);
    u.setConstant(x(2));
    return true;
  }
  void Reset() override { ++resets; }
  const Eigen::MatrixXd& gain() const override { return K_; }
  const CareSummary& last_summary() const override { return s_; }
  std::vector<Eigen::VectorXd> seen;
  int resets = 0;

 private:
  Eigen::MatrixXd K_ = Eigen::MatrixXd::Zero(2, 5);
  CareSummary s_;
};

TEST(MeasuredController, DelaysByExactlyKStepsAndHoldsTheFirstMeasurementBefore) {
  for (int k : {0, 1, 3, 10}) {
    Recorder inner;
    MeasurementOptions m;
    m.delay_steps = k;
    MeasuredController c(inner, m, 1);
    Eigen::VectorXd x(5), u(2);
    for (int j = 0; j < 40; ++j) {
      x.setConstant(100.0 + j);  // state j is all 100 + j
      ASSERT_TRUE(c.Compute(x, u));
      ASSERT_EQ(inner.seen.back(), Eigen::VectorXd::Constant(5, 100.0 + std::max(0, j - k)))
          << "k = " << k << ", step " << j;
      ASSERT_EQ(u(0), 100.0 + std::max(0, j - k));
    }
    // Reset forgets the history and resets the inner controller (its warm start).
    c.Reset(1);
    EXPECT_EQ(inner.resets, 1);
    x.setConstant(-5.0);
    ASSERT_TRUE(c.Compute(x, u));
    EXPECT_EQ(inner.seen.back(), x);
  }
}

TEST(MeasuredController, NoiseOnPitchAndRateOnlyWithTheStatedStdAndReproducible) {
  Recorder inner;
  MeasurementOptions m;
  m.pitch_noise_deg = 0.5;
  m.pitch_rate_noise_deg_s = 3.0;
  MeasuredController c(inner, m, 99);
  const Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(5, 1.0, 2.0);
  Eigen::VectorXd u(2);
  const int n = 20000;
  double s2[2] = {0, 0}, s1[2] = {0, 0};
  for (int j = 0; j < n; ++j) {
    ASSERT_TRUE(c.Compute(x, u));
    const Eigen::VectorXd& y = inner.seen.back();
    EXPECT_EQ(y(0), x(0));
    EXPECT_EQ(y(1), x(1));
    EXPECT_EQ(y(4), x(4));
    for (int i = 0; i < 2; ++i) {
      const double e = (y(2 + i) - x(2 + i)) * kRadToDeg;
      s1[i] += e;
      s2[i] += e * e;
    }
  }
  // Sample std within 3 % (its standard error is 0.5 % at n = 20000), mean within 4 sigma/sqrt(n).
  const double sigma[2] = {0.5, 3.0};
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(std::sqrt(s2[i] / n), sigma[i], 0.03 * sigma[i]);
    EXPECT_NEAR(s1[i] / n, 0.0, 4 * sigma[i] / std::sqrt(n));
  }
  // The same seed replays the same noise.
  const std::vector<Eigen::VectorXd> first(inner.seen.begin(), inner.seen.begin() + 50);
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 0)
      c.Reset(99);
    else
      c.Reset();  // the last seed again
    for (int j = 0; j < 50; ++j) {
      ASSERT_TRUE(c.Compute(x, u));
      ASSERT_EQ(inner.seen.back(), first[j]) << "pass " << pass << ", step " << j;
    }
  }
}

TEST(MeasuredController, InTheClosedLoopTheAppliedControlIsTheGainOnTheStateKStepsBack) {
  const TwrModel model(Ev3Spec().Resolve());
  const ControllerDesign d = DesignTwrController(ControllerKind::kLoc, model, TwrWeights{});
  ASSERT_TRUE(d.controller);
  const int k = 4;
  MeasurementOptions m;
  m.delay_steps = k;
  MeasuredController c(*d.controller, m, 0);
  TwrRunOptions o;
  o.pitch_deg = 10;
  o.sim.duration = 1.0;
  const TwrRunResult r = RunTwr(model, c, o);
  ASSERT_EQ(r.sim.status, RunStatus::kCompleted);
  const Trajectory& tr = r.sim.trajectory;
  const Eigen::MatrixXd& K = d.controller->gain();
  for (Eigen::Index j = 0; j + 1 < tr.size(); ++j) {
    const Eigen::VectorXd expect = -K * tr.x.col(std::max<Eigen::Index>(0, j - k));
    ASSERT_LT((tr.u.col(j) - expect).norm(), 1e-12 * (1 + expect.norm())) << j;
  }
}

TEST(MeasuredController, ComputeAllocatesNothing) {
  if (!kAllocationCounterWorks)
    GTEST_SKIP() << "malloc interposition is off under AddressSanitizer";
  ASSERT_TRUE(CounterSeesAnOrdinaryAllocation()) << "the malloc interposition does not work";
  const TwrModel model(Ev3Spec().Resolve());
  const ControllerDesign d = DesignTwrController(ControllerKind::kLoc, model, TwrWeights{});
  ASSERT_TRUE(d.controller);
  MeasurementOptions m;
  m.delay_steps = 7;
  m.pitch_noise_deg = 0.1;
  m.pitch_rate_noise_deg_s = 1;
  MeasuredController c(*d.controller, m, 5);
  Eigen::VectorXd x = Eigen::VectorXd::Constant(5, 0.1), u(2);
  g_allocations = 0;
  g_count_allocations = true;
  bool ok = true;
  for (int j = 0; j < 200; ++j) {
    ok = c.Compute(x, u) && ok;
    if (j == 100) c.Reset(6);
  }
  g_count_allocations = false;
  EXPECT_TRUE(ok);
  EXPECT_EQ(g_allocations.load(), 0) << "heap allocations in 200 updates";
}

// --- the experiment -------------------------------------------------------------------------

MonteCarloOptions Loc(std::size_t runs, double pitch) {
  MonteCarloOptions o;
  o.scenario.controller = ControllerKind::kLoc;
  o.runs = runs;
  o.run.pitch_deg = pitch;
  o.search.enabled = false;
  return o;
}

TEST(MonteCarlo, ZeroSpreadAndNoNoiseReproduceTheNominalRunExactly) {
  for (ControllerKind kind : {ControllerKind::kLoc, ControllerKind::kNfoc}) {
    MonteCarloOptions o = Loc(kind == ControllerKind::kLoc ? 3 : 1, 40);
    o.scenario.controller = kind;
    o.spread = ParameterSpread::Uniform(0);
    o.run.sim.duration = kind == ControllerKind::kLoc ? 10 : 2;
    const MonteCarloResult r = RunMonteCarlo(o);

    CareSummary why;
    auto e = TwrExperiment::Build(o.scenario, &why);
    ASSERT_TRUE(e);
    const TwrRunResult ref = e->Run(o.run);
    for (const MonteCarloRun& p : r.plants) {
      EXPECT_EQ(p.stable, ref.stable);
      EXPECT_EQ(p.verdict, ref.verdict);
      EXPECT_EQ(p.stop_time_s, ref.sim.stop_time);
      EXPECT_EQ(p.peak_pitch_deg, ref.metrics.peak_pitch_deg);
      EXPECT_EQ(p.final_pitch_deg, std::abs(ref.metrics.final_state(2)) * kRadToDeg);
      EXPECT_EQ(p.final_pitch_rate_deg_s, std::abs(ref.metrics.final_state(3)) * kRadToDeg);
    }
    EXPECT_EQ(r.nominal.verdict, ref.verdict);
    EXPECT_EQ(r.successes, ref.stable ? r.runs : 0u);
  }
}

TEST(MonteCarlo, OutputIsByteIdenticalWithOneAndTwoThreads) {
  MonteCarloOptions o = Loc(24, 30);
  o.spread = ParameterSpread::Uniform(15);
  o.measurement.pitch_noise_deg = 0.2;
  o.measurement.pitch_rate_noise_deg_s = 2;
  o.measurement.delay_steps = 2;
  o.run.sim.duration = 3;
  o.search.enabled = true;
  o.search.lo_deg = 30;
  o.search.scan_step_deg = 20;
  o.search.resolution_deg = 1;
  std::string json[2], plants[2], levels[2];
  for (unsigned t : {1u, 2u}) {
    o.parallel.threads = t;
    const MonteCarloResult r = RunMonteCarlo(o);
    json[t - 1] = MonteCarloJson(o, r).dump(2);
    plants[t - 1] = MonteCarloPlantsCsv(r);
    levels[t - 1] = MonteCarloLevelsCsv(r);
  }
  ASSERT_GT(plants[0].size(), 1000u);
  EXPECT_EQ(json[0], json[1]);
  EXPECT_EQ(plants[0], plants[1]);
  EXPECT_EQ(levels[0], levels[1]);
  // The search did run and ended on a failing level.
  EXPECT_NE(levels[0].find(",0\n"), std::string::npos) << levels[0];
}

TEST(MonteCarlo, SearchOnIdenticalPlantsFindsTheNominalRange) {
  // Zero spread: every plant is the nominal robot, so "95 % of the plants" is "the nominal
  // robot", and the answer must be the range search's on the same grid.
  MonteCarloOptions o = Loc(2, 10);
  o.spread = ParameterSpread::Uniform(0);
  o.search.enabled = true;
  const MonteCarloResult r = RunMonteCarlo(o);
  RangeSearchOptions s;
  s.resolution_deg = o.search.resolution_deg;
  s.scan_step_deg = o.search.scan_step_deg;
  const RangeResult ref =
      FindStabilisationLimit(MakeTwrProbe(o.scenario, o.run, WorkerCount(s.parallel)), s);
  ASSERT_TRUE(r.max_pitch_deg && ref.last_stable_deg);
  EXPECT_EQ(*r.max_pitch_deg, *ref.last_stable_deg);
  EXPECT_EQ(*r.first_failing_deg, *ref.first_unstable_deg);
  EXPECT_GT(*r.max_pitch_deg, 50.0);  // LOC's nominal range is ~65 deg at dt = 1 ms
}

TEST(MonteCarlo, WorstCasesListTheFailuresFirstWithTheirParameters) {
  MonteCarloOptions o = Loc(40, 60);  // near LOC's limit: some of 40 plants within 20 % fail
  o.spread = ParameterSpread::Uniform(20);
  o.worst = 3;
  const MonteCarloResult r = RunMonteCarlo(o);
  ASSERT_GT(r.successes, 0u);
  ASSERT_LT(r.successes, r.runs);
  ASSERT_EQ(r.worst.size(), 3u);
  EXPECT_FALSE(r.plants[r.worst[0]].stable);
  EXPECT_EQ(r.plants[r.worst[0]].verdict.rfind("unstable", 0), 0u);
  const Interval ci = WilsonInterval(r.successes, r.runs);
  EXPECT_EQ(r.ci95.lo, ci.lo);
  EXPECT_EQ(r.ci95.hi, ci.hi);
  EXPECT_LE(r.ci95.lo, r.success_rate);
  EXPECT_GE(r.ci95.hi, r.success_rate);
}

TEST(MonteCarlo, DelayMustBeAWholeNumberOfSteps) {
  EXPECT_EQ(DelayInSteps(0.003, 1e-3), 3);
  EXPECT_EQ(DelayInSteps(0.0, 1e-3), 0);
  EXPECT_THROW(DelayInSteps(0.0015, 1e-3), InputError);
  EXPECT_THROW(DelayInSteps(-1e-3, 1e-3), InputError);
}

// --- the command line ---------------------------------------------------------------------

using testing_cli::CliResult;
using testing_cli::ReadAll;

class MonteCarloCli : public ::testing::Test {
 protected:
  void SetUp() override {
    static std::atomic<int> counter{0};
    dir_ = fs::temp_directory_path() /
           ("nfoc_test_mc_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    fs::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  CliResult Run(std::vector<std::string> args) const {
    args.insert(args.begin(), "montecarlo");
    return testing_cli::RunCli(dir_, args);
  }
  fs::path dir_;
};

TEST_F(MonteCarloCli, BadInputIsOneLineNamingTheFlagAndExitTwo) {
  struct Case {
    std::vector<std::string> args;
    std::string flag;
  };
  const std::vector<std::string> base = {"--controller", "loc", "--pitch", "10"};
  const std::vector<Case> cases = {
      {{"--runs", "0"}, "--runs"},
      {{"--runs=-3"}, "--runs"},
      {{"--runs", "abc"}, "--runs"},
      {{"--spread=-1"}, "--spread"},
      {{"--spread", "100"}, "--spread"},
      {{"--spread", "M=5,X=3"}, "--spread"},
      {{"--spread", "M=abc"}, "--spread"},
      {{"--noise", "1"}, "--noise"},
      {{"--noise=-1,2"}, "--noise"},
      {{"--noise", "1,x"}, "--noise"},
      {{"--delay", "0.0015"}, "--delay"},
      {{"--delay=-0.001"}, "--delay"},
      {{"--dt", "0"}, "--dt"},
      {{"--worst=-1"}, "--worst"},
      {{"--scan-step", "0.1", "--resolution", "0.5"}, "--scan-step"},
      {{"--hi=-5"}, "--hi"},
      {{"--seed=-1"}, "--seed"},
      {{"--seed", "1.5"}, "--seed"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = base;
    args.insert(args.end(), c.args.begin(), c.args.end());
    const CliResult r = Run(args);
    std::string shown;
    for (const auto& a : c.args) shown += a + " ";
    EXPECT_EQ(r.code, 2) << shown << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << shown << r.err;
    EXPECT_NE(r.err.find(c.flag), std::string::npos) << shown << r.err;
    EXPECT_TRUE(r.out.empty()) << shown;
  }
  const CliResult bad_kind = Run({"--controller", "pid", "--pitch", "10"});
  EXPECT_EQ(bad_kind.code, 2);
  EXPECT_NE(bad_kind.err.find("--controller: unknown"), std::string::npos) << bad_kind.err;
  const CliResult no_pitch = Run({"--controller", "loc"});
  EXPECT_EQ(no_pitch.code, 2);
  EXPECT_NE(no_pitch.err.find("--pitch"), std::string::npos) << no_pitch.err;
}

TEST_F(MonteCarloCli, JsonHasTheRateItsIntervalAndTheRunsAndOutWritesTheFiles) {
  const fs::path out = dir_ / "mc";
  const CliResult r = Run({"--controller", "loc", "--pitch", "20", "--runs", "12", "--spread",
                           "10,M=20", "--noise", "0.1,1", "--delay", "0.002", "--duration", "3",
                           "--no-search", "--json", "--out", out.string()});
  ASSERT_EQ(r.code, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.at("runs"), 12);
  ASSERT_EQ(j.at("ci95").size(), 2u);
  const double rate = j.at("success_rate");
  EXPECT_LE(j.at("ci95")[0].get<double>(), rate);
  EXPECT_GE(j.at("ci95")[1].get<double>(), rate);
  EXPECT_EQ(j.at("spread_percent").at("M"), 20.0);
  EXPECT_EQ(j.at("spread_percent").at("Kt"), 10.0);
  EXPECT_EQ(j.at("delay_steps"), 2);
  EXPECT_TRUE(j.at("max_pitch_95").is_null());
  EXPECT_EQ(ReadAll(out / "summary.json"), r.out);
  const std::string csv = ReadAll(out / "plants.csv");
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 13) << csv;
  EXPECT_EQ(csv.rfind("index,M,H,R,m,Kt,Kb,Rm,stable,", 0), 0u) << csv;
}

}  // namespace
}  // namespace nfoc
