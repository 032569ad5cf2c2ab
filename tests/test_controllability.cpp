// Controllability tests of Section 4.1: the rank rules, the scale-aware measures, the maps.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "nfoc/analysis/controllability.hpp"
#include "nfoc/error.hpp"
#include "nfoc/io/gnuplot.hpp"
#include "nfoc/model/saturation.hpp"
#include "nfoc/twr/controllability_figures.hpp"
#include "nfoc/twr/controllability_map.hpp"
#include "nfoc/twr/model.hpp"
#include "nfoc/twr/run.hpp"

namespace nfoc {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

TEST(MatlabEps, MatchesMatlabAtPowersOfTwoAndBetween) {
  // eps(1) = 2^-52 and eps(x) is constant on [2^k, 2^(k+1)): values MATLAB prints exactly.
  EXPECT_EQ(MatlabEps(1.0), kEps);
  EXPECT_EQ(MatlabEps(1.999), kEps);
  EXPECT_EQ(MatlabEps(2.0), 2 * kEps);
  EXPECT_EQ(MatlabEps(1000.0), std::ldexp(1.0, 9 - 52));
  EXPECT_EQ(MatlabEps(-0.75), std::ldexp(1.0, -1 - 52));
  EXPECT_EQ(MatlabEps(0.0), std::numeric_limits<double>::denorm_min());
}

TEST(Kalman, ChainOfIntegratorsIsControllable) {
  // x1' = x2, x2' = x3, x3' = u: C is the anti-identity, every singular value exactly 1.
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(3, 3);
  A(0, 1) = A(1, 2) = 1.0;
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(3, 1);
  B(2, 0) = 1.0;
  const ControllabilityResult r = AnalyseControllability(A, B);
  Eigen::MatrixXd expected = Eigen::MatrixXd::Zero(3, 3);
  expected(2, 0) = expected(1, 1) = expected(0, 2) = 1.0;
  EXPECT_EQ(r.kalman, expected);
  EXPECT_EQ(r.rank_matlab, 3);
  EXPECT_EQ(r.rank_rel, 3);
  EXPECT_EQ(r.rank_scaled, 3);
  // Orthogonal C: both ratios are 1 up to the SVD's rounding (a few eps).
  EXPECT_NEAR(r.sigma_ratio, 1.0, 10 * kEps);
  EXPECT_NEAR(r.sigma_ratio_scaled, 1.0, 10 * kEps);
  // Triple eigenvalue 0: [A, B] has full row rank with sigma_min 1 and norm 1.
  EXPECT_NEAR(r.pbh_margin, 1.0, 10 * kEps);
  EXPECT_TRUE(r.full_rank_matlab());
}

TEST(Kalman, DecoupledUnactuatedModeIsNotControllable) {
  // x3' = -2 x3 is touched by neither the input nor the other states.
  Eigen::MatrixXd A(3, 3);
  A << 0, 1, 0,   //
      -3, -1, 0,  //
      0, 0, -2;
  Eigen::MatrixXd B(3, 1);
  B << 0, 1, 0;
  const ControllabilityResult r = AnalyseControllability(A, B);
  EXPECT_EQ(r.rank_matlab, 2);
  EXPECT_EQ(r.rank_rel, 2);
  EXPECT_EQ(r.rank_scaled, 2);  // scaling cannot create a rank that is not there
  // C's third row is exactly zero; the SVD returns rounding-level dust for it.
  EXPECT_LT(r.sigma_ratio, 100 * kEps);
  // At lambda = -2 (computed to rounding) [A + 2I, B] loses rank: its sigma_min is the
  // eigenvalue error, a few eps times ||A||, relative to ||[A, B]|| >= 1.
  EXPECT_LT(r.pbh_margin, 100 * kEps);
  EXPECT_NEAR(r.pbh_eigenvalue.real(), -2.0, 1e-12);
}

TEST(Kalman, TinyCouplingFoolsTheRankButNotTheScaledMeasure) {
  // x1' = c x2, x2' = u with c = 1e-17: controllable for every c != 0 (x1 / c and x2 form a
  // chain of integrators), but C = [[0, c], [1, 0]] has sigma = {1, c}, and c is below MATLAB's
  // tolerance 2 eps(1) = 4.4e-16: rank() says 1.
  const double c = 1e-17;
  Eigen::MatrixXd A(2, 2);
  A << 0, c, 0, 0;
  Eigen::MatrixXd B(2, 1);
  B << 0, 1;
  const ControllabilityResult r = AnalyseControllability(A, B);
  EXPECT_EQ(r.rank_matlab, 1);
  EXPECT_DOUBLE_EQ(r.sigma_ratio, c);
  // Row equilibration turns C into the anti-identity: the pair is merely badly scaled.
  EXPECT_EQ(r.rank_scaled, 2);
  EXPECT_NEAR(r.sigma_ratio_scaled, 1.0, 1e-8);  // Ruiz stops within 1e-9 of balance
  // The PBH margin is a distance in the given units: it is c, and says a perturbation of that
  // size would make the pair uncontrollable. It is not scale-free, by design.
  EXPECT_NEAR(r.pbh_margin, c, 1e-3 * c);
}

TEST(Kalman, RelativeToleranceDecidesTheRank) {
  // sigma = {1, 1e-6}: full under MATLAB's rule and under 1e-7, deficient under 1e-5.
  Eigen::MatrixXd A(2, 2);
  A << 0, 1e-6, 0, 0;
  Eigen::MatrixXd B(2, 1);
  B << 0, 1;
  ControllabilityOptions o;
  o.relative_tolerance = 1e-7;
  EXPECT_EQ(AnalyseControllability(A, B, o).rank_rel, 2);
  o.relative_tolerance = 1e-5;
  const ControllabilityResult r = AnalyseControllability(A, B, o);
  EXPECT_EQ(r.rank_rel, 1);
  EXPECT_EQ(r.rank_matlab, 2);
}

TEST(Kalman, BadInputIsAnInputError) {
  const Eigen::MatrixXd A = Eigen::MatrixXd::Zero(2, 3);
  EXPECT_THROW(AnalyseControllability(A, Eigen::MatrixXd::Zero(2, 1)), InputError);
  EXPECT_THROW(AnalyseControllability(Eigen::MatrixXd::Zero(2, 2), Eigen::MatrixXd::Zero(3, 1)),
               InputError);
  Eigen::MatrixXd An = Eigen::MatrixXd::Zero(2, 2);
  An(0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(AnalyseControllability(An, Eigen::MatrixXd::Ones(2, 1)), InputError);
  ControllabilityOptions o;
  o.relative_tolerance = 0.0;
  EXPECT_THROW(AnalyseControllability(Eigen::MatrixXd::Zero(2, 2), Eigen::MatrixXd::Ones(2, 1), o),
               InputError);
}

TEST(Kalman, EquilibratedRowsAndColumnsPeakAtOne) {
  // The documented property of measure (i), checked on the badly scaled TWR matrix.
  const TwrModel model(Ev3Spec().Resolve());
  Eigen::MatrixXd A(5, 5), B(5, 2);
  model.Factorise(Eigen::VectorXd::Zero(5), A, B);
  const ControllabilityResult r = AnalyseControllability(A, B);
  const Eigen::MatrixXd E = r.row_scale.asDiagonal() * r.kalman * r.col_scale.asDiagonal();
  for (Eigen::Index i = 0; i < E.rows(); ++i)
    EXPECT_NEAR(E.row(i).cwiseAbs().maxCoeff(), 1.0, 1e-8) << "row " << i;
  for (Eigen::Index j = 0; j < E.cols(); ++j)
    EXPECT_NEAR(E.col(j).cwiseAbs().maxCoeff(), 1.0, 1e-8) << "col " << j;
}

TEST(Twr, UprightIsControllableButBadlyScaled) {
  const TwrModel model(Ev3Spec().Resolve());
  Eigen::MatrixXd A(5, 5), B(5, 2);
  model.Factorise(Eigen::VectorXd::Zero(5), A, B);
  const ControllabilityResult r = AnalyseControllability(A, B);
  EXPECT_EQ(r.rank_matlab, 5);
  EXPECT_EQ(r.rank_scaled, 5);
  // Reading-notes item 12: C spans ~12 decades. Measured 5.1e-13; the bounds only say "far
  // below 1e-10, far above MATLAB's ~2e-15", what the point of the scaled measure rests on.
  EXPECT_LT(r.sigma_ratio, 1e-11);
  EXPECT_GT(r.sigma_ratio, 1e-14);
  // Equilibration gains several decades (measured 4.5e-8): the rest is the Krylov basis itself.
  EXPECT_GT(r.sigma_ratio_scaled, 1e3 * r.sigma_ratio);
  EXPECT_GT(r.pbh_margin, 1e-6);
}

TEST(Twr, AugmentedRankDropsWhereX6SwampsTheCoupling) {
  // Eq. (17): for |x6| > lambda column 6 of A_c is B d lambda / |x6|, so the MATLAB rank falls
  // once lambda / |x6| is below ~eps relative: near 8.5e15 at 8.3 V (the paper's 8.4e15, 8.6e15
  // marks of Figures 16-17). A diagonal change of x6's unit maps one x6 onto another, so the
  // equilibrated measure does not move.
  const TwrModel model(Ev3Spec().Resolve());
  const SaturationAugmentedPlant aug(model, kEv3MotorVolts, Eigen::Vector2d(1, 1));
  Eigen::MatrixXd A(6, 6), B(6, 1);
  auto at = [&](double x6) {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(6);
    x(5) = x6;
    aug.Factorise(x, A, B);
    return AnalyseControllability(A, B);
  };
  const ControllabilityResult below = at(8.0e15), above = at(9.0e15);
  EXPECT_EQ(below.rank_matlab, 6);
  EXPECT_EQ(above.rank_matlab, 5);
  EXPECT_EQ(above.rank_scaled, 6);
  // Equal to Ruiz's convergence (1e-9) and the SVD's rounding on a ~1e-8 ratio: 1 % is ample.
  EXPECT_NEAR(above.sigma_ratio_scaled, below.sigma_ratio_scaled, 1e-2 * below.sigma_ratio_scaled);
}

ControllabilityMapSpec SmallSpec(unsigned threads) {
  ControllabilityMapSpec spec;
  spec.x3_deg = GridAxis::Linear(-90, 90, 13);
  spec.x4_deg_s = GridAxis::Linear(-60000, 60000, 11);  // wide enough to reach deficient cells
  spec.parallel.threads = threads;
  return spec;
}

PlantFactory TwrFactory() {
  return [] { return std::make_unique<TwrModel>(Ev3Spec().Resolve()); };
}

TEST(Map, SameWithOneAndTwoThreads) {
  const ControllabilityMap one = ComputeControllabilityMap(TwrFactory(), SmallSpec(1));
  const ControllabilityMap two = ComputeControllabilityMap(TwrFactory(), SmallSpec(2));
  ASSERT_EQ(one.points.size(), 13u * 11u);
  // The map is not trivially uniform, else "equal" would prove nothing.
  int deficient = 0;
  for (const auto& p : one.points) deficient += p.rank_matlab < 5 ? 1 : 0;
  EXPECT_GT(deficient, 0);
  EXPECT_LT(deficient, static_cast<int>(one.points.size()));
  // Bit-identical: each point is one deterministic computation, whichever thread runs it.
  EXPECT_EQ(ControllabilityMapCsv(one), ControllabilityMapCsv(two));
}

TEST(Map, GridPointsAreWhereIndexSaysTheyAre) {
  ControllabilityMapSpec spec = SmallSpec(2);
  spec.x6 = GridAxis::LogSymmetric(1.0, 1e20, 5);
  const PlantFactory make = [] {
    static const TwrModel model(Ev3Spec().Resolve());
    return std::make_unique<SaturationAugmentedPlant>(model, 8.3, Eigen::Vector2d(1, 1));
  };
  const ControllabilityMap map = ComputeControllabilityMap(make, spec);
  ASSERT_EQ(map.x6.size(), 10u);
  EXPECT_EQ(map.x6.front(), -1e20);
  EXPECT_EQ(map.x6[5], 1.0);
  const ControllabilityPoint& p = map.points[map.index(12, 0, 9)];
  EXPECT_EQ(p.x3_deg, 90.0);
  EXPECT_EQ(p.x4_deg_s, -60000.0);
  EXPECT_EQ(p.x6, 1e20);
  // A 6-state plant without an x6 axis is refused, not silently mapped at x6 = 0.
  spec.x6.reset();
  EXPECT_THROW(ComputeControllabilityMap(make, spec), InputError);
}

TEST(Map, CsvHasTheStatedColumns) {
  ControllabilityMapSpec spec = SmallSpec(2);
  const ControllabilityMap map = ComputeControllabilityMap(TwrFactory(), spec);
  std::istringstream csv(ControllabilityMapCsv(map));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "x3_deg,x4_deg_s,rank_matlab,rank_rel,sigma_ratio_scaled,pbh_margin");
  std::size_t rows = 0;
  while (std::getline(csv, line)) {
    ++rows;
    EXPECT_EQ(std::count(line.begin(), line.end(), ','), 5) << line;
  }
  EXPECT_EQ(rows, map.points.size());
  // The first row is the first grid point, x3 slowest.
  std::istringstream again(ControllabilityMapCsv(map));
  std::getline(again, line);
  std::getline(again, line);
  EXPECT_EQ(line.substr(0, 11), "-90,-60000,");
}

TEST(Trajectory, PointsFollowTheSamplesAndSkipNonFinite) {
  const TwrModel model(Ev3Spec().Resolve());
  Eigen::MatrixXd x = Eigen::MatrixXd::Zero(5, 3);
  x(2, 0) = 30 * kDegToRad;
  x(3, 1) = 100 * kDegToRad;
  x(2, 2) = std::numeric_limits<double>::quiet_NaN();
  const Eigen::VectorXd t = Eigen::Vector3d(0.0, 0.001, 0.002);
  const TrajectoryControllability tr = ControllabilityAlongTrajectory(model, t, x);
  ASSERT_EQ(tr.points.size(), 2u);
  EXPECT_EQ(tr.skipped, 1u);
  EXPECT_NEAR(tr.points[0].x3_deg, 30.0, 1e-12);
  EXPECT_NEAR(tr.points[1].x4_deg_s, 100.0, 1e-12);
  EXPECT_EQ(tr.points[0].rank_matlab, 5);
  EXPECT_THROW(ControllabilityAlongTrajectory(model, t, Eigen::MatrixXd::Zero(6, 3)), InputError);
}

TEST(GridAxis, ParsesAndRefusesNamingTheFlag) {
  const GridAxis a = ParseGridAxis("-90:90:181", "--x3-range", GridAxis::Spacing::kLinear);
  const std::vector<double> v = a.Values();
  ASSERT_EQ(v.size(), 181u);
  EXPECT_EQ(v[90], 0.0);  // symmetric ranges hit 0 exactly
  EXPECT_EQ(v.back(), 90.0);
  for (const char* bad :
       {"1:2", "1:2:1", "2:1:5", "1:1:5", "nan:1:3", "1:2:3.5", "a:b:c", "1:2:3:4", "1e400:1:3"}) {
    try {
      ParseGridAxis(bad, "--x3-range", GridAxis::Spacing::kLinear);
      ADD_FAILURE() << bad << " accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "--x3-range") << bad;
    }
  }
  EXPECT_THROW(ParseGridAxis("0:1e20:5", "--x6-range", GridAxis::Spacing::kLogSymmetric),
               InputError);
  const std::vector<double> s =
      ParseGridAxis("1e3:1e6:4", "--x6-range", GridAxis::Spacing::kLogSymmetric).Values();
  ASSERT_EQ(s.size(), 8u);
  EXPECT_EQ(s[0], -1e6);
  EXPECT_EQ(s[3], -1e3);
  EXPECT_EQ(s[4], 1e3);
  EXPECT_NEAR(s[5], 1e4, 1e-9);
}

TEST(Figure, CrossSectionFindsTheX6EdgesAndWritesItsFiles) {
  // Figure 16 in miniature: x4 = 0, the 8.3 V augmented model; the edges lie between 1e15 and
  // 1e17 on both sides (the paper's 8.4e15, 8.6e15), and a rank drop makes some points deficient.
  const auto dir = std::filesystem::temp_directory_path() / "nfoc_test_ctrb_figure";
  std::filesystem::create_directories(dir);
  ControllabilityFigureSpec spec;
  spec.saturation_V = kEv3MotorVolts;
  spec.map.x3_deg = GridAxis::Linear(-90, 90, 5);
  spec.map.x4_deg_s = GridAxis::Fixed(0);
  spec.map.x6 = GridAxis::LogSymmetric(1.0, 1e20, 21);
  spec.output_base = (dir / "sec").string();
  spec.plot = false;
  const ControllabilityFigureResult r = MakeControllabilityFigure(spec);
  EXPECT_TRUE(std::filesystem::exists(r.map_csv));
  EXPECT_TRUE(r.figures.empty());
  EXPECT_EQ(r.matlab.points, 5u * 42u);
  EXPECT_GT(r.matlab.full_fraction(), 0.3);
  EXPECT_LT(r.matlab.full_fraction(), 1.0);
  for (const X6Edge& e : r.x6_edges) {
    ASSERT_TRUE(e.nearest_deficient && e.last_full);
    EXPECT_GE(std::abs(*e.last_full), 1e15);
    EXPECT_LE(std::abs(*e.nearest_deficient), 1e17);
  }
  EXPECT_LT(*r.x6_edges[0].nearest_deficient, 0.0);
  EXPECT_GT(*r.x6_edges[1].nearest_deficient, 0.0);
}

TEST(Gnuplot, MissingProgramIsAResultNotACrash) {
  const auto dir = std::filesystem::temp_directory_path() / "nfoc_test_gnuplot";
  std::filesystem::create_directories(dir);
  GnuplotOptions o;
  o.program = "nfoc-no-such-gnuplot";
  const GnuplotResult r = RenderGnuplot("plot x", (dir / "missing").string(), o);
  EXPECT_EQ(r.status, GnuplotStatus::kNotFound);
  EXPECT_NE(r.message.find("nfoc-no-such-gnuplot"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(dir / "missing.gp"));  // the script is kept for a re-run
}

TEST(Gnuplot, ScriptErrorIsReportedAndAGoodScriptMakesBothFigures) {
  if (std::system("gnuplot --version >/dev/null 2>&1") != 0) GTEST_SKIP() << "no gnuplot";
  const auto dir = std::filesystem::temp_directory_path() / "nfoc_test_gnuplot";
  std::filesystem::create_directories(dir);
  const GnuplotResult bad = RenderGnuplot("plot no_such_function(x)", (dir / "bad").string());
  EXPECT_EQ(bad.status, GnuplotStatus::kFailed);
  EXPECT_FALSE(bad.message.empty());
  EXPECT_EQ(bad.message.find('\n'), std::string::npos);
  const GnuplotResult good = RenderGnuplot("plot sin(x) title 'it''s'", (dir / "good").string());
  ASSERT_TRUE(good.ok()) << good.message;
  ASSERT_EQ(good.outputs.size(), 2u);
  EXPECT_GT(std::filesystem::file_size(dir / "good.png"), 0u);
  EXPECT_GT(std::filesystem::file_size(dir / "good.svg"), 0u);
  EXPECT_EQ(GnuplotQuote("it's"), "'it''s'");
}

}  // namespace
}  // namespace nfoc
