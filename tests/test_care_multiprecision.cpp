// MultiprecisionCareSolver against closed-form stabilising solutions scaled until double fails,
// its certificate, its options, and the saturated closed loop it makes possible (issue 15).
#include <mpfr.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"
#include "nfoc/model/linear_plant.hpp"
#include "nfoc/model/saturation.hpp"
#include "nfoc/riccati/care.hpp"
#include "nfoc/riccati/care_multiprecision.hpp"
#include "nfoc/sim/run_numerics.hpp"
#include "nfoc/twr/model.hpp"
#include "nfoc/twr/parameters.hpp"
#include "nfoc/twr/scenario.hpp"
#include "nfoc/twr/sweep_json.hpp"

namespace nfoc {
namespace {

using Eigen::MatrixXd;

// An MPFR number at 1024 bits: the closed forms below are evaluated in it, far beyond what the
// solver's answer (rounded to double) can show, so "correctly rounded" can be checked.
struct Exact {
  mpfr_t v;
  Exact() { mpfr_init2(v, 1024); }
  ~Exact() { mpfr_clear(v); }
  Exact(const Exact&) = delete;
  Exact& operator=(const Exact&) = delete;
  double Rounded() const { return mpfr_get_d(v, MPFR_RNDN); }
};

// |computed - exact| / |exact|, with the difference taken in 1024 bits.
double RelativeError(double computed, const Exact& exact) {
  Exact d;
  mpfr_set_d(d.v, computed, MPFR_RNDN);
  mpfr_sub(d.v, d.v, exact.v, MPFR_RNDN);
  mpfr_div(d.v, d.v, exact.v, MPFR_RNDN);
  return std::abs(mpfr_get_d(d.v, MPFR_RNDN));
}

// Half an ulp of double, relative: what a correctly rounded answer may be off by.
constexpr double kHalfUlp = 1.1102230246251565e-16;

TEST(MultiprecisionCare, ScalarClosedFormCorrectlyRounded) {
  // x' = b u, cost q x^2 + r u^2: 2 a p - p^2 b^2 / r + q = 0 with a = 0 gives p = sqrt(q r) / b.
  // With b = 1e-160, G = b^2 / r = 5e-321 is a subnormal double with three significant digits
  // left (double's symplectic scaling still rescues this one-state case; the two-state one below
  // it cannot), while MPFR's exponent range holds it exactly.
  const double b = 1e-160, q = 3.0, r = 2.0;
  const MatrixXd A = MatrixXd::Zero(1, 1), B = MatrixXd::Constant(1, 1, b),
                 Q = MatrixXd::Constant(1, 1, q), R = MatrixXd::Constant(1, 1, r);

  Exact p;  // sqrt(q r) / b with b the double nearest 1e-20
  mpfr_set_d(p.v, q * r, MPFR_RNDN);
  mpfr_sqrt(p.v, p.v, MPFR_RNDN);
  mpfr_div_d(p.v, p.v, b, MPFR_RNDN);
  for (int bits : {128, 256, 512}) {
    MultiprecisionCareSolver mp(1, 1);
    MultiprecisionCareOptions o;
    o.bits = bits;
    const MultiprecisionCareSummary& s = mp.Solve(A, B, Q, R, o);
    ASSERT_TRUE(s.IsUsable()) << bits << ": " << s.message;
    // Correctly rounded: the working precision resolves p to far below double's half ulp.
    EXPECT_LE(RelativeError(mp.P()(0, 0), p), kHalfUlp) << bits;
    // Residual in the working precision: at least 2^-(bits - 20), i.e. tracks the precision.
    EXPECT_LE(s.relative_residual, std::ldexp(1.0, -(bits - 20))) << bits;
  }
}

TEST(MultiprecisionCare, DoubleIntegratorClosedFormWhereDoubleFails) {
  // x1' = x2, x2' = b u, Q = diag(q1, q2), R = r, beta = b^2 / r:
  //   p2 = sqrt(q1 / beta), p3 = sqrt((2 p2 + q2) / beta), p1 = beta p2 p3.
  // b = 1e-160: beta underflows double (as in the scalar case), and p3 ~ 1e240 beside p1 ~ 1e80.
  const double b = 1e-160, q1 = 2.0, q2 = 5.0, r = 0.5;
  MatrixXd A = MatrixXd::Zero(2, 2), B = MatrixXd::Zero(2, 1), Q = MatrixXd::Zero(2, 2);
  A(0, 1) = 1.0;
  B(1, 0) = b;
  Q(0, 0) = q1;
  Q(1, 1) = q2;
  const MatrixXd R = MatrixXd::Constant(1, 1, r);
  CareWorkspace ws(2, 1);
  EXPECT_FALSE(SolveCare(A, B, Q, R, CareOptions{}, ws).IsUsable()) << "double should fail here";

  Exact beta, p1, p2, p3;
  mpfr_set_d(beta.v, b, MPFR_RNDN);
  mpfr_sqr(beta.v, beta.v, MPFR_RNDN);
  mpfr_div_d(beta.v, beta.v, r, MPFR_RNDN);
  mpfr_d_div(p2.v, q1, beta.v, MPFR_RNDN);
  mpfr_sqrt(p2.v, p2.v, MPFR_RNDN);
  mpfr_mul_2ui(p3.v, p2.v, 1, MPFR_RNDN);
  mpfr_add_d(p3.v, p3.v, q2, MPFR_RNDN);
  mpfr_div(p3.v, p3.v, beta.v, MPFR_RNDN);
  mpfr_sqrt(p3.v, p3.v, MPFR_RNDN);
  mpfr_mul(p1.v, beta.v, p2.v, MPFR_RNDN);
  mpfr_mul(p1.v, p1.v, p3.v, MPFR_RNDN);
  // The closed-loop poles are near (q1 beta)^(1/4) ~ 1e-80 and P spans 160 decades: the sign
  // function and the certificate need several hundred bits.
  for (int bits : {768, 1024}) {
    MultiprecisionCareSolver mp(2, 1);
    MultiprecisionCareOptions o;
    o.bits = bits;
    const MultiprecisionCareSummary& s = mp.Solve(A, B, Q, R, o);
    ASSERT_TRUE(s.IsUsable()) << bits << ": " << s.message;
    EXPECT_LE(RelativeError(mp.P()(0, 0), p1), kHalfUlp) << bits;
    EXPECT_LE(RelativeError(mp.P()(0, 1), p2), kHalfUlp) << bits;
    EXPECT_LE(RelativeError(mp.P()(1, 1), p3), kHalfUlp) << bits;
    EXPECT_EQ(mp.P()(0, 1), mp.P()(1, 0));
  }
}

TEST(MultiprecisionCare, TooLittlePrecisionIsRefusedNotGuessed) {
  // The same double integrator at 64 bits: p1 / p3 ~ 1e-30 spans more than 64 bits of the
  // residual's size, so no P can carry the Lyapunov certificate there. A refusal, with a cause.
  MatrixXd A = MatrixXd::Zero(2, 2), B = MatrixXd::Zero(2, 1), Q = MatrixXd::Identity(2, 2);
  A(0, 1) = 1.0;
  B(1, 0) = 1e-30;
  MultiprecisionCareSolver mp(2, 1);
  MultiprecisionCareOptions o;
  o.bits = 64;
  const MultiprecisionCareSummary& s = mp.Solve(A, B, Q, MatrixXd::Identity(1, 1), o);
  EXPECT_FALSE(s.IsUsable());
  EXPECT_NE(s.message.find("64 bits"), std::string::npos) << s.message;
  Eigen::VectorXd u(1);
  EXPECT_THROW(mp.ApplyGain(Eigen::VectorXd::Zero(2), u), InputError)
      << "no certified gain exists yet";
}

TEST(MultiprecisionCare, ShortOfPrecisionTheFullSolveCanBeLeftToTheNextPrecision) {
  // The 48 V augmented robot at x6 = 1e70 (bench_multiprecision's update), from its solution at
  // x6 / 1.1 scaled as NfocController scales it (by the x6 ratio but for x6's own row and
  // column). P spans some 140 decades, so at 256 bits Newton reaches the residual tolerance but
  // P > 0 cannot be shown; 512 bits certify. Left to the caller, the 256-bit solve returns at once
  // as short of precision; otherwise it runs the sign function too, which fails there as well.
  const TwrModel model(Ev3Spec().Resolve());
  const SaturationAugmentedPlant plant(model, 48.0, Eigen::Vector2d(1.0, 1.0));
  auto problem = [&](double x6, MatrixXd& A, MatrixXd& B, MatrixXd& Q) {
    Eigen::VectorXd x(6);
    x << 0.4, 40.0, 0.52, -8.0, 0.02, x6;
    A.resize(6, 6);
    B.resize(6, 1);
    plant.Factorise(x, A, B);
    Q = MatrixXd::Zero(6, 6);
    Q.diagonal() << 20, 1, 1, 1, 5, AugmentedQ66(plant.saturation(), x6, 10.0, QcReading::kPrinted);
  };
  MatrixXd A0, B0, Q0, A1, B1, Q1;
  problem(1e70 / 1.1, A0, B0, Q0);
  problem(1e70, A1, B1, Q1);
  const MatrixXd R = MatrixXd::Constant(1, 1, 1e-3);
  Eigen::VectorXd d = Eigen::VectorXd::Constant(6, 1.1);
  d(5) = 1.0;
  for (bool full : {false, true}) {
    MultiprecisionCareSolver mp(6, 1);
    MultiprecisionCareOptions o;
    o.bits = 1024;
    ASSERT_TRUE(mp.Solve(A0, B0, Q0, R, o).IsUsable());
    o.bits = 256;
    o.full_solve_when_precision_short = full;
    mp.SetStartScaling(d);
    const MultiprecisionCareSummary s = mp.Solve(A1, B1, Q1, R, o);
    EXPECT_FALSE(s.IsUsable()) << full;
    EXPECT_TRUE(s.precision_short) << full << ": " << s.message;
    if (full) {
      EXPECT_GT(s.sign_iterations, 0) << s.message;
    } else {
      EXPECT_EQ(s.sign_iterations, 0) << s.message;
      EXPECT_EQ(s.status, CareStatus::kInaccurate);
      EXPECT_NE(s.message.find("left to a higher precision"), std::string::npos) << s.message;
    }
    o.bits = 512;
    mp.SetStartScaling(d);
    const MultiprecisionCareSummary t = mp.Solve(A1, B1, Q1, R, o);
    ASSERT_TRUE(t.IsUsable()) << full << ": " << t.message;
    EXPECT_TRUE(t.warm_started) << full;
  }
}

TEST(MultiprecisionCare, AnIndefiniteStabilisingPIsCertifiedThroughTheClosedLoop) {
  // a = -1, b = r = 1, q = -1/2: p^2 + 2p + 1/2 = 0, and the stabilising root (a - bk < 0 needs
  // p > -1) is p = -1 + sqrt(1/2) < 0. x'Px is then no Lyapunov function, but x'Xx with
  // Ac X + X Ac = -1, X = 1 / (2 sqrt(1/2)), is. From the other root (Ac = +sqrt(1/2), X < 0) the
  // warm start must be refused and the sign function find the stabilising one.
  const MatrixXd A = MatrixXd::Constant(1, 1, -1.0), B = MatrixXd::Constant(1, 1, 1.0),
                 Q = MatrixXd::Constant(1, 1, -0.5), R = MatrixXd::Constant(1, 1, 1.0);
  const double stabilising = -1.0 + std::sqrt(0.5);
  for (const double start : {stabilising, -1.0 - std::sqrt(0.5)}) {
    MultiprecisionCareSolver mp(1, 1);
    mp.SetWarmStart(MatrixXd::Constant(1, 1, start));
    const MultiprecisionCareSummary& s = mp.Solve(A, B, Q, R, MultiprecisionCareOptions{});
    ASSERT_TRUE(s.IsUsable()) << "from " << start << ": " << s.message;
    EXPECT_TRUE(s.closed_loop_certificate) << start;
    EXPECT_EQ(s.warm_started, start == stabilising) << start;
    // Rounded from 256 bits: within an ulp or two of |p| ~ 0.29.
    EXPECT_NEAR(mp.P()(0, 0), stabilising, 1e-16) << start;
  }
}

TEST(MultiprecisionCare, ASingularQBeyondTheStateLyapunovCertificateIsCertified) {
  // Triple integrator, u on x3, Q = e1 e1', R = 1: -(Ac'P + P Ac) = Q + K'K has rank at most 2 of
  // 3 at any precision, so only the closed loop's own Lyapunov function can certify it. The
  // optimal loop is the third-order Butterworth s^3 + 2 s^2 + 2 s + 1: K = [1, 2, 2] exactly.
  MatrixXd A = MatrixXd::Zero(3, 3);
  A(0, 1) = A(1, 2) = 1.0;
  const MatrixXd B = Eigen::VectorXd::Unit(3, 2), R = MatrixXd::Identity(1, 1);
  MatrixXd Q = MatrixXd::Zero(3, 3);
  Q(0, 0) = 1.0;
  MultiprecisionCareSolver mp(3, 1);
  const MultiprecisionCareSummary& s = mp.Solve(A, B, Q, R, MultiprecisionCareOptions{});
  ASSERT_TRUE(s.IsUsable()) << s.message;
  EXPECT_TRUE(s.closed_loop_certificate);
  // Newton stops at 1e-12 relative residual: K (entries 1 and 2) is within about that.
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(mp.K()(0, j), j == 0 ? 1.0 : 2.0, 1e-12) << j;
  // With Q > 0 x'Px itself is the certificate.
  MultiprecisionCareSolver definite(3, 1);
  const MultiprecisionCareSummary& d =
      definite.Solve(A, B, MatrixXd::Identity(3, 3), R, MultiprecisionCareOptions{});
  ASSERT_TRUE(d.IsUsable()) << d.message;
  EXPECT_FALSE(d.closed_loop_certificate);
}

TEST(MultiprecisionCare, TheCertificateRefusesTheAntiStabilisingRoot) {
  // a = 1: roots p = (a +- sqrt(a^2 + b^2 q / r)) r / b^2. Warm-started at the negative
  // (anti-stabilising) one, Newton-Kleinman stays there; only the stabilising root may be
  // returned, and it must come from the sign function instead.
  const double a = 1.0, b = 1.0, q = 1.0, r = 1.0;
  const double root = std::sqrt(a * a + b * b * q / r);
  const MatrixXd A = MatrixXd::Constant(1, 1, a), B = MatrixXd::Constant(1, 1, b),
                 Q = MatrixXd::Constant(1, 1, q), R = MatrixXd::Constant(1, 1, r);
  MultiprecisionCareSolver mp(1, 1);
  mp.SetWarmStart(MatrixXd::Constant(1, 1, (a - root) * r / (b * b)));
  const MultiprecisionCareSummary& s = mp.Solve(A, B, Q, R, MultiprecisionCareOptions{});
  ASSERT_TRUE(s.IsUsable()) << s.message;
  EXPECT_FALSE(s.warm_started);
  EXPECT_GT(s.sign_iterations, 0);
  EXPECT_NEAR(mp.P()(0, 0), (a + root) * r / (b * b), 4e-16 * (a + root));
}

TEST(MultiprecisionCare, WarmStartIsUsedAndGainIsApplied) {
  // A nearby problem from the last solution: Newton-Kleinman, no sign function; the gain applied
  // in the working precision agrees with the rounded K.
  const double b = 1e-20;
  const MatrixXd A = MatrixXd::Zero(1, 1), Q = MatrixXd::Constant(1, 1, 1.0),
                 R = MatrixXd::Constant(1, 1, 1.0);
  MultiprecisionCareSolver mp(1, 1);
  ASSERT_TRUE(mp.Solve(A, MatrixXd::Constant(1, 1, b), Q, R, {}).IsUsable());
  const MultiprecisionCareSummary& s =
      mp.Solve(A, MatrixXd::Constant(1, 1, 1.001 * b), Q, R, MultiprecisionCareOptions{});
  ASSERT_TRUE(s.IsUsable()) << s.message;
  EXPECT_TRUE(s.warm_started);
  EXPECT_EQ(s.sign_iterations, 0);
  EXPECT_LE(s.newton_steps, 8) << "a warm start one step away converges quadratically";
  Eigen::VectorXd u(1);
  mp.ApplyGain(Eigen::VectorXd::Constant(1, 2.0), u);
  EXPECT_NEAR(u(0), -2.0 * mp.K()(0, 0), 4e-16 * std::abs(u(0)));
}

TEST(MultiprecisionCare, ACallersScaledStartIsTriedFirst) {
  // x = D z with D = diag(1e-30, 1) maps the double integrator's CARE (A, B, Q) onto
  // (D^-1 A D, D^-1 B, D Q D), whose solution is D P D: the move the unwinding makes in one step.
  // From the scaled last solution the start is exact to the working precision; from the last
  // solution unscaled it is 60 decades off in P_11.
  MatrixXd A = MatrixXd::Zero(2, 2), B = MatrixXd::Zero(2, 1);
  A(0, 1) = 1.0;
  B(1, 0) = 1.0;
  const MatrixXd Q = MatrixXd::Identity(2, 2), R = MatrixXd::Identity(1, 1);
  const Eigen::Vector2d d(1e-30, 1.0);
  const MatrixXd A2 = d.cwiseInverse().asDiagonal() * A * d.asDiagonal(),
                 B2 = d.cwiseInverse().asDiagonal() * B, Q2 = d.asDiagonal() * Q * d.asDiagonal();
  MultiprecisionCareSolver scaled(2, 1), plain(2, 1);
  ASSERT_TRUE(scaled.Solve(A, B, Q, R, {}).IsUsable());
  ASSERT_TRUE(plain.Solve(A, B, Q, R, {}).IsUsable());
  const MatrixXd P = scaled.P();
  scaled.SetStartScaling(d);
  const MultiprecisionCareSummary s = scaled.Solve(A2, B2, Q2, R, {});
  ASSERT_TRUE(s.IsUsable()) << s.message;
  EXPECT_TRUE(s.warm_started);
  EXPECT_LE(s.newton_steps, 2) << "an exact start needs no correction beyond rounding";
  // P_11 = sqrt(3) 1e-60: relative 1e-15 for the rounding of D P D (d is itself rounded).
  EXPECT_NEAR(scaled.P()(0, 0), 1e-60 * P(0, 0), 1e-15 * 1e-60 * P(0, 0));
  const MultiprecisionCareSummary u = plain.Solve(A2, B2, Q2, R, {});
  ASSERT_TRUE(u.IsUsable()) << u.message;
  EXPECT_TRUE(!u.warm_started || u.newton_steps > s.newton_steps)
      << "the unscaled start should cost more: " << u.newton_steps << " steps";
  EXPECT_THROW(scaled.SetStartScaling(Eigen::Vector3d(1, 1, 1)), InputError) << "size";
  EXPECT_THROW(scaled.SetStartScaling(Eigen::Vector2d(0, 1)), InputError) << "zero entry";
}

TEST(MultiprecisionCare, ASolutionBeyondDoubleRangeIsSaidSoAndItsGainStillApplied) {
  // x' = a x + b u, cost q x^2 + r u^2: p = (a + sqrt(a^2 + q b^2 / r)) r / b^2, about 2e320 with
  // a = q = r = 1, b = 1e-160: beyond double's range, while K = b p / r = 2e160 is not. Found by
  // fuzz_care_solver, which took the +-inf in the double view of P for a NaN-like failure.
  const double b = 1e-160;
  LinearPlant plant(MatrixXd::Constant(1, 1, 1.0), MatrixXd::Constant(1, 1, b));
  NfocController c(plant, MatrixXd::Constant(1, 1, 1.0), MatrixXd::Constant(1, 1, 1.0));
  PrecisionOptions precision;  // auto
  c.set_precision(precision);
  Eigen::VectorXd x = Eigen::VectorXd::Constant(1, 1e-150), u(1);
  ASSERT_TRUE(c.Compute(x, u)) << c.last_summary().BriefReport();
  const CareSummary& s = c.last_summary();
  EXPECT_EQ(s.origin, CareOrigin::kMultiprecision);
  EXPECT_FALSE(s.within_double_range);
  EXPECT_NE(s.BriefReport().find("beyond double's range"), std::string::npos) << s.BriefReport();
  EXPECT_TRUE(std::isinf(c.riccati_solution()(0, 0)));
  // K is within range and correct to a few ulps (the closed form's square root term is 1 + 1e-320,
  // so p = 2 r / b^2 to double's resolution); u = -K x with |u| = 2e10.
  const double K = 2.0 / b;
  EXPECT_NEAR(c.gain()(0, 0), K, 1e-15 * K);
  EXPECT_NEAR(u(0), -K * x(0), 1e-15 * K * x(0));
}

TEST(MultiprecisionCare, OptionsAreValidated) {
  MultiprecisionCareSolver mp(1, 1);
  const MatrixXd I = MatrixXd::Identity(1, 1);
  for (int bits : {63, 65537}) {
    MultiprecisionCareOptions o;
    o.bits = bits;
    std::string why;
    EXPECT_FALSE(o.IsValid(&why));
    EXPECT_NE(why.find("bits"), std::string::npos);
    EXPECT_THROW(mp.Solve(I, I, I, I, o), InputError);
  }
  EXPECT_THROW(mp.Solve(MatrixXd::Identity(2, 2), I, I, I, {}), InputError) << "wrong size";
  EXPECT_THROW(MultiprecisionCareSolver(0, 1), InputError);
  const MatrixXd nan = MatrixXd::Constant(1, 1, std::nan(""));
  EXPECT_EQ(mp.Solve(nan, I, I, I, {}).status, CareStatus::kNonFiniteInput);
  EXPECT_EQ(mp.Solve(I, I, I, -I, {}).status, CareStatus::kRNotPositiveDefinite);
}

TEST(PrecisionCounts, AddMergesBitsInOrderAndKeepsTheHighest) {
  PrecisionCounts a{.double_updates = 10, .multiprecision = {{128, 2}, {512, 1}}, .max_bits = 512};
  const PrecisionCounts b{
      .double_updates = 5, .multiprecision = {{64, 1}, {128, 3}, {256, 4}}, .max_bits = 256};
  a.Add(b);
  EXPECT_EQ(a.double_updates, 15);
  const std::vector<std::pair<int, long>> want = {{64, 1}, {128, 5}, {256, 4}, {512, 1}};
  EXPECT_EQ(a.multiprecision, want);
  EXPECT_EQ(a.max_bits, 512);
  EXPECT_EQ(a.multiprecision_updates(), 11);
}

TEST(PrecisionOptions, ParseAndValidate) {
  EXPECT_EQ(ParsePrecision("auto").mode, PrecisionMode::kAuto);
  EXPECT_EQ(ParsePrecision("double").mode, PrecisionMode::kDouble);
  const PrecisionOptions p = ParsePrecision("512");
  EXPECT_EQ(p.mode, PrecisionMode::kFixed);
  EXPECT_EQ(p.bits, 512);
  EXPECT_EQ(p.ToString(), "512");
  for (const char* bad : {"", "quad", "12.5", "63", "65537", "-256", "256x", "1e3"})
    EXPECT_THROW(ParsePrecision(bad, "--precision"), InputError) << bad;
  try {
    ParsePrecision("quad", "--precision");
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "--precision");
  }
  PrecisionOptions cap;
  cap.start_bits = 1024;
  cap.max_bits = 512;
  EXPECT_FALSE(cap.IsValid(nullptr));
  for (double bound : {0.0, 1.0, -1e-12, std::nan("")}) {
    PrecisionOptions t;
    t.residual_tolerance = bound;
    std::string why;
    EXPECT_FALSE(t.IsValid(&why)) << bound;
    EXPECT_NE(why.find("residual_tolerance"), std::string::npos) << why;
  }
}

// Section 4.3's saturated NFOC under the printed Q_c at 48 V from 60 deg: x6 winds up past 1e60
// within 0.1 s, where double cannot certify any update, and the multiprecision path follows it
// through to a balanced robot. dt = 2.5e-4 s, the coarsest step RK4 is stable at (the loop has a
// pole near -6.8e3 rad/s), to keep the test to seconds.
// NFOC on the 48 V augmented robot, printed Q_c.
std::unique_ptr<TwrExperiment> Saturated48(const PrecisionOptions& precision = {}) {
  TwrScenario s;
  s.saturation_V = kMaxonEc60Volts;
  s.precision = precision;
  CareSummary why;
  auto e = TwrExperiment::Build(s, &why);
  if (!e) throw std::runtime_error(why.BriefReport());
  return e;
}

TwrRunResult Saturated60(const PrecisionOptions& precision, double dt = 2.5e-4,
                         double duration = 10.0, ControlHold hold = ControlHold::kControl) {
  auto e = Saturated48(precision);
  TwrRunOptions o;
  o.pitch_deg = 60.0;
  o.sim.dt = dt;
  o.sim.duration = duration;
  o.sim.hold = hold;
  return e->Run(o);
}

// x6' = w, w = -K x_c with K's x6 row ~ x6 past the limit: the held step multiplies x6 by about
// 1 - a dt, a = -w / x6 of order 5e3 /s in the windup. So the step measure is a dt, and halves
// with dt where a does not move: the half step resolves the windup a little further (x6 winds to
// 1e69 rather than 1e64), so a's peak grows and the ratio is above one half. Measured 0.905 and
// 0.563 (ratio 0.62); first order allows [0.5, 0.75].
TEST(SaturatedNfoc, TheX6StepMeasuresHowWellTheStepResolvesTheWindup) {
  const TwrRunResult coarse = Saturated60(PrecisionOptions{}, 2.5e-4, 0.5);
  const TwrRunResult fine = Saturated60(PrecisionOptions{}, 1.25e-4, 0.5);
  const RunNumerics c = coarse.numerics(), f = fine.numerics();
  ASSERT_TRUE(c.max_x6_step && f.max_x6_step);
  EXPECT_GT(*c.max_x6_step, kResolvedX6Step) << "2.5e-4 s does not resolve this windup";
  const double ratio = *f.max_x6_step / *c.max_x6_step;
  EXPECT_GE(ratio, 0.5);
  EXPECT_LE(ratio, 0.75);
  EXPECT_LT(*c.max_x6_step, 1.0) << "no step reverses x6 from 60 deg";
  EXPECT_EQ(c.x6_step_reversals, 0);
  // A sweep keeps the largest.
  RunNumerics total = f;
  total.Add(c);
  EXPECT_EQ(*total.max_x6_step, *c.max_x6_step);
  EXPECT_NE(DescribeRunNumerics(c).find("the step does not resolve the windup"), std::string::npos)
      << DescribeRunNumerics(c);
}

// The same windup with w held as a rate of x6 (ControlHold::kExtendedRate): its x6 follows
// exp(-a t) within each step, so halving the step moves the peak far less. Measured: the peak's
// log10 76.86 and 77.18 rate-held at 1.25e-4 and 2.5e-4 s (0.32 apart) against 69.41 and 63.97
// held (5.44 apart); both holds go to about 76.4 as dt -> 0 (BENCHMARKS.md section 4). Bounds:
// under 1 decade apart rate-held, over 3 held, and the rate-held peak within 2 decades of the
// held run's limit.
TEST(SaturatedNfoc, ARateHeldWindupConvergesAtACoarserStep) {
  const auto peak = [](const TwrRunResult& r) { return r.metrics.peak_abs_x6->Log10Abs(); };
  const TwrRunResult rc = Saturated60(PrecisionOptions{}, 2.5e-4, 0.5, ControlHold::kExtendedRate);
  const TwrRunResult rf = Saturated60(PrecisionOptions{}, 1.25e-4, 0.5, ControlHold::kExtendedRate);
  const TwrRunResult hc = Saturated60(PrecisionOptions{}, 2.5e-4, 0.5);
  const TwrRunResult hf = Saturated60(PrecisionOptions{}, 1.25e-4, 0.5);
  ASSERT_TRUE(rc.metrics.peak_abs_x6 && rf.metrics.peak_abs_x6);
  EXPECT_GT(rc.sim.rate_held_steps, 100);
  EXPECT_LT(std::abs(peak(rc) - peak(rf)), 1.0);
  EXPECT_GT(std::abs(peak(hc) - peak(hf)), 3.0);
  EXPECT_NEAR(peak(rf), 76.4, 2.0);
  EXPECT_FALSE(rc.numerics().max_x6_step) << "the held step's measure does not apply";
}

// The law at every RK4 stage (ControlHold::kStage) follows the continuous closed loop to fourth
// order: measured, the peak's log10 76.4217 and 76.4314 at 2.5e-4 and 1.25e-4 s (0.0097 apart,
// and 76.4316 and 76.4314 at 6.25e-5 and 3.125e-5 s), where the rate hold's are 0.32 apart.
// Bounds: under 0.05 decades apart, under a tenth of the rate hold's gap, and four certified
// updates a step.
TEST(SaturatedNfoc, TheLawAtEveryStageConvergesAtTheCoarsestStep) {
  const auto peak = [](const TwrRunResult& r) { return r.metrics.peak_abs_x6->Log10Abs(); };
  const TwrRunResult sc = Saturated60(PrecisionOptions{}, 2.5e-4, 0.5, ControlHold::kStage);
  const TwrRunResult sf = Saturated60(PrecisionOptions{}, 1.25e-4, 0.5, ControlHold::kStage);
  const TwrRunResult rc = Saturated60(PrecisionOptions{}, 2.5e-4, 0.5, ControlHold::kExtendedRate);
  const TwrRunResult rf = Saturated60(PrecisionOptions{}, 1.25e-4, 0.5, ControlHold::kExtendedRate);
  ASSERT_EQ(sc.sim.status, RunStatus::kCompleted) << sc.sim.reason;  // 0.5 s: not yet settled
  ASSERT_EQ(sf.sim.status, RunStatus::kCompleted) << sf.sim.reason;
  ASSERT_TRUE(sc.metrics.peak_abs_x6 && sf.metrics.peak_abs_x6);
  EXPECT_GT(peak(sc), 70.0) << "the run should pass through the windup";
  EXPECT_LT(std::abs(peak(sc) - peak(sf)), 0.05);
  EXPECT_LT(std::abs(peak(sc) - peak(sf)), 0.1 * std::abs(peak(rc) - peak(rf)));
  EXPECT_EQ(sc.sim.control_updates, 4 * 2000);
  EXPECT_EQ(sc.numerics().control_failures, 0);
}

// Through the windup most updates certify from a warm start at the precision held from the last
// one; the rest are raised. Short of precision the raising comes before the sign function, which
// at a precision too low for the certificate rarely certifies and costs 20 to 400 Newton steps
// (BENCHMARKS.md section 4). Measured from 60 deg, stage law, 2.5e-4 s, 0.5 s: 2800 updates in
// multiprecision from 2946 solves, 5 of them full; with the full solve at every precision tried
// (as before the deferral) 151 of the same 2946. Bounds: at most 1 % full, at most 1.2 solves an
// update.
TEST(SaturatedNfoc, TheRaisingComesBeforeTheFullSolve) {
  auto e = Saturated48();
  auto* c = dynamic_cast<NfocController*>(&e->controller());
  ASSERT_NE(c, nullptr);
  const NfocStats before = c->stats();
  TwrRunOptions o;
  o.pitch_deg = 60.0;
  o.sim.dt = 2.5e-4;
  o.sim.duration = 0.5;
  o.sim.hold = ControlHold::kStage;
  const TwrRunResult r = e->Run(o);
  ASSERT_EQ(r.sim.status, RunStatus::kCompleted) << r.sim.reason;
  ASSERT_TRUE(r.precision);
  const NfocStats after = c->stats();
  const long updates = r.precision->multiprecision_updates();
  const long solves = after.multiprecision_solves - before.multiprecision_solves;
  const long full = after.full_solves - before.full_solves;
  EXPECT_GT(updates, 1000) << "the run should pass through the windup";
  EXPECT_GE(solves, updates);
  EXPECT_LE(solves, updates * 6 / 5);
  EXPECT_LE(full, updates / 100) << full << " full solves in " << solves;
}

// After a run of updates at one precision the next tries 4/5 of it first; where the need has
// not fallen that try fails and costs a solve, so each failed try doubles the wait before the
// next (16 to 256 updates). Without that, this run (66.3 deg, stage law, 2.5e-4 s, 0.3 s) makes
// over 20 % more solves than updates (BENCHMARKS.md section 4). Bound: at most 5 % more.
TEST(SaturatedNfoc, AFailedTryAtALowerPrecisionWaitsLongerForTheNext) {
  auto e = Saturated48();
  auto* c = dynamic_cast<NfocController*>(&e->controller());
  ASSERT_NE(c, nullptr);
  TwrRunOptions o;
  o.pitch_deg = 66.3;
  o.sim.dt = 2.5e-4;
  o.sim.duration = 0.3;
  o.sim.hold = ControlHold::kStage;
  const NfocStats before = c->stats();
  const TwrRunResult r = e->Run(o);
  ASSERT_EQ(r.sim.status, RunStatus::kCompleted) << r.sim.reason;
  ASSERT_TRUE(r.precision);
  const long updates = r.precision->multiprecision_updates();
  const long solves = c->stats().multiprecision_solves - before.multiprecision_solves;
  EXPECT_GT(updates, 2000) << "the run should pass through the windup";
  EXPECT_GT(r.precision->max_bits, 1024) << "and need more than a few hundred bits";
  EXPECT_GE(solves, updates);
  EXPECT_LE(solves, updates * 21 / 20) << solves << " solves for " << updates << " updates";
}

TEST(SaturatedNfoc, FollowsTheWindupAndComesOutStableAtTwoPrecisions) {
  const TwrRunResult low = Saturated60(PrecisionOptions{});
  ASSERT_TRUE(low.stable) << low.verdict;
  ASSERT_TRUE(low.metrics.peak_abs_x6.has_value());
  EXPECT_GT(low.metrics.peak_abs_x6->Log10Abs(), 20.0) << "the run should pass through the windup";
  ASSERT_TRUE(low.precision.has_value());
  EXPECT_GT(low.precision->multiprecision_updates(), 100);
  EXPECT_GT(low.precision->max_bits, 53);
  EXPECT_LE(low.precision->max_bits, PrecisionOptions{}.max_bits);
  EXPECT_GT(low.precision->double_updates, 0) << "double is still used where it certifies";

  // Every multiprecision update at 1024 bits instead of the few hundred auto needs: if the
  // trajectory depended on rounding in the CARE or the gain product, the pitch would move.
  // Newton stops where the certificate's residual bound holds, so each P also carries an error
  // of about that bound, which depends on the start and differs between the two runs: first
  // with a bound tight enough that rounding is what is left, then at the default 1e-12.
  auto pitch_difference = [](const TwrRunResult& a, const TwrRunResult& b) {
    EXPECT_EQ(a.sim.trajectory.size(), b.sim.trajectory.size());
    if (a.sim.trajectory.size() != b.sim.trajectory.size()) return 1.0;
    return (a.sim.trajectory.x.row(2) - b.sim.trajectory.x.row(2)).cwiseAbs().maxCoeff();
  };
  PrecisionOptions tight_low;
  tight_low.residual_tolerance = 1e-16;
  PrecisionOptions tight_high = tight_low;
  tight_high.start_bits = 1024;
  const TwrRunResult tl = Saturated60(tight_low), th = Saturated60(tight_high);
  ASSERT_TRUE(tl.stable && th.stable) << tl.verdict << " / " << th.verdict;
  const double rounding = pitch_difference(tl, th);
  PrecisionOptions high;
  high.start_bits = 1024;
  const TwrRunResult hi = Saturated60(high);
  ASSERT_TRUE(hi.stable) << hi.verdict;
  const double tolerance = pitch_difference(low, hi);
  std::printf(
      "largest pitch difference, auto from 128 bits vs from 1024 bits: %.3e rad with the "
      "residual bound 1e-16, %.3e rad with 1e-12\n",
      rounding, tolerance);
  // Rounding: measured 4.3e-14 rad on this machine; 1e-11 leaves room for other libm and
  // compilers while a gain product rounded to double (K ~ 1e60 against x6) would fail it.
  EXPECT_LE(rounding, 1e-11);
  // The 1e-12 bound: measured 2.2e-9 rad (a P error of ~1e-12 relative, amplified by the
  // unwinding's gains); 1e-6 rad is still far below what the figures resolve.
  EXPECT_LE(tolerance, 1e-6);
}

TEST(SaturatedNfoc, NearAxisPolesMiscountedByTheSignFunctionDoNotStopTheRun) {
  // From 75 deg at 48 V (dt 2.5e-4 s), near t = 0.05 s (x6 about 1e96) the sign function
  // counts 5 stable Hamiltonian eigenvalues of 6 at two precisions in a row: the slow poles sit
  // within 7e-8 of the axis against ||H|| ~ 1e4, where its iteration barely moves them. A warm
  // Newton-Kleinman start reached the tolerance there, so more precision certifies the update;
  // the run used to stop at 0.05 s with "could not form a control".
  auto e = Saturated48();
  TwrRunOptions o;
  o.pitch_deg = 75.0;
  o.sim.dt = 2.5e-4;
  o.sim.duration = 0.07;
  const TwrRunResult r = e->Run(o);
  EXPECT_EQ(r.sim.status, RunStatus::kCompleted) << r.verdict;
  ASSERT_TRUE(r.metrics.peak_abs_x6.has_value());
  EXPECT_GT(r.metrics.peak_abs_x6->Log10Abs(), 100.0)
      << "past the state where the miscount happened";
}

TEST(SaturatedNfoc, APrecisionThatCannotCertifyStopsTheRunNamingTheState) {
  PrecisionOptions fixed;
  fixed.mode = PrecisionMode::kFixed;
  fixed.bits = 128;
  const TwrRunResult r = Saturated60(fixed);
  EXPECT_FALSE(r.stable);
  EXPECT_EQ(r.sim.status, RunStatus::kControlFailed);
  EXPECT_NE(r.sim.reason.find("precision_exhausted"), std::string::npos) << r.sim.reason;
  EXPECT_NE(r.sim.reason.find("x6 = "), std::string::npos) << r.sim.reason;
  EXPECT_NE(r.sim.reason.find("128 bits"), std::string::npos) << r.sim.reason;
}

}  // namespace
}  // namespace nfoc
