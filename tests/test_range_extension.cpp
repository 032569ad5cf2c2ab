// The range extension (issue 15): a state that leaves double's range (the wound-up x6) is
// followed in scaled coordinates, exactly. ScaledValue, the simulator's rescaling on a plant
// whose answer is known in closed form, the saturated plant's scaled forms against its unscaled
// ones, the multiprecision CARE's weight exponents, and NFOC in scaled coordinates against NFOC
// where both can run.
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"
#include "nfoc/model/linear_plant.hpp"
#include "nfoc/model/saturation.hpp"
#include "nfoc/model/scaled_value.hpp"
#include "nfoc/riccati/care_multiprecision.hpp"
#include "nfoc/sim/simulate.hpp"
#include "nfoc/twr/scenario.hpp"

namespace nfoc {
namespace {

TEST(ScaledValue, FormatsAndComparesPastDoublesRange) {
  EXPECT_EQ(ScaledValue({1.5, 0}).Format(3), "1.500e+00");
  // 2^2000 = 1.14813e602 (log10 2 * 2000 = 602.0599...).
  EXPECT_EQ(ScaledValue({1.0, 2000}).Format(5), "1.14813e+602");
  EXPECT_EQ(ScaledValue({-1.0, 2000}).Format(2), "-1.15e+602");
  EXPECT_NEAR(ScaledValue({3.0, 2000}).Log10Abs(), std::log10(3.0) + 2000 * std::log10(2.0), 1e-12);
  // Below 1e-300 the digits come from the logarithm too: 9.99999996 rounds up to 10.000 at 3
  // digits, and the carry moves the exponent.
  EXPECT_EQ(ScaledValue({9.99999996e-302, 0}).Format(3), "1.000e-301");
  EXPECT_TRUE(ScaledValue::AbsLess({1e300, 0}, {1.0, 1000}));
  EXPECT_FALSE(ScaledValue::AbsLess({1.0, 1000}, {1e300, 0}));
  EXPECT_TRUE(ScaledValue::AbsLess({-1.0, 600}, {1.5, 600}));
  EXPECT_TRUE(ScaledValue::AbsLess({0.0, 0}, {1e-300, 0}));
  EXPECT_TRUE(std::isinf(ScaledValue({1.0, 2000}).ToDouble()));
  EXPECT_EQ(ScaledValue({0.75, 4}).ToDouble(), 12.0);
}

// x' = u, a scalar plant whose only state is the extended one; with @p rate_input, u is
// declared its input (ControlHold::kExtendedRate applies).
class Integrator1 final : public SdcPlant {
 public:
  explicit Integrator1(bool rate_input = false) : rate_input_(rate_input) {}
  Eigen::Index state_dim() const override { return 1; }
  Eigen::Index input_dim() const override { return 1; }
  void Factorise(const ConstVecRef&, MatRef A, MatRef B) const override {
    A(0, 0) = 0.0;
    B(0, 0) = 1.0;
  }
  void Dynamics(const ConstVecRef&, const ConstVecRef& u, VecRef xdot) const override {
    xdot(0) = u(0);
  }
  Eigen::Index extended_state() const override { return 0; }
  Eigen::Index extended_state_input() const override { return rate_input_ ? 0 : -1; }

 private:
  bool rate_input_;
};

// u = (f - 1) / dt x, f = first for the first `up` steps and then after: each held step
// multiplies x by f (RK4 of x' = u with u held is x + dt u). With first = 2, then = 1/2 and dt a
// power of two, x_k = 2^k exactly and then halves; in scaled coordinates u_s = c s, which is
// 2^-E u exactly.
class Multiply final : public Controller {
 public:
  Multiply(double dt, double first, long up, double then, bool follows = true)
      : first_((first - 1.0) / dt), then_((then - 1.0) / dt), up_(up), follows_(follows) {}
  Multiply(double dt, double f) : Multiply(dt, f, 0, f) {}
  Eigen::Index state_dim() const override { return 1; }
  Eigen::Index input_dim() const override { return 1; }
  std::string name() const override { return "multiply"; }
  bool Compute(const ConstVecRef& x, VecRef u) override {
    u(0) = (k_++ < up_ ? first_ : then_) * x(0);
    return true;
  }
  bool follows_scaled_state() const override { return follows_; }
  bool ComputeScaled(const ConstVecRef& s, int, VecRef u) override { return Compute(s, u); }
  void Reset() override { k_ = 0; }
  const Eigen::MatrixXd& gain() const override { return K_; }
  const CareSummary& last_summary() const override { return summary_; }

 private:
  double first_, then_;
  long up_, k_ = 0;
  bool follows_;
  Eigen::MatrixXd K_ = Eigen::MatrixXd::Zero(1, 1);
  CareSummary summary_;
};

TEST(RangeExtension, TheScaledRunIsTheExactUnscaledOneUpAndDown) {
  const Integrator1 plant;
  SimulationOptions o;
  o.dt = 0.25;  // a power of two, so c dt = 1 and -1/2 exactly
  o.duration = 0.25 * 5200;
  o.state_limit = std::numeric_limits<double>::max();
  Multiply c(o.dt, 2.0, 3000, 0.5);
  const SimulationResult r = Simulate(plant, c, Eigen::VectorXd::Ones(1), o);
  ASSERT_EQ(r.status, RunStatus::kCompleted) << r.reason;
  const Trajectory& tr = r.trajectory;
  ASSERT_EQ(tr.extended_state, 0);
  ASSERT_EQ(tr.exponent.size(), tr.size());
  // RK4 of x' = u with u held is x + dt u: x_k = 2^k up to step 3000, then 2^(6000 - k), down to
  // 2^800, below where the scaling returns to 0 (2^(384 + 512)).
  for (Eigen::Index k = 0; k < tr.size(); k += 37) {
    const long expected = k <= 3000 ? k : 6000 - k;
    const ScaledValue v = tr.StateAt(0, k);
    int e2 = 0;
    const double f = std::frexp(v.mantissa, &e2);
    EXPECT_EQ(f, 0.5) << "sample " << k;
    EXPECT_EQ(e2 - 1 + v.exponent, expected) << "sample " << k;
    EXPECT_EQ(tr.exponent(k) % kScaleStep, 0);
    EXPECT_LE(std::abs(tr.x(0, k)), kScaleUpAbove);
  }
  ASSERT_TRUE(r.peak_abs_extended);
  EXPECT_EQ(r.peak_abs_extended->ToDouble(), std::numeric_limits<double>::infinity());
  EXPECT_NEAR(r.peak_abs_extended->Log10Abs(), 3000 * std::log10(2.0), 1e-9);
  EXPECT_GE(r.max_exponent, 3000 - 1024);
  EXPECT_EQ(tr.exponent(tr.size() - 1), 0) << "back below 2^384 the run is unscaled again";
  EXPECT_EQ(tr.x(0, tr.size() - 1), std::ldexp(1.0, 800));
  // The input is scaled with the state: u = c x.
  EXPECT_EQ(tr.InputAt(0, 10).ToDouble(), 4.0 * 1024.0);

  // The summary record keeps the same exact peak.
  o.record = Record::kSummary;
  const SimulationResult s = Simulate(plant, c, Eigen::VectorXd::Ones(1), o);
  ASSERT_TRUE(s.peak_abs_extended);
  EXPECT_FALSE(ScaledValue::AbsLess(*s.peak_abs_extended, *r.peak_abs_extended));
  EXPECT_FALSE(ScaledValue::AbsLess(*r.peak_abs_extended, *s.peak_abs_extended));
  EXPECT_EQ(s.summary.last_exponent, 0);
}

TEST(RangeExtension, TheExtendedStepIsTheRelativeChangePerStepAcrossRescalings) {
  const Integrator1 plant;
  SimulationOptions o;
  o.dt = 0.25;
  o.duration = 0.25 * 5200;
  o.state_limit = std::numeric_limits<double>::max();
  // Doubling (a change of 1 a step, through the rescalings at 2^960 where the sample's exponent
  // moves by 512) and then halving (0.5): the largest is 1, exactly, and x never changes sign.
  for (const Record record : {Record::kTrajectory, Record::kSummary}) {
    o.record = record;
    Multiply c(o.dt, 2.0, 3000, 0.5);
    const SimulationResult r = Simulate(plant, c, Eigen::VectorXd::Ones(1), o);
    ASSERT_EQ(r.status, RunStatus::kCompleted) << r.reason;
    ASSERT_GT(r.max_exponent, 0);
    EXPECT_EQ(r.max_relative_extended_step, 1.0);
    EXPECT_EQ(r.extended_step_reversals, 0);
  }
  // x -> -2 x: a change of 3 (x + dt u rounds within an ulp of -2 x) and a reversal every step.
  o.record = Record::kSummary;
  o.duration = 0.25 * 100;
  Multiply flip(o.dt, -2.0);
  const SimulationResult r = Simulate(plant, flip, Eigen::VectorXd::Ones(1), o);
  ASSERT_EQ(r.status, RunStatus::kCompleted) << r.reason;
  EXPECT_NEAR(r.max_relative_extended_step, 3.0, 1e-12);
  EXPECT_EQ(r.extended_step_reversals, 100);
  // A plant without an extended state measures nothing, however much its state moves.
  const LinearPlant plain(Eigen::MatrixXd::Zero(1, 1), Eigen::MatrixXd::Ones(1, 1));
  const SimulationResult none = Simulate(plain, flip, Eigen::VectorXd::Ones(1), o);
  ASSERT_EQ(none.status, RunStatus::kCompleted) << none.reason;
  EXPECT_EQ(none.max_relative_extended_step, 0.0);
  EXPECT_EQ(none.extended_step_reversals, 0);
}

TEST(RangeExtension, ARateHeldInputFollowsTheExponentialTheHeldOneStepsPast) {
  const Integrator1 plant(true);
  SimulationOptions o;
  o.dt = 0.25;
  o.duration = 0.25 * 20;
  o.record = Record::kTrajectory;
  // u_k = (f - 1) / dt x_k. Held, x_k+1 = f x_k; held as a rate, x' = (f - 1) / dt x over the
  // step, whose RK4 factor is the quartic Taylor polynomial of exp(f - 1): 65/24 for f = 2
  // (exp(1) = 2.718), and 1.375 for f = -2, where the held input reverses x every step.
  const auto factor = [](double z) {
    return 1 + z + z * z / 2 + z * z * z / 6 + z * z * z * z / 24;
  };
  for (const double f : {2.0, -2.0}) {
    Multiply c(o.dt, f);
    o.hold = ControlHold::kControl;
    const SimulationResult held = Simulate(plant, c, Eigen::VectorXd::Ones(1), o);
    o.hold = ControlHold::kExtendedRate;
    const SimulationResult rate = Simulate(plant, c, Eigen::VectorXd::Ones(1), o);
    ASSERT_EQ(rate.status, RunStatus::kCompleted) << rate.reason;
    EXPECT_EQ(held.rate_held_steps, 0);
    EXPECT_EQ(rate.rate_held_steps, 20);
    // Relative 1e-13: 20 products of a factor each rounded within a few ulps.
    EXPECT_NEAR(held.trajectory.x(0, 20) / std::pow(f, 20), 1.0, 1e-13) << f;
    EXPECT_NEAR(rate.trajectory.x(0, 20) / std::pow(factor(f - 1.0), 20), 1.0, 1e-13) << f;
    EXPECT_EQ(rate.extended_step_reversals, 0) << f;
    EXPECT_EQ(held.extended_step_reversals, f < 0 ? 20 : 0) << f;
  }
  // Only RK4 without a period can hold a rate.
  o.integrator = Integrator::kAdaptive;
  std::string why;
  EXPECT_FALSE(o.IsValid(&why));
  EXPECT_EQ(why.rfind("hold", 0), 0u) << why;
  EXPECT_EQ(ParseControlHold("rate"), ControlHold::kExtendedRate);
  EXPECT_EQ(std::string(ToString(ControlHold::kControl)), "control");
  EXPECT_THROW(ParseControlHold("gain"), InputError);
}

TEST(RangeExtension, AControllerThatDoesNotFollowMeetsTheStateLimit) {
  const Integrator1 plant;
  SimulationOptions o;
  o.dt = 0.25;
  o.duration = 0.25 * 2000;
  o.state_limit = 1e300;
  Multiply c(o.dt, 2.0, 3000, 0.5, false);
  const SimulationResult r = Simulate(plant, c, Eigen::VectorXd::Ones(1), o);
  EXPECT_EQ(r.status, RunStatus::kDiverged);
  EXPECT_EQ(r.max_exponent, 0);
  EXPECT_NEAR(r.trajectory.x(0, r.trajectory.size() - 1), std::ldexp(1.0, 997), 0.0);
}

// The saturated TWR plant at 48 V.
struct Saturated {
  std::unique_ptr<TwrExperiment> e;
  Saturated() {
    TwrScenario s;
    s.saturation_V = kMaxonEc60Volts;
    CareSummary why;
    e = TwrExperiment::Build(s, &why);
    if (!e) throw std::runtime_error(why.BriefReport());
  }
};

TEST(RangeExtension, SaturatedPlantsScaledFormsAreItsUnscaledOnesTimesPowersOfTwo) {
  const Saturated sat;
  const SdcPlant& p = sat.e->plant();
  ASSERT_EQ(p.extended_state(), 5);
  constexpr int E = kScaleStep;
  for (double x6 : {1e200, -3e250, 5e160}) {
    Eigen::VectorXd x(6), s(6);
    x << 0.3, -2.0, 1.1, 0.7, 0.05, x6;
    s = x;
    s(5) = std::ldexp(x6, -E);
    const Eigen::VectorXd w = Eigen::VectorXd::Constant(1, 1e4 * x6);
    const Eigen::VectorXd ws = Eigen::VectorXd::Constant(1, std::ldexp(w(0), -E));
    Eigen::MatrixXd A(6, 6), B(6, 1), As(6, 6), Bs(6, 1);
    p.Factorise(x, A, B);
    p.FactoriseScaled(s, E, As, Bs);
    // D^-1 A D: x6's column times 2^E, the rest untouched; exact, a power of two.
    Eigen::MatrixXd expected = A;
    for (int i = 0; i < 6; ++i) expected(i, 5) = std::ldexp(A(i, 5), E);
    EXPECT_EQ(As, expected) << "x6 = " << x6;
    EXPECT_EQ(Bs, B);
    Eigen::VectorXd f(6), fs(6);
    p.Dynamics(x, w, f);
    p.DynamicsScaled(s, E, ws, fs);
    EXPECT_EQ(fs.head(5), f.head(5));
    EXPECT_EQ(fs(5), std::ldexp(f(5), -E));
    // The SDC form holds in the scaled coordinates: A_s s + B_s w_s = s'.
    EXPECT_LE(((As * s + Bs * ws) - fs).cwiseAbs().maxCoeff(), 1e-12 * fs.cwiseAbs().maxCoeff());
    Eigen::VectorXd v(2), vs(2);
    p.PhysicalInput(x, w, v);
    p.PhysicalInputScaled(s, E, ws, vs);
    EXPECT_EQ(v, vs);
  }
}

TEST(RangeExtension, WeightExponentsSolveTheScaledProblemAndCarryTheWarmStart) {
  // A 2-state problem whose weight on x1 is scaled by 2^-2d, solved two ways: the exponents, and
  // the scaled Q written out in double (representable for these d).
  Eigen::MatrixXd A(2, 2), B(2, 1), Q(2, 2), R(1, 1);
  A << 0.5, 1.0, 0.0, -1.0;
  B << 0.0, 1.0;
  Q << 2.0, 0.3, 0.3, 1.0;
  R << 0.5;
  // 768 bits: the certificate needs the residual below Q's smallest eigenvalue, 2^-400 here.
  MultiprecisionCareOptions o;
  o.bits = 768;
  for (int d : {-40, -200}) {
    MultiprecisionCareSolver with(2, 1), written(2, 1);
    Eigen::VectorXi q(2);
    q << d, 0;
    Eigen::MatrixXd Qs = Q;
    Qs(0, 0) = std::ldexp(Q(0, 0), 2 * d);
    Qs(0, 1) = Qs(1, 0) = std::ldexp(Q(0, 1), d);
    ASSERT_TRUE(with.Solve(A, B, Q, R, o, q).IsUsable()) << with.last_summary().message;
    ASSERT_TRUE(written.Solve(A, B, Qs, R, o).IsUsable()) << written.last_summary().message;
    // Both solved to the rounding level at 768 bits and rounded once: the same doubles to a few
    // ulps.
    for (Eigen::Index i = 0; i < 4; ++i)
      EXPECT_NEAR(with.P()(i), written.P()(i), 4e-16 * std::abs(written.P()(i)) + 1e-300)
          << "d = " << d;
  }
  // The warm start moves with the exponents: solved at q = (0, 0), then at (-30, 0) it starts
  // from D P D, which is the solution there when A and B change by the matching similarity.
  MultiprecisionCareSolver solver(2, 1);
  ASSERT_TRUE(solver.Solve(A, B, Q, R, o).IsUsable());
  Eigen::MatrixXd As = A, Bs = B;
  As(0, 1) = std::ldexp(A(0, 1), 30);  // D^-1 A D with D = diag(2^-30, 1)
  Eigen::VectorXi q(2);
  q << -30, 0;
  const MultiprecisionCareSummary& s = solver.Solve(As, Bs, Q, R, o, q);
  ASSERT_TRUE(s.IsUsable()) << s.message;
  EXPECT_TRUE(s.warm_started);
  EXPECT_LE(s.newton_steps, 3) << "the carried start is the solution already";
  EXPECT_THROW(solver.Solve(A, B, Q, R, o, Eigen::VectorXi::Zero(3)), InputError);
}

TEST(RangeExtension, NfocInScaledCoordinatesGivesTheUnscaledControl) {
  // At x6 = 1e200 both can run: the unscaled update in MPFR (double cannot certify it) and the
  // scaled one at E = 512. u_s 2^E must be u: the same frozen problem up to an exact congruence,
  // both certified to a relative residual of 1e-12, so the controls agree to about 1e-10.
  const Saturated a, b;
  auto* unscaled = dynamic_cast<NfocController*>(&a.e->controller());
  auto* scaled = dynamic_cast<NfocController*>(&b.e->controller());
  ASSERT_TRUE(unscaled && scaled);
  EXPECT_TRUE(scaled->follows_scaled_state());
  // From cold the sign function miscounts the slow poles at x6 = 1e200, so both walk x6 up by
  // factors of 3 from 100, warm-started as in a run; `scaled` in scaled coordinates past 1e150.
  Eigen::VectorXd x(6);
  x << 0.4, 20.0, 1.3, -1.5, 0.02, 0.0;
  Eigen::VectorXd s = x;
  Eigen::VectorXd u(1), us(1);
  for (double x6 = 100.0; x6 < 1e200; x6 *= 3.0) {
    x(5) = x6;
    ASSERT_TRUE(unscaled->Compute(x, u))
        << "x6 = " << x6 << ": " << unscaled->last_summary().BriefReport();
    const bool past = x6 > 1e150;
    s(5) = past ? std::ldexp(x6, -kScaleStep) : x6;
    ASSERT_TRUE(scaled->ComputeScaled(s, past ? kScaleStep : 0, us))
        << "x6 = " << x6 << ": " << scaled->last_summary().BriefReport();
  }
  x(5) = 1e200;
  s(5) = std::ldexp(x(5), -kScaleStep);
  ASSERT_TRUE(unscaled->Compute(x, u)) << unscaled->last_summary().BriefReport();
  ASSERT_TRUE(scaled->ComputeScaled(s, kScaleStep, us)) << scaled->last_summary().BriefReport();
  EXPECT_EQ(scaled->last_summary().origin, CareOrigin::kMultiprecision);
  const double back = std::ldexp(us(0), kScaleStep);
  EXPECT_NEAR(back / u(0), 1.0, 1e-10) << u(0) << " vs " << back;

  // A double-only controller does not follow; Q_c's energy reading gives x6 no weight there.
  PrecisionOptions dbl;
  dbl.mode = PrecisionMode::kDouble;
  unscaled->set_precision(dbl);
  EXPECT_FALSE(unscaled->follows_scaled_state());
  TwrScenario energy;
  energy.saturation_V = kMaxonEc60Volts;
  energy.qc = QcReading::kEnergy;
  CareSummary why;
  auto e = TwrExperiment::Build(energy, &why);
  ASSERT_TRUE(e) << why.BriefReport();
  EXPECT_FALSE(e->controller().ComputeScaled(s, kScaleStep, us));
  EXPECT_NE(e->controller().last_summary().message.find("no weight"), std::string::npos)
      << e->controller().last_summary().message;
}

}  // namespace
}  // namespace nfoc
