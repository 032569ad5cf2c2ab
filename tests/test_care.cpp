// Tests of the CARE solver A'P + PA - P B R^-1 B' P + Q = 0 (include/nfoc/riccati/care.hpp).
//
// Tolerances are stated where they are used. The scale they refer to is eps = 2.2e-16 (double
// precision) times the condition of the problem: a backward-stable method (both of ours are)
// gives a forward error of roughly eps * cond(CARE), and a relative residual of a small multiple
// of eps whatever the conditioning.
//
// EIGEN_RUNTIME_NO_MALLOC must come before any Eigen include: it arms
// Eigen::internal::set_is_malloc_allowed for the no-allocation test at the end.
#define EIGEN_RUNTIME_NO_MALLOC
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "nfoc/control/lqr.hpp"
#include "nfoc/error.hpp"
#include "nfoc/riccati/care.hpp"
#include "nfoc/riccati/care_general.hpp"
#include "nfoc/riccati/care_multiprecision.hpp"
#include "nfoc/twr/model.hpp"
#include "nfoc/twr/parameters.hpp"

#include "alloc_counter.hpp"

namespace nfoc {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr double kEps = std::numeric_limits<double>::epsilon();
constexpr double kDeg = std::numbers::pi / 180.0;

struct Problem {
  MatrixXd A, B, Q, R;
  std::optional<MatrixXd> X;  // the exact stabilising solution, when known
};

struct Solved {
  CareSummary summary;
  MatrixXd P, K;
};

Solved Solve(const Problem& p, CareMethod method, CareOptions options = {}) {
  options.method = method;
  CareWorkspace ws(p.A.rows(), p.B.cols());
  Solved s;
  s.summary = SolveCare(p.A, p.B, p.Q, p.R, options, ws);
  s.P = ws.P;
  s.K = ws.K;
  return s;
}

double RelErr(const MatrixXd& X, const MatrixXd& Xref) {
  return (X - Xref).norm() / Xref.norm();
}

double SpectralAbscissa(const MatrixXd& M) {
  Eigen::EigenSolver<MatrixXd> es(M, false);
  return es.eigenvalues().real().maxCoeff();
}

// Checks a claimed stabilising solution independently of the solver's own bookkeeping.
void ExpectStabilisingSolution(const Problem& p, const Solved& s, double residual_tol,
                               const std::string& where) {
  ASSERT_EQ(s.summary.status, CareStatus::kSuccess) << where << ": " << s.summary.BriefReport();
  // Symmetric to rounding: both backends symmetrise P explicitly.
  EXPECT_LE((s.P - s.P.transpose()).norm(), 4 * kEps * s.P.norm()) << where;
  EXPECT_LE(CareRelativeResidual(p.A, p.B, p.Q, p.R, s.P), residual_tol) << where;
  EXPECT_LE(s.summary.relative_residual, residual_tol) << where;
  // K is R^-1 B' P.
  const MatrixXd K = p.R.llt().solve(p.B.transpose() * s.P);
  EXPECT_LE((s.K - K).norm(), 1e-12 * std::max(1.0, K.norm())) << where;
  EXPECT_LT(SpectralAbscissa(p.A - p.B * s.K), 0.0) << where << ": A - BK not Hurwitz";
}

class CareMethodTest : public ::testing::TestWithParam<CareMethod> {};

INSTANTIATE_TEST_SUITE_P(BothMethods, CareMethodTest,
                         ::testing::Values(CareMethod::kHamiltonianSchur,
                                           CareMethod::kSlicotSb02od),
                         [](const auto& info) {
                           return info.param == CareMethod::kHamiltonianSchur ? "Schur" : "Slicot";
                         });

// --- 1. Hand-solvable cases ---------------------------------------------------------------------
// These are perfectly conditioned (entries and Hamiltonian eigenvalues of order one), so a
// backward-stable solver must reproduce the closed form to a few tens of ulps: 1e-14 relative
// is 45 eps, which leaves room for the O(n) constants of the Schur and LU steps.
constexpr double kHandTol = 1e-14;
// The relative residual of a rounded solution is a few eps whatever the problem; 1e-14 = 45 eps.
constexpr double kHandResidualTol = 1e-14;

TEST_P(CareMethodTest, DoubleIntegrator) {
  Problem p;
  p.A = (MatrixXd(2, 2) << 0, 1, 0, 0).finished();
  p.B = (MatrixXd(2, 1) << 0, 1).finished();
  p.Q = MatrixXd::Identity(2, 2);
  p.R = MatrixXd::Identity(1, 1);
  const double s3 = std::sqrt(3.0);
  const MatrixXd P = (MatrixXd(2, 2) << s3, 1, 1, s3).finished();
  const MatrixXd K = (MatrixXd(1, 2) << 1, s3).finished();
  const Solved s = Solve(p, GetParam());
  ExpectStabilisingSolution(p, s, kHandResidualTol, "double integrator");
  EXPECT_LE(RelErr(s.P, P), kHandTol) << s.P;
  EXPECT_LE(RelErr(s.K, K), kHandTol) << s.K;
  // Closed-loop poles of s^2 + sqrt3 s + 1: -sqrt3/2 +- i/2.
  ASSERT_EQ(s.summary.closed_loop_eigenvalues.size(), 2);
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(s.summary.closed_loop_eigenvalues(i).real(), -s3 / 2, 1e-14);
    EXPECT_NEAR(std::abs(s.summary.closed_loop_eigenvalues(i).imag()), 0.5, 1e-14);
  }
}

// P = (a + sqrt(a^2 + b^2 q / r)) r / b^2, written as q / (sqrt(...) - a) when a < 0 so that the
// reference itself does not cancel.
double ScalarCare(double a, double b, double q, double r) {
  const double s = std::sqrt(a * a + b * b * q / r);
  return a >= 0 ? (a + s) * r / (b * b) : q / (s - a);
}

TEST_P(CareMethodTest, ScalarCases) {
  struct Case {
    double a, b, q, r;
  };
  const Case cases[] = {
      {1, 1, 1, 1},       {-1, 1, 1, 1}, {2, 0.5, 3, 0.1},
      {-3, 2, 0.5, 7},    {0, 1, 1, 1},  {5, 1, 0, 1},  // q = 0, unstable a: P = 2 a r / b^2
      {-4, 1, 0, 1},       // q = 0, stable a: P = 0 is the stabilising solution
      {-100, 1, 1e-4, 1},  // strongly stable: P small, the a < 0 form matters
  };
  for (const Case& c : cases) {
    Problem p;
    p.A = MatrixXd::Constant(1, 1, c.a);
    p.B = MatrixXd::Constant(1, 1, c.b);
    p.Q = MatrixXd::Constant(1, 1, c.q);
    p.R = MatrixXd::Constant(1, 1, c.r);
    const std::string where = "a=" + std::to_string(c.a) + " b=" + std::to_string(c.b) +
                              " q=" + std::to_string(c.q) + " r=" + std::to_string(c.r);
    const Solved s = Solve(p, GetParam());
    ExpectStabilisingSolution(p, s, kHandResidualTol, where);
    const double P = ScalarCare(c.a, c.b, c.q, c.r);
    if (P == 0.0) {
      // Absolute: relative error is meaningless for a zero reference. The scale is |a| r / b^2.
      EXPECT_LE(std::abs(s.P(0, 0)), 10 * kEps * std::abs(c.a) * c.r / (c.b * c.b)) << where;
    } else {
      EXPECT_LE(std::abs(s.P(0, 0) - P), kHandTol * P) << where << ": got " << s.P(0, 0);
    }
  }
}

TEST_P(CareMethodTest, DiagonalDecoupled) {
  // Three independent scalar problems in one; the coupling zeros must stay (near) zero.
  const VectorXd a = (VectorXd(3) << 1.5, -2, 0.25).finished();
  const VectorXd b = (VectorXd(3) << 1, 3, 0.5).finished();
  const VectorXd q = (VectorXd(3) << 2, 1, 4).finished();
  const VectorXd r = (VectorXd(3) << 1, 0.5, 2).finished();
  Problem p;
  p.A = a.asDiagonal();
  p.B = b.asDiagonal();
  p.Q = q.asDiagonal();
  p.R = r.asDiagonal();
  MatrixXd P = MatrixXd::Zero(3, 3);
  for (int i = 0; i < 3; ++i) P(i, i) = ScalarCare(a(i), b(i), q(i), r(i));
  const Solved s = Solve(p, GetParam());
  ExpectStabilisingSolution(p, s, kHandResidualTol, "diagonal");
  EXPECT_LE(RelErr(s.P, P), kHandTol) << s.P;
}

// --- 2. The robot's model over the state grid ---------------------------------------------------
TEST_P(CareMethodTest, RobotGridResidual) {
  const TwrModel model(Ev3Spec().Resolve());
  Problem p;
  p.A.resize(5, 5);
  p.B.resize(5, 2);
  p.Q = (VectorXd(5) << 20, 1, 1, 1, 5).finished().asDiagonal();
  p.R = 10 * MatrixXd::Identity(2, 2);
  CareOptions options;
  options.method = GetParam();
  CareWorkspace ws(5, 2);
  constexpr int kN = 30;
  double worst = 0.0, worst_x3 = 0.0, worst_x4 = 0.0;
  for (int i = 0; i < kN; ++i) {
    for (int j = 0; j < kN; ++j) {
      const double x3 = (-89.0 + 178.0 * i / (kN - 1)) * kDeg;
      const double x4 = (-10000.0 + 20000.0 * j / (kN - 1)) * kDeg;
      const VectorXd x = (VectorXd(5) << 0, 0, x3, x4, 0).finished();
      model.Factorise(x, p.A, p.B);
      const CareSummary summary = SolveCare(p.A, p.B, p.Q, p.R, options, ws);
      Solved s{summary, ws.P, ws.K};
      const std::string where =
          "x3=" + std::to_string(x3 / kDeg) + " deg, x4=" + std::to_string(x4 / kDeg) + " deg/s";
      ExpectStabilisingSolution(p, s, 1e-11, where);
      // Q > 0 makes the stabilising P positive definite.
      Eigen::SelfAdjointEigenSolver<MatrixXd> es(s.P);
      EXPECT_GT(es.eigenvalues().minCoeff(), 0.0) << where;
      const double res = CareRelativeResidual(p.A, p.B, p.Q, p.R, s.P);
      if (res > worst) {
        worst = res;
        worst_x3 = x3 / kDeg;
        worst_x4 = x4 / kDeg;
      }
    }
  }
  std::printf("[ measured ] %s: worst relative residual %.3e at x3 = %.2f deg, x4 = %.1f deg/s\n",
              ToString(GetParam()), worst, worst_x3, worst_x4);
}

// --- 3. CAREX benchmark examples (Abels & Benner, SLICOT working note 1999-14) -----------------
// Data as defined in the collection (example numbers as there), built here from the definitions.
// Where the collection gives the solution in closed form it is X.

// 2.1 (Arnold/Laub 1984, Ex. 1): (A, B) becomes unstabilisable as eps -> 0; X11 ~ 2/eps^2.
Problem Carex21(double eps) {
  Problem p;
  p.A = (MatrixXd(2, 2) << 1, 0, 0, -2).finished();
  p.B = (MatrixXd(2, 1) << eps, 0).finished();
  p.Q = MatrixXd::Ones(2, 2);  // C = [1 1]
  p.R = MatrixXd::Identity(1, 1);
  const double h = std::hypot(1.0, eps);
  const double x11 = (1 + h) / (eps * eps), x12 = 1 / (2 + h);
  const double x22 = (1 - eps * x12) * (1 + eps * x12) / 4;
  p.X = (MatrixXd(2, 2) << x11, x12, x12, x22).finished();
  return p;
}

// 2.3 (Kenney/Laub/Wette 1989, Ex. 2): the CARE is ill conditioned as eps -> infinity.
Problem Carex23(double eps) {
  Problem p;
  p.A = (MatrixXd(2, 2) << 0, eps, 0, 0).finished();
  p.B = (MatrixXd(2, 1) << 0, 1).finished();
  p.Q = MatrixXd::Identity(2, 2);
  p.R = MatrixXd::Identity(1, 1);
  const double s = std::sqrt(1 + 2 * eps);
  p.X = (MatrixXd(2, 2) << s / eps, 1, 1, s).finished();
  return p;
}

// 2.4 (Bai/Qian 1994): two Hamiltonian eigenvalues +-sqrt(2) eps approach the imaginary axis
// (at the origin) as eps -> 0. A is symmetric and commutes with Q = eps^2 I, G = I, so X is
// diagonal in A's eigenbasis (1, +-1)/sqrt2 with entries lambda + sqrt(lambda^2 + eps^2).
Problem Carex24(double eps) {
  Problem p;
  p.A = (MatrixXd(2, 2) << 1 + eps, 1, 1, 1 + eps).finished();
  p.B = MatrixXd::Identity(2, 2);
  p.Q = eps * eps * MatrixXd::Identity(2, 2);
  p.R = MatrixXd::Identity(2, 2);
  const double l1 = 2 + eps;
  const double x1 = l1 + std::hypot(l1, eps), x2 = (1 + std::sqrt(2.0)) * eps;
  p.X = (MatrixXd(2, 2) << x1 + x2, x1 - x2, x1 - x2, x1 + x2).finished() / 2;
  return p;
}

// 2.5 (Laub 1992, an H-infinity problem): Hamiltonian eigenvalues +-eps +-i, on the imaginary
// axis for eps = 0 (the collection's default). X = [2 1; 1 1] for every eps; Q is indefinite.
Problem Carex25(double eps) {
  Problem p;
  p.A = (MatrixXd(2, 2) << 3 - eps, 1, 4, 2 - eps).finished();
  p.B = (MatrixXd(2, 1) << 1, 1).finished();
  p.Q = (MatrixXd(2, 2) << 4 * eps - 11, 2 * eps - 5, 2 * eps - 5, 2 * eps - 2).finished();
  p.R = MatrixXd::Identity(1, 1);
  p.X = (MatrixXd(2, 2) << 2, 1, 1, 1).finished();
  return p;
}

// 2.6 (Petkov et al. 1987): an increasingly badly scaled Hamiltonian as eps -> infinity:
// Q's eigenvalues are 1/eps, 1, eps. V = I - (2/3) 11' is a symmetric orthogonal matrix,
// A = V diag(1, 2, 3) eps V, G = I / eps (B = I, R = eps I), Q = V diag(1/eps, 1, eps) V.
// The closed form is for the exact data; forming V A0 V rounds it, an error both solvers share.
Problem Carex26(double eps) {
  const MatrixXd V = MatrixXd::Identity(3, 3) - (2.0 / 3.0) * MatrixXd::Ones(3, 3);
  Problem p;
  p.A = V * (VectorXd(3) << eps, 2 * eps, 3 * eps).finished().asDiagonal() * V;
  p.B = MatrixXd::Identity(3, 3);
  p.R = eps * MatrixXd::Identity(3, 3);
  p.Q = V * (VectorXd(3) << 1 / eps, 1, eps).finished().asDiagonal() * V;
  const double e2 = eps * eps;
  const VectorXd x = (VectorXd(3) << e2 + std::sqrt(e2 * e2 + 1),
                      2 * e2 + std::sqrt(4 * e2 * e2 + eps), 3 * e2 + eps * std::sqrt(9 * e2 + 1))
                         .finished();
  p.X = V * x.asDiagonal() * V;
  return p;
}

// 2.8 (Arnold/Laub 1984, Ex. 2): poor separation of the closed-loop spectrum as eps -> 0 (two
// lightly damped +-i pairs). No closed form.
Problem Carex28(double eps) {
  Problem p;
  p.A = MatrixXd::Zero(4, 4);
  p.A.topLeftCorner(2, 2) << -eps, 1, -1, -eps;
  p.A.bottomRightCorner(2, 2) << eps, 1, -1, eps;
  p.B = MatrixXd::Ones(4, 1);
  p.Q = MatrixXd::Ones(4, 4);  // C = [1 1 1 1]
  p.R = MatrixXd::Identity(1, 1);
  return p;
}

// 4.1 (Laub 1979, Ex. 6): a chain of n integrators observed at the far end; the solution's
// entries span many orders of magnitude and the CARE is ill conditioned. No closed form.
Problem Carex41(int n) {
  Problem p;
  p.A = MatrixXd::Zero(n, n);
  for (int i = 0; i + 1 < n; ++i) p.A(i, i + 1) = 1;
  p.B = MatrixXd::Zero(n, 1);
  p.B(n - 1, 0) = 1;
  p.Q = MatrixXd::Zero(n, n);
  p.Q(0, 0) = 1;
  p.R = MatrixXd::Identity(1, 1);
  return p;
}

struct CarexCase {
  const char* name;
  Problem problem;
  // Forward-error bound for our solver against the closed form, when there is one: eps times a
  // condition estimate for that example (stated per case below).
  double error_bound;
  // How much larger than SB02OD's our forward error may be; see kVsSlicotFactor.
  double vs_slicot_error_factor;
  CareOptions options = {};
};

// "As accurate as SB02OD": both methods are backward stable, so their errors obey the same
// eps * cond bounds and differ by their O(n) constants; we allow a factor 10 over SLICOT. Both
// values at rounding level (below 1e-14 relative residual, 1e-13 relative error: tens of eps)
// are noise whose ratio means nothing, hence the floors.
constexpr double kVsSlicotFactor = 10.0;
constexpr double kResidualFloor = 1e-14;
constexpr double kErrorFloor = 1e-13;

TEST(CareCarex, SchurIsAsAccurateAsSlicot) {
  CareOptions near_axis;
  near_axis.imaginary_axis_tolerance = 1e-15;  // see Carex28NearTheAxisIsRefusedByDefault
  const std::vector<CarexCase> cases = {
      // X11 = 2e12 and SB02OD's answer fails its residual check (1.8e-6); ours needs the
      // solution-based rescaling. Well conditioned relative to X: eps-level error expected.
      {"2.1 eps=1e-6", Carex21(1e-6), 1e-13, kVsSlicotFactor},
      // Ill conditioned: cond ~ eps = 1e7, so errors up to ~1e-9 are within the bound.
      {"2.3 eps=1e7", Carex23(1e7), 1e-8, kVsSlicotFactor},
      // Stable/unstable eigenvalues +-1.4e-6 apart: the invariant subspace has condition
      // ||H|| / 2.8e-6 ~ 2e6, so the Schur step alone gives 1e-11. The spectral gap (4e-7 of
      // ||H||) triggers Newton steps on a double-double residual, which bring it to eps.
      {"2.4 eps=1e-6", Carex24(1e-6), 1e-14, kVsSlicotFactor},
      // Eigenvalues -1e-6 +- i: the same 1/eps ~ 1e6 sensitivity.
      {"2.5 eps=1e-6", Carex25(1e-6), 1e-9, kVsSlicotFactor},
      // Scales 1e-7 .. 1e7 in the data, X ~ 1e14. Needs the solution-based rescaling: without it
      // the residual is 2e-2.
      {"2.6 eps=1e7", Carex26(1e7), 1e-13, kVsSlicotFactor},
      {"2.8 eps=1e-6", Carex28(1e-6), 0, kVsSlicotFactor, near_axis},
      {"4.1 n=21", Carex41(21), 0, kVsSlicotFactor},
  };
  for (const CarexCase& c : cases) {
    const Problem& p = c.problem;
    CareOptions raw = c.options;
    raw.max_adaptive_refinement_steps = 0;
    const Solved ours = Solve(p, CareMethod::kHamiltonianSchur, c.options);
    const Solved ours_raw = Solve(p, CareMethod::kHamiltonianSchur, raw);
    const Solved slicot = Solve(p, CareMethod::kSlicotSb02od, raw);
    auto res = [&](const Solved& s) {
      return s.summary.IsUsable() ? CareRelativeResidual(p.A, p.B, p.Q, p.R, s.P) : NAN;
    };
    auto err = [&](const Solved& s) {
      return s.summary.IsUsable() && p.X ? RelErr(s.P, *p.X) : NAN;
    };
    std::printf(
        "[ measured ] CAREX %-13s residual / error: schur %.2e / %.2e (raw %.2e / %.2e, %d NK), "
        "sb02od %.2e / %.2e (%s)\n",
        c.name, res(ours), err(ours), res(ours_raw), err(ours_raw),
        ours.summary.refinement_steps_done, res(slicot), err(slicot),
        ToString(slicot.summary.status));
    ASSERT_EQ(ours.summary.status, CareStatus::kSuccess) << c.name << ours.summary.BriefReport();
    EXPECT_LT(SpectralAbscissa(p.A - p.B * ours.K), 0.0) << c.name;
    if (slicot.summary.IsUsable()) {
      EXPECT_LE(res(ours), std::max(kVsSlicotFactor * res(slicot), kResidualFloor)) << c.name;
      if (p.X) {
        EXPECT_LE(err(ours), std::max(c.vs_slicot_error_factor * err(slicot), kErrorFloor))
            << c.name;
      }
    }
    if (p.X) {
      EXPECT_LE(err(ours), c.error_bound) << c.name;
    }
  }
}

// 2.8's Hamiltonian has eigenvalues with |Re| = 5e-13 (both solvers agree on the closed-loop
// abscissa -5e-13): below the default imaginary_axis_tolerance (1e-13 ||H||_F = 6e-13), so by
// default the Schur method refuses and says why; the comparison above loosens the tolerance.
TEST(CareCarex, Carex28NearTheAxisIsRefusedByDefault) {
  const Solved s = Solve(Carex28(1e-6), CareMethod::kHamiltonianSchur);
  EXPECT_EQ(s.summary.status, CareStatus::kImaginaryAxisEigenvalues) << s.summary.BriefReport();
  EXPECT_NE(s.summary.message.find("imaginary axis"), std::string::npos) << s.summary.message;
}

// 2.5 at the collection's default eps = 0: the Hamiltonian's eigenvalues +-i are exactly on the
// axis (each a double eigenvalue, a Jordan block), so there is no stabilising solution. Rounding
// splits a Jordan block by ~sqrt(eps) ||H|| = 1e-8 ||H||, far above the default tolerance
// (1e-13 ||H||): by default neither method can tell, and any "success" has a stability margin
// at that rounding level. With a tolerance at the sqrt(eps) level both methods refuse.
TEST_P(CareMethodTest, Carex25OnTheAxis) {
  const Problem p = Carex25(0.0);
  const Solved s = Solve(p, GetParam());
  std::printf("[ measured ] CAREX 2.5 eps=0 (%s): %s\n", ToString(GetParam()),
              s.summary.BriefReport().c_str());
  if (s.summary.IsUsable()) {
    EXPECT_GT(s.summary.spectral_abscissa, -1e-7) << "a margin above rounding would be wrong";
  }
  CareOptions strict;
  strict.imaginary_axis_tolerance = 1e-7;
  const Solved t = Solve(p, GetParam(), strict);
  EXPECT_EQ(t.summary.status, CareStatus::kImaginaryAxisEigenvalues) << t.summary.BriefReport();
  EXPECT_NE(t.summary.message.find("imaginary axis"), std::string::npos) << t.summary.message;
}

// --- 4. Each failure cause ------------------------------------------------------------------
Problem DoubleIntegrator() {
  Problem p;
  p.A = (MatrixXd(2, 2) << 0, 1, 0, 0).finished();
  p.B = (MatrixXd(2, 1) << 0, 1).finished();
  p.Q = MatrixXd::Identity(2, 2);
  p.R = MatrixXd::Identity(1, 1);
  return p;
}

void ExpectFailure(const Problem& p, CareMethod method, CareStatus status, const std::string& word,
                   CareOptions options = {}) {
  const Solved s = Solve(p, method, options);
  EXPECT_EQ(s.summary.status, status) << s.summary.BriefReport();
  EXPECT_FALSE(s.summary.IsUsable());
  EXPECT_NE(s.summary.message.find(word), std::string::npos)
      << "message should name '" << word << "': " << s.summary.message;
}

TEST_P(CareMethodTest, NonFiniteInput) {
  Problem p = DoubleIntegrator();
  p.A(1, 0) = std::numeric_limits<double>::quiet_NaN();
  ExpectFailure(p, GetParam(), CareStatus::kNonFiniteInput, "NaN");
  p = DoubleIntegrator();
  p.Q(0, 0) = std::numeric_limits<double>::infinity();
  ExpectFailure(p, GetParam(), CareStatus::kNonFiniteInput, "Inf");
}

TEST_P(CareMethodTest, OverflowingGIsNonFiniteInput) {
  // Found by fuzz/fuzz_config (weights R = [5e-324, 1]): finite A, B, Q, R whose G = B R^-1 B'
  // overflows. The Hamiltonian's balancing (dgebal) then met NaN and LAPACK's XERBLA ended the
  // whole process; now it is a status.
  Problem p = DoubleIntegrator();
  p.R(0, 0) = 1e-320;  // subnormal: its Cholesky factor 1e-160 is positive, its inverse is Inf
  ExpectFailure(p, GetParam(), CareStatus::kNonFiniteInput, "overflows");
  p = DoubleIntegrator();
  p.B(1, 0) = 1e200;  // R^-1 B' is finite, B R^-1 B' is not
  ExpectFailure(p, GetParam(), CareStatus::kNonFiniteInput, "overflows");
}

// R is part of the problem's statement: one the solve cannot invert is bad input (InputError
// naming "R"), not a numerical outcome.
void ExpectRRefused(const Problem& p, CareMethod method, const std::string& word) {
  try {
    const Solved s = Solve(p, method);
    ADD_FAILURE() << "R accepted: " << s.summary.BriefReport();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "R") << e.what();
    EXPECT_NE(std::string(e.what()).find(word), std::string::npos)
        << "message should say '" << word << "': " << e.what();
  }
}

Problem TwoInputDoubleIntegrator(const MatrixXd& R) {
  Problem p = DoubleIntegrator();
  p.B = MatrixXd::Identity(2, 2);
  p.R = R;
  return p;
}

TEST_P(CareMethodTest, RNotPositiveDefiniteIsRefused) {
  ExpectRRefused(TwoInputDoubleIntegrator((MatrixXd(2, 2) << 1, 0, 0, -1).finished()), GetParam(),
                 "positive definite");
  // Positive on the diagonal, not symmetric.
  ExpectRRefused(TwoInputDoubleIntegrator((MatrixXd(2, 2) << 1, 0.5, 0, 1).finished()), GetParam(),
                 "not symmetric");
  // Exactly singular and positive semidefinite: Cholesky meets a zero pivot.
  ExpectRRefused(TwoInputDoubleIntegrator((MatrixXd(2, 2) << 1, 1, 1, 1).finished()), GetParam(),
                 "positive definite");
}

TEST_P(CareMethodTest, RSingularToWorkingPrecisionIsRefused) {
  // Singular, but Cholesky passes by one rounding (last pivot 4.4e-16 > 0); a solve from this
  // factor has a residual of order one.
  ExpectRRefused(TwoInputDoubleIntegrator((MatrixXd(2, 2) << 2, 2, 2, 2).finished()), GetParam(),
                 "singular to working precision");
  // Positive definite in exact arithmetic, eigenvalues 2^-52 and 2 - 2^-52: rcond 1.1e-16 is
  // below 2 eps = 4.4e-16, so R^-1 has no correct digit.
  const double c = 1.0 - std::ldexp(1.0, -52);
  ExpectRRefused(TwoInputDoubleIntegrator((MatrixXd(2, 2) << 1, c, c, 1).finished()), GetParam(),
                 "singular to working precision");
  // Refused whatever A, B and Q are: a NaN elsewhere (otherwise the status kNonFiniteInput) does
  // not turn the refusal into a status.
  Problem p = TwoInputDoubleIntegrator((MatrixXd(2, 2) << 2, 2, 2, 2).finished());
  p.A(0, 0) = std::numeric_limits<double>::quiet_NaN();
  ExpectRRefused(p, GetParam(), "singular to working precision");
}

TEST_P(CareMethodTest, IllConditionedButInvertibleRIsNotRefused) {
  // The other side of the threshold. rcond 5e-9 (eigenvalues 1e-8 and 2): solved, to the
  // default tolerance 1e-8 (measured residuals 1e-9 by both methods).
  double c = 1.0 - 1e-8;
  Problem p = TwoInputDoubleIntegrator((MatrixXd(2, 2) << 1, c, c, 1).finished());
  const Solved s = Solve(p, GetParam());
  EXPECT_EQ(s.summary.status, CareStatus::kSuccess) << s.summary.BriefReport();
  // rcond 5e-13 leaves R^-1 three or four correct digits: not bad input, but the residual comes
  // out near kappa(R) eps (measured 1e-7), so the status may say kInaccurate. Either way it is a
  // status, not a refusal.
  c = 1.0 - 1e-12;
  p = TwoInputDoubleIntegrator((MatrixXd(2, 2) << 1, c, c, 1).finished());
  const Solved near = Solve(p, GetParam());
  EXPECT_TRUE(near.summary.status == CareStatus::kSuccess ||
              near.summary.status == CareStatus::kInaccurate)
      << near.summary.BriefReport();
}

TEST_P(CareMethodTest, BadlyScaledDiagonalRIsNotRefused) {
  // A diagonal R with entries 17 decades apart has rcond 1e-17, but it is only a change of input
  // units (B -> B R^-1/2): the check is on R scaled to a unit diagonal, whose rcond is 1.
  const Problem p = TwoInputDoubleIntegrator((MatrixXd(2, 2) << 1, 0, 0, 1e-17).finished());
  const Solved s = Solve(p, GetParam());
  if (GetParam() == CareMethod::kHamiltonianSchur) {
    // Scaling the inputs leaves the problem perfectly conditioned, so the hand-solvable cases'
    // bound (45 eps) applies.
    ExpectStabilisingSolution(p, s, kHandResidualTol, "diag(1, 1e-17)");
  } else {
    // SB02OD works on the pencil with R itself, unscaled, and may fail here; that is a status.
    std::printf("[ measured ] R = diag(1, 1e-17) (%s): %s\n", ToString(GetParam()),
                s.summary.BriefReport().c_str());
    EXPECT_NE(s.summary.status, CareStatus::kNotSolved);
  }
}

TEST(CareR, EveryEntryPointRefusesASingularR) {
  const MatrixXd R = (MatrixXd(2, 2) << 2, 2, 2, 2).finished();
  const Problem p = TwoInputDoubleIntegrator(R);
  auto expect_r = [](auto&& solve, const char* where) {
    try {
      solve();
      ADD_FAILURE() << where << ": R accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "R") << where << ": " << e.what();
    }
  };
  expect_r([&] { RequireInvertibleR(R); }, "RequireInvertibleR");
  expect_r([&] { Lqr(p.A, p.B, p.Q, p.R); }, "Lqr");
  const MatrixXd S = 0.1 * MatrixXd::Ones(2, 2), none(0, 0);
  expect_r([&] { SolveGeneralCare(p.A, p.B, p.Q, p.R, none, none); }, "SolveGeneralCare");
  expect_r([&] { SolveGeneralCare(p.A, p.B, p.Q, p.R, S, MatrixXd::Identity(2, 2)); },
           "SolveGeneralCare with S and E");
  // What the check accepts, the solver solves: the same R with the coupling broken.
  EXPECT_NO_THROW(RequireInvertibleR((MatrixXd(2, 2) << 2, 1, 1, 2).finished()));
  EXPECT_NO_THROW(RequireInvertibleR((MatrixXd(2, 2) << 1, 0, 0, 1e-17).finished()));
}

TEST_P(CareMethodTest, QNotSymmetric) {
  Problem p = DoubleIntegrator();
  p.Q(0, 1) = 0.1;
  ExpectFailure(p, GetParam(), CareStatus::kQNotSymmetric, "Q is not symmetric");
}

TEST_P(CareMethodTest, NotStabilisableZeroB) {
  Problem p = DoubleIntegrator();
  p.A = (MatrixXd(2, 2) << 1, 0, 0, -1).finished();  // the mode at +1 cannot be reached
  p.B.setZero();
  ExpectFailure(p, GetParam(), CareStatus::kNotStabilisable, "not stabilisable");
}

TEST_P(CareMethodTest, NotStabilisableRobotWithoutMotorTorque) {
  // Kt = 0: the motors produce no torque, B(x) = 0, and the upright pendulum is unstable.
  RobotSpec spec = Ev3Spec();
  spec.Kt = 0;
  const TwrModel model(spec.Resolve());
  Problem p;
  p.A.resize(5, 5);
  p.B.resize(5, 2);
  model.Factorise(VectorXd::Zero(5), p.A, p.B);
  ASSERT_EQ(p.B.norm(), 0.0);
  p.Q = (VectorXd(5) << 20, 1, 1, 1, 5).finished().asDiagonal();
  p.R = 10 * MatrixXd::Identity(2, 2);
  ExpectFailure(p, GetParam(), CareStatus::kNotStabilisable, "not stabilisable");
}

TEST_P(CareMethodTest, ImaginaryAxisEigenvalues) {
  // An undamped oscillator: stabilisable, but Q = 0 leaves its +-i modes undetectable, so the
  // Hamiltonian keeps them on the imaginary axis and no stabilising solution exists.
  Problem p;
  p.A = (MatrixXd(2, 2) << 0, 1, -1, 0).finished();
  p.B = (MatrixXd(2, 1) << 0, 1).finished();
  p.Q = MatrixXd::Zero(2, 2);
  p.R = MatrixXd::Identity(1, 1);
  ASSERT_TRUE(IsStabilisable(p.A, p.B));
  if (GetParam() == CareMethod::kHamiltonianSchur) {
    ExpectFailure(p, GetParam(), CareStatus::kImaginaryAxisEigenvalues, "imaginary axis");
  } else {
    // SB02OD reports this through its own info codes; we only require a refusal that is not
    // mistaken for an unstabilisable plant.
    const Solved s = Solve(p, GetParam());
    std::printf("[ measured ] oscillator, Q = 0 (%s): %s\n", ToString(GetParam()),
                s.summary.BriefReport().c_str());
    EXPECT_FALSE(s.summary.IsUsable());
    EXPECT_NE(s.summary.status, CareStatus::kNotStabilisable);
  }
}

TEST_P(CareMethodTest, InaccurateWhenResidualToleranceIsBelowRounding) {
  // CAREX 2.3 at eps = 1e7 cannot be solved to a relative residual of 1e-20 in double precision
  // (one rounding of P is 1e-16): the solver must report that instead of claiming success.
  CareOptions options;
  options.residual_tolerance = 1e-20;
  ExpectFailure(Carex23(1e7), GetParam(), CareStatus::kInaccurate, "relative residual", options);
}

// A failed solve reports no closed loop: not a fresh vector's uninitialised memory, not the last
// solve's eigenvalues (the reusing overload keeps the summary), not a subspace the backend found
// before it gave up. Each failure follows a success on the same workspace and summary.
TEST_P(CareMethodTest, FailedSolveReportsNoClosedLoop) {
  Problem unstabilisable = DoubleIntegrator();
  unstabilisable.A = (MatrixXd(2, 2) << 1, 0, 0, -1).finished();
  unstabilisable.B = (MatrixXd(2, 1) << 0, 1).finished();  // the mode at +1 is not reached
  Problem oscillator;  // Hamiltonian eigenvalues on the imaginary axis (see above)
  oscillator.A = (MatrixXd(2, 2) << 0, 1, -1, 0).finished();
  oscillator.B = (MatrixXd(2, 1) << 0, 1).finished();
  oscillator.Q = MatrixXd::Zero(2, 2);
  oscillator.R = MatrixXd::Identity(1, 1);
  Problem non_finite = DoubleIntegrator();
  non_finite.A(0, 0) = std::numeric_limits<double>::quiet_NaN();
  const Problem good = DoubleIntegrator();
  CareOptions options;
  options.method = GetParam();
  for (const auto& [name, bad] :
       {std::pair{"unstabilisable", unstabilisable}, std::pair{"imaginary axis", oscillator},
        std::pair{"non-finite", non_finite}}) {
    CareWorkspace ws(2, 1);
    CareSummary summary;
    SolveCare(good.A, good.B, good.Q, good.R, options, ws, summary);
    ASSERT_TRUE(summary.IsUsable()) << summary.BriefReport();
    ASSERT_TRUE(summary.closed_loop_eigenvalues.allFinite());
    SolveCare(bad.A, bad.B, bad.Q, bad.R, options, ws, summary);
    EXPECT_FALSE(summary.IsUsable()) << name;
    ASSERT_EQ(summary.closed_loop_eigenvalues.size(), 2) << name;
    for (Eigen::Index i = 0; i < 2; ++i)
      EXPECT_TRUE(std::isnan(summary.closed_loop_eigenvalues(i).real()) &&
                  std::isnan(summary.closed_loop_eigenvalues(i).imag()))
          << name << ": eigenvalue " << i << " = " << summary.closed_loop_eigenvalues(i);
    EXPECT_TRUE(std::isnan(summary.spectral_abscissa)) << name << ": " << summary.spectral_abscissa;
  }
}

// --- Options and sizes ------------------------------------------------------------------------
TEST(CareOptionsTest, DefaultsAreValidAndBadValuesNameTheirField) {
  std::string why;
  EXPECT_TRUE(CareOptions{}.IsValid(&why)) << why;
  EXPECT_TRUE(CareOptions{}.IsValid(nullptr));
  struct Bad {
    const char* field;
    CareOptions options;
  };
  std::vector<Bad> bad;
  auto add = [&](const char* field, auto mutate) {
    CareOptions o;
    mutate(o);
    bad.push_back({field, o});
  };
  add("refinement_steps", [](CareOptions& o) { o.refinement_steps = -1; });
  add("refinement_steps", [](CareOptions& o) { o.refinement_steps = 21; });
  add("imaginary_axis_tolerance", [](CareOptions& o) { o.imaginary_axis_tolerance = -1e-3; });
  add("imaginary_axis_tolerance", [](CareOptions& o) { o.imaginary_axis_tolerance = NAN; });
  add("residual_tolerance", [](CareOptions& o) { o.residual_tolerance = 0; });
  add("residual_tolerance", [](CareOptions& o) { o.residual_tolerance = 2; });
  add("adaptive_refinement_threshold",
      [](CareOptions& o) { o.adaptive_refinement_threshold = -1; });
  add("adaptive_refinement_threshold",
      [](CareOptions& o) { o.adaptive_refinement_threshold = NAN; });
  add("max_adaptive_refinement_steps",
      [](CareOptions& o) { o.max_adaptive_refinement_steps = -1; });
  const Problem p = DoubleIntegrator();
  for (const Bad& b : bad) {
    why.clear();
    EXPECT_FALSE(b.options.IsValid(&why)) << b.field;
    EXPECT_NE(why.find(b.field), std::string::npos) << why;
    CareWorkspace ws(2, 1);
    EXPECT_THROW(SolveCare(p.A, p.B, p.Q, p.R, b.options, ws), InputError) << b.field;
  }
}

TEST(CareSizes, MismatchesThrowInputError) {
  const Problem p = DoubleIntegrator();
  CareWorkspace ws(2, 1);
  const CareOptions o;
  EXPECT_THROW(SolveCare(MatrixXd::Zero(2, 3), p.B, p.Q, p.R, o, ws), InputError);  // A not square
  EXPECT_THROW(SolveCare(p.A, MatrixXd::Zero(3, 1), p.Q, p.R, o, ws), InputError);
  EXPECT_THROW(SolveCare(p.A, p.B, MatrixXd::Zero(3, 3), p.R, o, ws), InputError);
  EXPECT_THROW(SolveCare(p.A, p.B, p.Q, MatrixXd::Identity(2, 2), o, ws), InputError);
  CareWorkspace wrong_n(3, 1), wrong_m(2, 2);
  EXPECT_THROW(SolveCare(p.A, p.B, p.Q, p.R, o, wrong_n), InputError);
  EXPECT_THROW(SolveCare(p.A, p.B, p.Q, p.R, o, wrong_m), InputError);
  // The right sizes still solve with the same workspace afterwards.
  EXPECT_TRUE(SolveCare(p.A, p.B, p.Q, p.R, o, ws).IsUsable());
}

TEST(CareSizes, EmptyProblemThrowsInputError) {
  // Found by fuzz/fuzz_care_solver: with no state or no input the R check read the first entry
  // of an empty Cholesky diagonal (an Eigen assertion; out of bounds with NDEBUG).
  const CareOptions o;
  CareWorkspace no_input(2, 0), no_state(0, 1);
  EXPECT_THROW(SolveCare(MatrixXd::Zero(2, 2), MatrixXd::Zero(2, 0), MatrixXd::Identity(2, 2),
                         MatrixXd::Zero(0, 0), o, no_input),
               InputError);
  EXPECT_THROW(SolveCare(MatrixXd::Zero(0, 0), MatrixXd::Zero(0, 1), MatrixXd::Zero(0, 0),
                         MatrixXd::Identity(1, 1), o, no_state),
               InputError);
}

// --- Multiprecision -----------------------------------------------------------------------------
TEST(CareMultiprecision, IllConditionedSolutionIsExactlySymmetric) {
  // Found by fuzz/fuzz_care_solver through the old long-double fallback: an ill-conditioned
  // problem (||H|| ~ 1e19) whose sign-function P came out with P12 and P21 differing by a third.
  // The multiprecision path must certify it and return P symmetric bit for bit.
  const MatrixXd A = (MatrixXd(2, 2) << -30, -8, -9.9215614423155, 240).finished();
  const MatrixXd B = (MatrixXd(2, 1) << 0, 6).finished();
  const MatrixXd Q = (MatrixXd(2, 2) << 0, 0, 0, 16).finished();
  const MatrixXd R = (MatrixXd(1, 1) << 8.43750000463537e-36).finished();
  for (int bits : {128, 256}) {
    MultiprecisionCareSolver mp(2, 1);
    MultiprecisionCareOptions o;
    o.bits = bits;
    const MultiprecisionCareSummary& s = mp.Solve(A, B, Q, R, o);
    if (!s.IsUsable()) {
      // Q is singular here, so the Lyapunov certificate (Q + PGP > 0) may not hold; a refusal
      // must then say so rather than pass off an uncertified P.
      EXPECT_FALSE(s.message.empty()) << bits;
      continue;
    }
    EXPECT_EQ(mp.P()(0, 1), mp.P()(1, 0)) << bits;
  }
}

// --- 5. No heap allocation on the Hamiltonian success path -----------------------------------
TEST(CareNoAllocation, RepeatedSolvesWithOneWorkspace) {
  if (!kAllocationCounterWorks)
    GTEST_SKIP() << "malloc interposition is off under AddressSanitizer";
  ASSERT_TRUE(CounterSeesAnOrdinaryAllocation()) << "the malloc interposition does not work";

  // Robot states: upright, leaning 60 deg, and 89 deg with a fast pitch rate, where the Schur
  // residual is above the adaptive threshold so the Newton-Kleinman refinement runs too.
  const TwrModel model(Ev3Spec().Resolve());
  constexpr int kStates = 3;
  const double x3[kStates] = {0.0, 60 * kDeg, 89 * kDeg};
  const double x4[kStates] = {0.0, 0.0, -10000 * kDeg};
  std::vector<MatrixXd> As(kStates, MatrixXd(5, 5)), Bs(kStates, MatrixXd(5, 2));
  for (int k = 0; k < kStates; ++k)
    model.Factorise((VectorXd(5) << 0, 0, x3[k], x4[k], 0).finished(), As[k], Bs[k]);
  const MatrixXd Q = (VectorXd(5) << 20, 1, 1, 1, 5).finished().asDiagonal();
  const MatrixXd R = 10 * MatrixXd::Identity(2, 2);
  const CareOptions options;
  CareWorkspace ws(5, 2);
  CareSummary summary;
  SolveCare(As[0], Bs[0], Q, R, options, ws, summary);  // sizes the summary's vector

  constexpr int kRepeats = 50;
  CareStatus status[kRepeats][kStates];
  int refinement[kStates] = {0, 0, 0};
  g_allocations = 0;
  Eigen::internal::set_is_malloc_allowed(false);
  g_count_allocations = true;
  for (int r = 0; r < kRepeats; ++r) {
    for (int k = 0; k < kStates; ++k) {
      SolveCare(As[k], Bs[k], Q, R, options, ws, summary);
      status[r][k] = summary.status;
      refinement[k] = summary.refinement_steps_done;
    }
  }
  g_count_allocations = false;
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(g_allocations.load(), 0) << "heap allocations in " << kRepeats * kStates << " solves";
  for (int r = 0; r < kRepeats; ++r)
    for (int k = 0; k < kStates; ++k) EXPECT_EQ(status[r][k], CareStatus::kSuccess);
  EXPECT_GT(refinement[2], 0) << "the 89 deg state should exercise the refinement path";
}

// The stabilisability diagnosis is free of units: scaling the inputs (B -> B d) or the states
// (A -> D^-1 A D, B -> D^-1 B) by up to 1e12 changes no answer, for controllable pairs and for
// ones with an uncontrollable unstable mode alike. The singular values of [A - lambda I, B] are
// not: B = 1e-12 [1; 1] on A = diag(1, 2) fell below their 1e-10 relative rank tolerance.
TEST(CareStabilisable, DiagnosisIsFreeOfUnits) {
  const MatrixXd A_diag = (MatrixXd(2, 2) << 1, 0, 0, 2).finished();
  const MatrixXd A_coupled = (MatrixXd(2, 2) << 1, 1, 0, 2).finished();
  const MatrixXd b_both = (MatrixXd(2, 1) << 1, 1).finished();
  const MatrixXd b_second = (MatrixXd(2, 1) << 0, 1).finished();
  struct Case {
    const char* name;
    MatrixXd A, B;
    bool stabilisable;
  };
  const Case cases[] = {
      {"diagonal, both modes driven", A_diag, b_both, true},
      {"coupled, the first mode through the second", A_coupled, b_second, true},
      {"diagonal, the +1 mode undriven", A_diag, b_second, false},
      {"double eigenvalue, one input", MatrixXd::Identity(2, 2), b_both, false},
  };
  for (const Case& c : cases)
    for (const double u : {1.0, 1e-12, 1e12})
      for (const double d : {1.0, 1e-12, 1e12}) {
        const Eigen::Vector2d scale(1.0, d);  // state 2 in other units
        const MatrixXd A = scale.cwiseInverse().asDiagonal() * c.A * scale.asDiagonal();
        const MatrixXd B = scale.cwiseInverse().asDiagonal() * c.B * u;
        EXPECT_EQ(IsStabilisable(A, B), c.stabilisable)
            << c.name << ", inputs x " << u << ", state 2 x " << d;
      }
}

// Where a solve fails on a stabilisable pair, the label is the backend's (SB02OD's info 6 or
// U11's rcond: a singular solution basis), not not_stabilisable. B = 1e-12 [1; 1] with R = 1 is
// B = [1; 1] with R = 1e24 in other input units; P ~ 1e24 defeats both backends here.
TEST(CareStabilisable, FailureOnAStabilisablePairKeepsTheBackendsCause) {
  Problem p;
  p.A = (MatrixXd(2, 2) << 1, 0, 0, 2).finished();
  p.B = (MatrixXd(2, 1) << 1e-12, 1e-12).finished();
  p.Q = MatrixXd::Identity(2, 2);
  p.R = MatrixXd::Identity(1, 1);
  int failed = 0;
  for (const CareMethod method : {CareMethod::kHamiltonianSchur, CareMethod::kSlicotSb02od}) {
    const Solved s = Solve(p, method);
    if (s.summary.IsUsable()) continue;  // a backend that copes is fine too
    ++failed;
    EXPECT_NE(s.summary.status, CareStatus::kNotStabilisable)
        << ToString(method) << ": " << s.summary.BriefReport();
    EXPECT_EQ(s.summary.message.find("not stabilisable"), std::string::npos) << s.summary.message;
  }
}

}  // namespace
}  // namespace nfoc
