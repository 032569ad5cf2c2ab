#include "nfoc/twr/fall_certificate.hpp"

#include <cmath>
#include <functional>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "nfoc/error.hpp"
#include "nfoc/sim/simulate.hpp"
#include "nfoc/twr/parameters.hpp"
#include "nfoc/twr/scenario.hpp"
#include "nfoc/units.hpp"

namespace nfoc {
namespace {

// Where the 48 V NFOC run from 70.2 deg (dt 2.5e-4 s) stopped at the 16384-bit cap, 2.138 s in:
// theta_dot [rad/s], psi [rad], psi_dot [rad/s] (the run's own final state, an input here).
const Eigen::Vector3d kCapState(31.19751588508279, -2.135521546013573, -12.835478705385766);
constexpr double kLambda = 48.0;

const TwrModel& Ev3() {
  static const TwrModel model(Ev3Spec().Resolve());
  return model;
}

// The enclosure is the slow part: each certificate computed once per process.
const FallCertificate& CapCertificate() {
  static const FallCertificate c = CertifyFall(Ev3(), kLambda, kCapState, {});
  return c;
}
const FallCertificate& MirroredCertificate() {
  static const FallCertificate c = CertifyFall(Ev3(), kLambda, -kCapState, {});
  return c;
}

// Eq. (3) from z under the voltage history v(t) on both motors, the simulator's RK4 at 1 us (its
// error over 30 ms is far below the certificate's margins), to time t_end; returns z(t_end).
Eigen::Vector3d Follow(const Eigen::Vector3d& z, const std::function<double(double)>& v,
                       double t_end) {
  const double h = 1e-6;
  const long n = std::lround(t_end / h);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(TwrModel::kStates), u(TwrModel::kInputs);
  Eigen::VectorXd k1 = x, k2 = x, k3 = x, k4 = x, xs = x;  // Rk4Step's scratch, sized once
  x.segment<3>(1) = z;
  for (long k = 0; k < n; ++k) {
    u.setConstant(v(static_cast<double>(k) * h));  // held over the step
    Rk4Step(Ev3(), u, h, x, k1, k2, k3, k4, xs);
  }
  return x.segment<3>(1);
}

TEST(FallCertificate, EveryVoltageHistoryFromTheCapStateFalls) {
  const FallCertificate& c = CapCertificate();
  ASSERT_TRUE(c.falls) << c.why;
  // Passing 13 deg at 735 deg/s takes at least 18 ms even unaccelerated.
  EXPECT_GT(c.by_s, 0.015);
  EXPECT_LE(c.by_s, 0.03);
  EXPECT_EQ(c.steps, std::lround(c.by_s / FallCertificateOptions{}.step_s));
  EXPECT_NE(c.Describe(kLambda, 135.0).find("no |v| <= 48 V keeps |psi| <= 135 deg"),
            std::string::npos);

  // The claim is about every history: constant, bang-bang with random switches and random
  // levels must each be beyond 135 deg at by_s.
  const double limit = 135.0 * kDegToRad;
  std::vector<std::function<double(double)>> histories = {
      [](double) { return kLambda; }, [](double) { return -kLambda; }, [](double) { return 0.0; }};
  std::mt19937_64 rng(7);
  for (int i = 0; i < 40; ++i) {
    std::vector<double> levels(64);
    const bool bang = i % 2 == 0;
    std::uniform_real_distribution<double> u(-kLambda, kLambda);
    for (double& l : levels) l = bang ? (u(rng) > 0 ? kLambda : -kLambda) : u(rng);
    const double piece = std::uniform_real_distribution<double>(2.5e-4, 4e-3)(rng);
    histories.push_back([levels, piece](double t) {
      return levels[std::min<std::size_t>(levels.size() - 1, static_cast<std::size_t>(t / piece))];
    });
  }
  for (std::size_t i = 0; i < histories.size(); ++i) {
    const Eigen::Vector3d z = Follow(kCapState, histories[i], c.by_s);
    EXPECT_LT(z(1), -limit) << "history " << i << ": psi(" << c.by_s
                            << " s) = " << z(1) * kRadToDeg;
  }
}

TEST(FallCertificate, TheMirroredStateFallsTheOtherWay) {
  // Eq. (3) is odd in (theta_dot, psi, psi_dot, v): the enclosure must be too, to a step or two
  // of rounding.
  const FallCertificate& c = CapCertificate();
  const FallCertificate& m = MirroredCertificate();
  ASSERT_TRUE(m.falls) << m.why;
  EXPECT_LE(std::abs(m.steps - c.steps), 2);
}

TEST(FallCertificate, NoProofWhereSomeHistoryStaysWithinTheLimit) {
  // 10 deg, at rest: in 50 ms with the motors off the robot is nowhere near 135 deg, so a proof
  // of a fall within that horizon would be false.
  FallCertificateOptions o;
  ASSERT_EQ(o.horizon_s, 0.05);
  const Eigen::Vector3d upright(0.0, 10.0 * kDegToRad, 0.0);
  const Eigen::Vector3d z = Follow(
      upright, [](double) { return 0.0; }, o.horizon_s);
  ASSERT_LT(std::abs(z(1)), 135.0 * kDegToRad);
  const FallCertificate c = CertifyFall(Ev3(), kLambda, upright, o);
  EXPECT_FALSE(c.falls);
  EXPECT_FALSE(c.why.empty());
  EXPECT_NE(c.Describe(kLambda, 135.0).find("fall not proved"), std::string::npos);

  // The cap state within 5 ms: every history is still short of 135 deg then (the constant
  // +48 V one, for one), so the short horizon must not be enough either.
  o.horizon_s = 0.005;
  const Eigen::Vector3d soon = Follow(
      kCapState, [](double) { return kLambda; }, o.horizon_s);
  ASSERT_GT(soon(1), -135.0 * kDegToRad);
  const FallCertificate s = CertifyFall(Ev3(), kLambda, kCapState, o);
  EXPECT_FALSE(s.falls);
  EXPECT_NE(s.why.find("horizon"), std::string::npos) << s.why;
}

TEST(FallCertificate, ConcurrentCallsAgreeWithSerialOnes) {
  // Range searches certify their probes from worker threads; MPFI's state must not leak between
  // them.
  const FallCertificate& a = CapCertificate();
  const FallCertificate& b = MirroredCertificate();
  FallCertificate pa, pb;
  std::thread ta([&] { pa = CertifyFall(Ev3(), kLambda, kCapState, {}); });
  std::thread tb([&] { pb = CertifyFall(Ev3(), kLambda, -kCapState, {}); });
  ta.join();
  tb.join();
  EXPECT_EQ(pa.steps, a.steps);
  EXPECT_EQ(pb.steps, b.steps);
  EXPECT_EQ(pa.falls, a.falls);
  EXPECT_EQ(pb.falls, b.falls);
}

TEST(FallCertificate, BadInputNamesTheField) {
  const auto field = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const InputError& e) {
      return e.field();
    }
    return std::string("(no throw)");
  };
  EXPECT_EQ(field([] { CertifyFall(Ev3(), 0.0, kCapState, {}); }), "lambda");
  EXPECT_EQ(field([] { CertifyFall(Ev3(), INFINITY, kCapState, {}); }), "lambda");
  EXPECT_EQ(field([] { CertifyFall(Ev3(), kLambda, Eigen::Vector3d(NAN, 0, 0), {}); }), "z0");
  FallCertificateOptions o;
  o.horizon_s = 0.0;
  EXPECT_EQ(field([&] { CertifyFall(Ev3(), kLambda, kCapState, o); }), "horizon");
}

TEST(FallCertificate, ARunTheControllerStopsWhileFallingEndsAsAProvedFall) {
  // NFOC at 48 V in double precision only, from 125 deg falling at 735 deg/s: the windup leaves
  // double within milliseconds, and the robot is past saving by then.
  TwrScenario s;
  s.saturation_V = kLambda;
  s.precision.mode = PrecisionMode::kDouble;
  CareSummary why;
  auto e = TwrExperiment::Build(s, &why);
  ASSERT_TRUE(e) << why.BriefReport();
  TwrRunOptions o;
  o.pitch_deg = -125.0;
  o.pitch_rate_deg_s = -735.0;
  o.sim.dt = 1e-4;
  o.sim.duration = 1.0;
  o.sim.record = Record::kSummary;
  const TwrRunResult r = e->Run(o);
  ASSERT_EQ(r.sim.status, RunStatus::kControlFailed) << r.verdict;
  ASSERT_TRUE(r.fall);
  EXPECT_TRUE(r.fall->falls) << r.fall->why;
  EXPECT_FALSE(r.stable);
  EXPECT_EQ(r.verdict.rfind("unstable: falls: ", 0), 0u) << r.verdict;
  EXPECT_NE(r.verdict.find("could not form a control"), std::string::npos) << r.verdict;
  EXPECT_EQ(r.numerics().control_failures, 1);
  EXPECT_EQ(r.numerics().proved_falls, 1);

  // From 60 deg at rest the same controller stops at once, and the robot is recoverable there
  // (the 48 V range is above 60 deg): no proof, and the verdict keeps the solver's stop.
  o.pitch_deg = 60.0;
  o.pitch_rate_deg_s = 0.0;
  const TwrRunResult q = e->Run(o);
  ASSERT_EQ(q.sim.status, RunStatus::kControlFailed) << q.verdict;
  ASSERT_TRUE(q.fall);
  EXPECT_FALSE(q.fall->falls);
  EXPECT_EQ(q.verdict.rfind("unstable: stopped at", 0), 0u) << q.verdict;
  EXPECT_NE(q.verdict.find("fall not proved"), std::string::npos) << q.verdict;
  EXPECT_EQ(q.numerics().proved_falls, 0);
}

}  // namespace
}  // namespace nfoc
