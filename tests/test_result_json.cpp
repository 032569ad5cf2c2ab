// The library's JSON and text for each result the CLI prints (io/care_json.hpp, twr/gains.hpp,
// twr/bound.hpp, twr/controllability_figures.hpp), called directly: the fields a script reads are
// there, a failure never prints numbers it did not compute, and the text says what the JSON does.
#include <unistd.h>
#include <cmath>
#include <complex>
#include <filesystem>
#include <limits>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "nfoc/io/care_json.hpp"
#include "nfoc/io/json.hpp"
#include "nfoc/io/matrix_format.hpp"
#include "nfoc/riccati/care.hpp"
#include "nfoc/twr/bound.hpp"
#include "nfoc/twr/controllability_figures.hpp"
#include "nfoc/twr/gains.hpp"
#include "nfoc/twr/parameters.hpp"

namespace nfoc {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

TEST(ResultJson, NumberOrNullKeepsOnlyFiniteNumbers) {
  EXPECT_EQ(NumberOrNull(1.5), json(1.5));
  EXPECT_TRUE(NumberOrNull(std::nullopt).is_null());
  EXPECT_TRUE(NumberOrNull(kNaN).is_null());
  EXPECT_TRUE(NumberOrNull(HUGE_VAL).is_null());
  EXPECT_TRUE(NumberOrNull(-HUGE_VAL).is_null());
}

TEST(ResultJson, MatrixJsonIsRowsOfTheExactEntries) {
  Eigen::MatrixXd M(2, 3);
  M << 1.0, -2.5, 1.0 / 3.0, 4e-300, 5e300, 0.0;
  const json j = MatrixJson(M);
  ASSERT_EQ(j.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    ASSERT_EQ(j[i].size(), 3u);
    for (int c = 0; c < 3; ++c) EXPECT_EQ(j[i][c].get<double>(), M(i, c));  // no rounding
  }
  // Through text and back too: what a script reads is the double the library held.
  const json back = json::parse(j.dump());
  EXPECT_EQ(back[0][2].get<double>(), 1.0 / 3.0);
  EXPECT_EQ(MatrixJson(Eigen::MatrixXd(0, 3)), json::array());
  EXPECT_EQ(VectorJson(Eigen::Vector2d(1.0, -1.0)), json::parse("[1.0, -1.0]"));
}

// A solve that succeeds: the summary's fields, and P, K as the workspace holds them.
TEST(CareJson, SuccessHasResidualEigenvaluesAndExactPK) {
  Eigen::MatrixXd A(2, 2), B(2, 1), Q = Eigen::MatrixXd::Identity(2, 2), R(1, 1);
  A << 0, 1, 0, 0;
  B << 0, 1;
  R << 1;
  CareWorkspace ws(2, 1);
  const CareSummary s = SolveCare(A, B, Q, R, {}, ws);
  ASSERT_TRUE(s.IsUsable()) << s.BriefReport();
  const json j = CareSolutionJson(s, ws.P, ws.K);
  EXPECT_EQ(j.at("status"), "success");
  EXPECT_EQ(j.at("method"), ToString(s.origin));
  EXPECT_EQ(j.at("message"), s.message);
  EXPECT_EQ(j.at("residual").get<double>(), s.relative_residual);
  EXPECT_LT(j.at("residual").get<double>(), 1e-12);  // a 2 x 2 well-conditioned problem
  EXPECT_EQ(j.at("rcond").get<double>(), s.rcond);
  const json& eig = j.at("closed_loop_eigenvalues");
  ASSERT_EQ(eig.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    ASSERT_EQ(eig[i].size(), 2u);
    EXPECT_EQ(eig[i][0].get<double>(), s.closed_loop_eigenvalues(i).real());
    EXPECT_EQ(eig[i][1].get<double>(), s.closed_loop_eigenvalues(i).imag());
    EXPECT_LT(eig[i][0].get<double>(), 0.0);  // stabilising
  }
  // The double integrator's P = [[sqrt 3, 1], [1, sqrt 3]], K = [1, sqrt 3]: 1e-12 is far above
  // double's rounding on a problem of condition ~ 10 and far below any wrong answer.
  const json& P = j.at("P");
  EXPECT_NEAR(P[0][0].get<double>(), std::sqrt(3.0), 1e-12);
  EXPECT_NEAR(P[0][1].get<double>(), 1.0, 1e-12);
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 2; ++c) EXPECT_EQ(P[r][c].get<double>(), ws.P(r, c));
  EXPECT_EQ(j.at("K")[0][1].get<double>(), ws.K(0, 1));
  EXPECT_NEAR(j.at("K")[0][1].get<double>(), std::sqrt(3.0), 1e-12);

  const std::string text = CareSolutionReport(s, ws.P, ws.K);
  EXPECT_EQ(text, "P =\n" + FormatMatrixExact(ws.P) + "K =\n" + FormatMatrixExact(ws.K) +
                      s.BriefReport() + "\n");
}

// A failed solve prints neither P, K nor eigenvalues: the workspace and the summary's vector may
// hold whatever the failed solve left there.
TEST(CareJson, FailedSolveHasNullEigenvaluesPAndK) {
  Eigen::MatrixXd A = Eigen::MatrixXd::Identity(2, 2), B(2, 1), Q = A, R(1, 1);
  B << 1, 0;  // the second unstable mode is not reachable
  R << 1;
  for (const CareMethod method : {CareMethod::kHamiltonianSchur, CareMethod::kSlicotSb02od}) {
    CareOptions options;
    options.method = method;
    CareWorkspace ws(2, 1);
    const CareSummary s = SolveCare(A, B, Q, R, options, ws);
    ASSERT_FALSE(s.IsUsable()) << ToString(method);
    const json j = CareSolutionJson(s, ws.P, ws.K);
    EXPECT_EQ(j.at("status"), ToString(s.status)) << ToString(method);
    EXPECT_NE(j.at("status"), "success");
    EXPECT_TRUE(j.at("closed_loop_eigenvalues").is_null()) << j.dump();
    EXPECT_TRUE(j.at("P").is_null());
    EXPECT_TRUE(j.at("K").is_null());
    EXPECT_FALSE(j.at("message").get<std::string>().empty());
    EXPECT_EQ(CareSolutionReport(s, ws.P, ws.K), "");
  }
}

// The rule on hand-made summaries: denormal garbage in a failed summary's eigenvalues, a rejected
// (inaccurate) P's finite ones, and a success whose eigenvalues were not computed (NaN).
TEST(CareJson, EigenvaluesOnlyForASuccessThatComputedThem) {
  CareSummary s;
  s.closed_loop_eigenvalues = Eigen::VectorXcd::Constant(2, std::complex<double>(4e-320, 1e-310));
  s.status = CareStatus::kNotSolved;
  EXPECT_TRUE(CareSummaryJson(s).at("closed_loop_eigenvalues").is_null());
  EXPECT_TRUE(CareSummaryJson(s).at("residual").is_null());  // -1: not computed
  EXPECT_TRUE(CareSummaryJson(s).at("rcond").is_null());
  s.status = CareStatus::kInaccurate;
  s.closed_loop_eigenvalues = Eigen::VectorXcd::Constant(2, std::complex<double>(-1.0, 0.0));
  s.relative_residual = 1e-3;
  EXPECT_TRUE(CareSummaryJson(s).at("closed_loop_eigenvalues").is_null());
  EXPECT_EQ(CareSummaryJson(s).at("residual").get<double>(), 1e-3);
  s.status = CareStatus::kSuccess;
  s.closed_loop_eigenvalues(1) = std::complex<double>(kNaN, 0.0);
  EXPECT_EQ(CareSummaryJson(s).at("closed_loop_eigenvalues"), json::array());
  s.relative_residual = kNaN;
  EXPECT_TRUE(CareSummaryJson(s).at("residual").is_null());
}

TEST(GainJson, LocAndNfocGainsWithTheirDesignFields) {
  const RobotParameters params = Ev3Spec().Resolve();
  TwrGainOptions loc;
  loc.controller = ControllerKind::kLoc;
  const TwrGainResult rl = ComputeTwrGain(params, {}, loc);
  ASSERT_TRUE(rl.ok()) << rl.care.BriefReport();
  ASSERT_EQ(rl.K.rows(), 2);
  ASSERT_EQ(rl.K.cols(), 5);
  const json jl = TwrGainJson(loc, rl);
  EXPECT_EQ(jl.at("controller"), "loc");
  EXPECT_FALSE(jl.contains("sdc"));  // LOC has no SDC factorisation
  EXPECT_FALSE(jl.contains("q_schedule"));
  EXPECT_EQ(jl.at("K"), MatrixJson(rl.K));
  EXPECT_EQ(jl.at("state").size(), 5u);
  EXPECT_EQ(jl.at("care").at("status"), "success");
  EXPECT_NE(TwrGainReport(loc, rl).find("on the linearised model"), std::string::npos);

  TwrGainOptions nfoc;
  nfoc.pitch_deg = 30.0;
  const TwrGainResult rn = ComputeTwrGain(params, {}, nfoc);
  ASSERT_TRUE(rn.ok()) << rn.care.BriefReport();
  const json jn = TwrGainJson(nfoc, rn);
  EXPECT_EQ(jn.at("controller"), "nfoc");
  EXPECT_EQ(jn.at("sdc"), "paper");
  EXPECT_EQ(jn.at("q_schedule"), "none");
  EXPECT_EQ(jn.at("pitch_deg").get<double>(), 30.0);
  // Frozen at 30 deg, A(x) differs from the upright one, so must the gain (by far more than
  // rounding: the pitch's gravity term alone changes by 1 - sin(x3)/x3 ~ 5 %).
  EXPECT_GT((rn.K - rl.K).norm(), 1e-3 * rl.K.norm());
  const std::string text = TwrGainReport(nfoc, rn);
  EXPECT_EQ(text.rfind("K (nfoc frozen at x3 = 30 deg, x4 = 0 deg/s)", 0), 0u) << text;
  EXPECT_NE(text.find(FormatMatrix(rn.K, 3)), std::string::npos);
}

TEST(GainJson, UnstabilisableRobotHasTheCareAloneWithNullEigenvalues) {
  RobotSpec dead = Ev3Spec();
  dead.Kt = 0.0;  // no torque: nothing is actuated
  for (const ControllerKind kind : {ControllerKind::kLoc, ControllerKind::kNfoc}) {
    TwrGainOptions o;
    o.controller = kind;
    const TwrGainResult r = ComputeTwrGain(dead.Resolve(), {}, o);
    ASSERT_FALSE(r.ok()) << ToString(kind);
    EXPECT_EQ(r.K.size(), 0);
    const json j = TwrGainJson(o, r);
    EXPECT_EQ(j.size(), 1u) << j.dump();
    EXPECT_NE(j.at("care").at("status"), "success");
    EXPECT_TRUE(j.at("care").at("closed_loop_eigenvalues").is_null());
    EXPECT_EQ(TwrGainReport(o, r), "");
  }
}

TEST(GainJson, OptionsNameTheFirstBadField) {
  std::string why;
  TwrGainOptions o;
  o.pitch_deg = kNaN;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why.rfind("pitch_deg: ", 0), 0u) << why;
  o = {};
  o.controller = ControllerKind::kLoc;
  o.sdc.alpha = 0.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "sdc: applies to the NFOC controller only");
  o.sdc = {};
  o.q_schedule.balance_gain = 2.0;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why, "q_schedule: applies to the NFOC controller only");
  EXPECT_THROW(o.Validate(), InputError);
  o.controller = ControllerKind::kNfoc;
  EXPECT_TRUE(o.IsValid(&why));
}

// The bound's JSON on hand-made results: the branches a real search reaches only sometimes
// (a solver failure, a missing minimum time), with nothing written when there is no bound.
TEST(BoundJson, FailedSearchSaysWhereAndWritesNoFiles) {
  TwrBoundOptions o;
  o.saturation_V = 8.3;
  TwrBoundResult r;
  r.search.status = RecoveryBoundStatus::kSolverFailed;
  r.search.failed_at = 12.5;
  r.search.failure_reason = "Maximum_Iterations_Exceeded";
  r.search.probes.push_back({0.0, RecoveryStatus::kRecoverable, "Solve_Succeeded", 0.0, 7});
  const TwrBoundFiles files{"out", ""};
  const json j = TwrBoundJson(r, o, &files);
  EXPECT_EQ(j.at("status"), ToString(RecoveryBoundStatus::kSolverFailed));
  EXPECT_TRUE(j.at("bound_deg").is_null());
  EXPECT_EQ(j.at("failed_at_deg").get<double>(), 12.5);
  EXPECT_EQ(j.at("failure_reason"), "Maximum_Iterations_Exceeded");
  EXPECT_EQ(j.at("saturation_V").get<double>(), 8.3);
  EXPECT_EQ(j.at("probes").size(), 1u);
  EXPECT_EQ(j.at("probes")[0].at("iterations"), 7);
  EXPECT_FALSE(j.contains("minimum_time"));
  EXPECT_FALSE(j.contains("history"));
  EXPECT_FALSE(j.contains("csv"));  // no bound, no history written
  const std::string text = TwrBoundReport(r, o, &files);
  EXPECT_NE(text.find(std::string("no bound: ") + ToString(RecoveryBoundStatus::kSolverFailed) +
                      " at 12.5000 deg: Maximum_Iterations_Exceeded"),
            std::string::npos)
      << text;
  EXPECT_EQ(text.find("wrote"), std::string::npos);
  EXPECT_NE(text.find("1 NLP solves"), std::string::npos);
}

TEST(BoundJson, BracketedBoundWithFiles) {
  TwrBoundOptions o;  // unlimited voltage
  TwrBoundResult r;
  r.search.status = RecoveryBoundStatus::kBracketed;
  r.bound_deg = 20.0;
  r.first_unrecoverable_deg = 20.01;
  r.certificate.certified = true;
  const TwrBoundFiles files{"dir", "gnuplot not found"};
  const json j = TwrBoundJson(r, o, &files);
  EXPECT_EQ(j.at("status"), "bracketed");
  EXPECT_TRUE(j.at("saturation_V").is_null());
  EXPECT_EQ(j.at("bound_deg").get<double>(), 20.0);
  EXPECT_EQ(j.at("first_unrecoverable_deg").get<double>(), 20.01);
  EXPECT_EQ(j.at("model"), "nonlinear (Eq. 3)");
  EXPECT_TRUE(j.at("box").at("lqr_certified").get<bool>());
  EXPECT_EQ(j.at("csv"), (fs::path("dir") / "bound.csv").string());
  EXPECT_EQ(j.at("figure_problem"), "gnuplot not found");
  EXPECT_FALSE(TwrBoundJson(r, o).contains("csv"));
  const std::string text = TwrBoundReport(r, o, &files);
  EXPECT_NE(text.find("bound: 20.0000 deg (first unrecoverable 20.0100 deg)"), std::string::npos);
  EXPECT_NE(text.find("wrote dir/bound.csv; no figure: gnuplot not found"), std::string::npos);
}

class CtrbJson : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("nfoc_result_json_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  ControllabilityFigureSpec Spec() const {
    ControllabilityFigureSpec spec;
    spec.map.x3_deg = GridAxis::Linear(-90.0, 90.0, 7);
    spec.map.x4_deg_s = GridAxis::Linear(-1000.0, 1000.0, 5);
    spec.map.parallel.threads = 1;
    spec.plot = false;
    spec.output_base = (dir_ / "ctrb").string();
    return spec;
  }
  fs::path dir_;
};

TEST_F(CtrbJson, RankFieldsAreTheResultsCounts) {
  const ControllabilityFigureSpec spec = Spec();
  const ControllabilityFigureResult r = MakeControllabilityFigure(spec);
  const json j = ControllabilityFigureJson(spec, r);
  EXPECT_EQ(j.at("states"), 5);
  EXPECT_EQ(j.at("grid").at("points"), 35u);
  EXPECT_EQ(j.at("grid").at("x6"), 0u);
  EXPECT_EQ(j.at("figure_rule"), "matlab");
  EXPECT_EQ(j.at("sdc"), "paper");
  EXPECT_TRUE(j.at("saturation_V").is_null());
  for (const auto& [key, stats] :
       {std::pair<const char*, const ControllabilityRuleStats*>{"matlab", &r.matlab},
        {"relative", &r.relative},
        {"scaled_matlab", &r.scaled}}) {
    const json& k = j.at(key);
    EXPECT_EQ(k.at("deficient_points"), stats->deficient) << key;
    // A box only around points that exist.
    EXPECT_EQ(k.contains("x3_deg"), stats->deficient > 0) << key;
    EXPECT_FALSE(k.contains("x6")) << key;
    if (stats->deficient > 0) {
      EXPECT_EQ(k.at("x3_deg")[0].get<double>(), stats->lo[0]);
    }
  }
  EXPECT_EQ(j.at("sigma_ratio_scaled").at("min").get<double>(), r.scaled_min);
  EXPECT_GT(r.scaled_min, 0.0);  // the 5-state model is controllable on this grid
  EXPECT_FALSE(j.contains("x6_matlab_edges"));
  EXPECT_FALSE(j.contains("trajectory"));
  ASSERT_EQ(j.at("files").size(), 1u);
  EXPECT_EQ(j.at("files")[0], r.map_csv);
  EXPECT_TRUE(fs::exists(r.map_csv));

  const std::string text = ControllabilityFigureReport(spec, r);
  EXPECT_EQ(text.rfind("controllability of " + r.model_name + ": 7 x 5 x 1 grid\n", 0), 0u) << text;
  EXPECT_NE(text.find("  MATLAB rule: " + std::to_string(r.matlab.deficient) + " of 35 points"),
            std::string::npos);
  EXPECT_NE(text.find("  wrote " + r.map_csv + "\n"), std::string::npos);
}

TEST_F(CtrbJson, SaturatedMapHasX6EdgesAndTheRun) {
  ControllabilityFigureSpec spec = Spec();
  spec.saturation_V = 8.3;
  spec.map.x3_deg = GridAxis::Linear(-90.0, 90.0, 3);
  spec.map.x4_deg_s = GridAxis::Linear(-1000.0, 1000.0, 3);
  spec.map.x6 = GridAxis::LogSymmetric(1.0, 1e20, 5);
  spec.run = ControllabilityRunSpec{ControllerKind::kNfoc, 20.0, 1e-4, 0.2};
  const ControllabilityFigureResult r = MakeControllabilityFigure(spec);
  ASSERT_FALSE(r.design_error) << *r.design_error;
  const json j = ControllabilityFigureJson(spec, r);
  EXPECT_EQ(j.at("states"), 6);
  EXPECT_EQ(j.at("saturation_V").get<double>(), 8.3);
  EXPECT_EQ(j.at("grid").at("x6"), 10u);  // 5 magnitudes and their negatives
  // x6 = 1e20 drowns the other columns: MATLAB's rule finds the rank deficient there.
  ASSERT_GT(r.matlab.deficient, 0u);
  EXPECT_EQ(j.at("matlab").at("x6").size(), 2u);
  const json& edges = j.at("x6_matlab_edges");
  for (const char* side : {"negative", "positive"}) {
    EXPECT_TRUE(edges.at(side).contains("nearest_deficient")) << side;
    EXPECT_TRUE(edges.at(side).contains("last_full_before_it")) << side;
  }
  const json& t = j.at("trajectory");
  EXPECT_EQ(t.at("pitch_deg").get<double>(), 20.0);
  EXPECT_EQ(t.at("controller"), "nfoc");
  EXPECT_EQ(t.at("dt").get<double>(), 1e-4);
  EXPECT_EQ(t.at("samples"), r.trajectory->points.size());
  EXPECT_EQ(t.at("deficient_samples"), r.trajectory_deficient);
  ASSERT_EQ(j.at("files").size(), 2u);
  EXPECT_EQ(j.at("files")[1], r.trajectory_csv);
  const std::string text = ControllabilityFigureReport(spec, r);
  EXPECT_NE(text.find("  x6 < 0: "), std::string::npos) << text;
  EXPECT_NE(text.find("  run from 20 deg (nfoc, dt = 0.0001 s): "), std::string::npos) << text;
}

}  // namespace
}  // namespace nfoc
