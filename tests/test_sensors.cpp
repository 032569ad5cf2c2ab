// The EV3 sensor and drive models on hand-computed cases, the gyro estimator's bias on a still
// robot, and the sensed closed loop: LOC at 4 ms balances on what the brick measures, and a seed
// gives the same run every time.
#include <cmath>
#include <numbers>
#include <string>

#include <gtest/gtest.h>

#include "nfoc/control/lqr.hpp"
#include "nfoc/error.hpp"
#include "nfoc/twr/config.hpp"
#include "nfoc/twr/ev3_sensors.hpp"
#include "nfoc/twr/scenario.hpp"
#include "nfoc/twr/sensed_controller.hpp"

namespace nfoc {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

GyroParams NoiselessGyro() {
  GyroParams g;
  g.bias_rad_s = 0.0;
  g.bias_walk_rad_s_sqrt_s = 0.0;
  g.noise_rad_s = 0.0;
  return g;
}

// Readings are whole multiples of a step: compared to a small fraction of that step.
constexpr double kStepTol = 1e-12;

TEST(Ev3Gyro, SaturatesAtItsRange) {
  Ev3Gyro gyro(NoiselessGyro(), 1);
  EXPECT_NEAR(gyro.Read(1516.0 * kDeg, 0.004), 440.0 * kDeg, kStepTol);
  EXPECT_NEAR(gyro.Read(-1516.0 * kDeg, 0.004), -440.0 * kDeg, kStepTol);
  EXPECT_NEAR(gyro.Read(439.2 * kDeg, 0.004), 439.0 * kDeg, kStepTol);
}

TEST(Ev3Gyro, RoundsToOneDegreePerSecond) {
  Ev3Gyro gyro(NoiselessGyro(), 1);
  EXPECT_NEAR(gyro.Read(100.4 * kDeg, 0.004), 100.0 * kDeg, kStepTol);
  EXPECT_NEAR(gyro.Read(100.6 * kDeg, 0.004), 101.0 * kDeg, kStepTol);
  EXPECT_NEAR(gyro.Read(-0.4 * kDeg, 0.004), 0.0, kStepTol);
  EXPECT_NEAR(gyro.Read(-2.7 * kDeg, 0.004), -3.0 * kDeg, kStepTol);
}

TEST(Ev3Gyro, AddsItsBiasBeforeSaturationAndRounding) {
  GyroParams g = NoiselessGyro();
  g.bias_rad_s = 2.3 * kDeg;
  Ev3Gyro gyro(g, 1);
  EXPECT_NEAR(gyro.Read(10.0 * kDeg, 0.004), 12.0 * kDeg, kStepTol);      // 12.3 -> 12
  EXPECT_NEAR(gyro.Read(0.0, 0.004), 2.0 * kDeg, kStepTol);               // 2.3 -> 2
  EXPECT_NEAR(gyro.Read(439.0 * kDeg, 0.004), 440.0 * kDeg, kStepTol);    // 441.3 saturates
  EXPECT_NEAR(gyro.Read(-441.0 * kDeg, 0.004), -439.0 * kDeg, kStepTol);  // -438.7 -> -439
  EXPECT_DOUBLE_EQ(gyro.bias_rad_s(), 2.3 * kDeg);                        // no walk: the bias stays
}

TEST(Ev3Gyro, BiasWalksAndNoiseIsSeeded) {
  GyroParams g;  // EV3 defaults: bias, walk and noise all on
  Ev3Gyro a(g, 7), b(g, 7), c(g, 8);
  bool differs = false;
  for (int k = 0; k < 1000; ++k) {
    const double ra = a.Read(0.1, 0.004), rb = b.Read(0.1, 0.004), rc = c.Read(0.1, 0.004);
    EXPECT_EQ(ra, rb) << "same seed, reading " << k;
    differs = differs || ra != rc;
  }
  EXPECT_TRUE(differs) << "another seed gave the same 1000 readings";
  EXPECT_NE(a.bias_rad_s(), g.bias_rad_s) << "the bias did not walk";
  a.Reset(8);
  EXPECT_EQ(a.bias_rad_s(), g.bias_rad_s);
  Ev3Gyro d(g, 8);
  for (int k = 0; k < 10; ++k) EXPECT_EQ(a.Read(0.1, 0.004), d.Read(0.1, 0.004));
}

TEST(Ev3Encoder, CountsWholeDegreesByFloor) {
  Ev3Encoder enc(EncoderParams{});
  EXPECT_NEAR(enc.step_rad(), kDeg, 1e-15);
  EXPECT_NEAR(enc.Read(10.5 * kDeg), 10.0 * kDeg, kStepTol);
  EXPECT_NEAR(enc.Read(10.99 * kDeg), 10.0 * kDeg, kStepTol);
  EXPECT_NEAR(enc.Read(-0.5 * kDeg), -1.0 * kDeg, kStepTol);
  EXPECT_NEAR(enc.Read(725.2 * kDeg), 725.0 * kDeg, kStepTol);
  Ev3Encoder coarse(EncoderParams{4.0});  // 90 deg a count
  EXPECT_NEAR(coarse.Read(100.0 * kDeg), 90.0 * kDeg, kStepTol);
  EXPECT_NEAR(coarse.Read(-10.0 * kDeg), -90.0 * kDeg, kStepTol);
}

// Voltages are duty / 100 * 8.3 with a whole duty: compared to 1e-12 V.
TEST(Ev3Drive, QuantisesTheDutyOfTheBattery) {
  Ev3Drive drive(DriveParams{});
  EXPECT_DOUBLE_EQ(drive.Duty(4.0), 48.0);  // 48.19 % -> 48 %
  EXPECT_NEAR(drive.Apply(4.0), 0.48 * 8.3, 1e-12);
  EXPECT_NEAR(drive.Apply(-4.0), -0.48 * 8.3, 1e-12);
  EXPECT_DOUBLE_EQ(drive.Duty(0.04), 0.0);  // 0.48 % -> 0
  EXPECT_DOUBLE_EQ(drive.Duty(0.05), 1.0);  // 0.60 % -> 1 %
}

TEST(Ev3Drive, ClipsAtTheBatteryWhateverTheCommand) {
  Ev3Drive drive(DriveParams{});
  EXPECT_NEAR(drive.Apply(48.0), 8.3, 1e-12);
  EXPECT_NEAR(drive.Apply(-1e9), -8.3, 1e-12);
  DriveParams tired;
  tired.battery_V = 6.5;
  Ev3Drive weak(tired);
  EXPECT_NEAR(weak.Apply(8.3), 6.5, 1e-12);
  EXPECT_NEAR(weak.Apply(3.25), 3.25, 1e-12);  // exactly 50 %
  EXPECT_TRUE(std::isnan(drive.Apply(std::nan(""))));
}

TEST(Ev3Drive, DeadBandDrivesNothing) {
  DriveParams p;
  p.dead_band_percent = 5.0;
  Ev3Drive drive(p);
  EXPECT_DOUBLE_EQ(drive.Apply(0.3), 0.0);              // 3.6 % -> 4 %, inside the band
  EXPECT_NEAR(drive.Apply(0.5), 0.06 * 8.3, 1e-12);     // 6.0 % -> 6 %
  EXPECT_NEAR(drive.Apply(-0.42), -0.05 * 8.3, 1e-12);  // 5.06 % -> 5 %: at the edge, driven
}

void ExpectInvalid(const Ev3SensorParams& p, const std::string& field) {
  std::string why;
  EXPECT_FALSE(p.IsValid(&why));
  EXPECT_EQ(why.rfind(field + ": ", 0), 0u) << why;
  try {
    p.Validate();
    ADD_FAILURE() << "no InputError for " << field;
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), field);
  }
}

TEST(Ev3SensorParams, BadFieldsAreNamed) {
  EXPECT_TRUE(Ev3SensorParams{}.IsValid(nullptr));
  Ev3SensorParams p;
  p.gyro.range_rad_s = 0.0;
  ExpectInvalid(p, "sensors.gyro_range_deg_s");
  p = {};
  p.gyro.range_rad_s = -1.0;
  ExpectInvalid(p, "sensors.gyro_range_deg_s");
  p = {};
  p.gyro.noise_rad_s = -0.1;
  ExpectInvalid(p, "sensors.gyro_noise_deg_s");
  p = {};
  p.gyro.bias_walk_rad_s_sqrt_s = -0.1;
  ExpectInvalid(p, "sensors.gyro_bias_walk_deg_s_sqrt_s");
  p = {};
  p.drive.battery_V = 0.0;
  ExpectInvalid(p, "sensors.battery_V");
  p.drive.battery_V = 20.5;
  ExpectInvalid(p, "sensors.battery_V");
  p.drive.battery_V = 20.0;
  EXPECT_TRUE(p.IsValid(nullptr));
  p.encoder.counts_per_turn = 0.5;
  ExpectInvalid(p, "sensors.encoder_counts_per_turn");
  EXPECT_THROW(Ev3Drive(DriveParams{-1.0, 1.0, 0.0}), InputError);
}

TEST(SensorsConfig, ReadsTheSensorsTableAndNamesBadKeys) {
  const TwrConfig cfg = ParseTwrConfig(
      "[sensors]\ngyro_range_deg_s = 2000\nbattery_V = 6.5\ngyro_noise_deg_s = 0\n", "t.toml", {});
  EXPECT_NEAR(cfg.sensors.gyro.range_rad_s, 2000.0 * kDeg, 1e-12);
  EXPECT_EQ(cfg.sensors.drive.battery_V, 6.5);
  EXPECT_EQ(cfg.sensors.gyro.noise_rad_s, 0.0);
  EXPECT_EQ(cfg.sensors.encoder.counts_per_turn, 360.0);  // left out: the default
  auto field_of = [](const std::string& text) {
    try {
      ParseTwrConfig(text, "t.toml", {});
    } catch (const InputError& e) {
      return e.field();
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(field_of("[sensors]\ngyro_range_deg_s = 0\n"), "sensors.gyro_range_deg_s");
  EXPECT_EQ(field_of("[sensors]\ngyro_noise_deg_s = -1\n"), "sensors.gyro_noise_deg_s");
  EXPECT_EQ(field_of("[sensors]\nbattery_V = 21\n"), "sensors.battery_V");
  EXPECT_EQ(field_of("[sensors]\nbattery = 8\n"), "sensors.battery");
  EXPECT_EQ(field_of("[sensors]\nbattery_V = \"8\"\n"), "sensors.battery_V");
}

// The bias from a one-second calibration at 4 ms (250 readings) of the default gyro (bias
// 0.5 deg/s, noise 0.5 deg/s, walk off): the noise's standard error is 0.5 / sqrt(250) =
// 0.032 deg/s, and with a noise of half a step the rounding biases the mean by under 0.01 deg/s.
// The tolerance, 0.15 deg/s, is four and a half standard errors.
TEST(GyroEstimator, BiasFromCalibrationConvergesOnAStillRobot) {
  GyroParams g;
  g.bias_walk_rad_s_sqrt_s = 0.0;
  const double T = 0.004;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    Ev3Gyro gyro(g, seed);
    GyroEstimator est(GyroEstimatorOptions{}, T);
    for (int k = 0; k < 250; ++k) est.Calibrate(gyro.Read(0.0, T));
    EXPECT_NEAR(est.bias_rad_s(), g.bias_rad_s, 0.15 * kDeg) << "seed " << seed;
    // Then 10 s still: the pitch drifts by the bias error times the time at most (plus the
    // noise's random walk, 0.5 deg/s * 4 ms * sqrt(2500) = 0.1 deg).
    est.Start(0.0);
    Eigen::Vector4d x4;
    for (int k = 0; k < 2500; ++k) est.Update(gyro.Read(0.0, T), 0.0, x4);
    EXPECT_LT(std::abs(x4(2)), 1.6 * kDeg + 0.3 * kDeg) << "seed " << seed;
  }
}

// Tracking alone (no calibration), time constant 1 s, 20 s still: the start error 0.5 deg/s
// decays by exp(-20); the low-pass leaves a noise std of 0.5 * sqrt(a / (2 - a)) = 0.022 deg/s
// (a = 0.004), so 0.15 deg/s is again several standard deviations.
TEST(GyroEstimator, BiasTrackingConvergesOnAStillRobot) {
  GyroParams g;
  g.bias_walk_rad_s_sqrt_s = 0.0;
  GyroEstimatorOptions o;
  o.calibration_s = 0.0;
  o.bias_time_constant_s = 1.0;
  const double T = 0.004;
  Ev3Gyro gyro(g, 5);
  GyroEstimator est(o, T);
  est.Start(0.0);
  Eigen::Vector4d x4;
  est.Update(gyro.Read(0.0, T), 0.0, x4);
  EXPECT_EQ(est.bias_rad_s(), 0.0);
  for (int k = 0; k < 5000; ++k) est.Update(gyro.Read(0.0, T), 0.0, x4);
  EXPECT_NEAR(est.bias_rad_s(), g.bias_rad_s, 0.15 * kDeg);
}

// Without noise the rounding hides a bias under half a step: the quantised reading of a still
// robot is 0, so the estimate is 0 and the pitch drifts at the true 0.3 deg/s.
TEST(GyroEstimator, NoiselessRoundingHidesASubStepBias) {
  GyroParams g = NoiselessGyro();
  g.bias_rad_s = 0.3 * kDeg;
  Ev3Gyro gyro(g, 1);
  GyroEstimator est(GyroEstimatorOptions{}, 0.004);
  for (int k = 0; k < 250; ++k) est.Calibrate(gyro.Read(0.0, 0.004));
  EXPECT_EQ(est.bias_rad_s(), 0.0);
}

TEST(GyroEstimator, WheelAngleIsEncoderPlusPitchAndItsRateTheDifference) {
  GyroEstimatorOptions o;
  o.calibration_s = 0.0;
  o.wheel_rate_time_constant_s = 0.0;
  GyroEstimator est(o, 0.01);
  est.Start(0.1);
  Eigen::Vector4d x4;
  est.Update(0.0, 0.2, x4);
  EXPECT_DOUBLE_EQ(x4(0), 0.3);
  EXPECT_DOUBLE_EQ(x4(1), 0.0);
  EXPECT_DOUBLE_EQ(x4(2), 0.1);
  est.Update(2.0, 0.25, x4);  // trapezoid: psi += 0.01 * (0 + 2) / 2
  EXPECT_NEAR(x4(2), 0.11, 1e-15);
  EXPECT_NEAR(x4(0), 0.36, 1e-15);
  EXPECT_NEAR(x4(1), 6.0, 1e-12);  // (0.36 - 0.3) / 0.01
  EXPECT_EQ(x4(3), 2.0);
}

TEST(GyroEstimator, BadOptionsAreNamed) {
  GyroEstimatorOptions o;
  o.bias_time_constant_s = -1.0;
  try {
    GyroEstimator est(o, 0.004);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "bias_time_constant_s");
  }
  EXPECT_THROW(GyroEstimator(GyroEstimatorOptions{}, 0.0), InputError);
}

struct LoopRun {
  TwrRunResult r;
  EstimationStats stats;
};

LoopRun RunSensed(ControllerKind kind, double pitch_deg, std::uint64_t seed,
                  EstimatorKind estimator = EstimatorKind::kGyro,
                  const SensorLoopOptions& options = {}) {
  TwrScenario s;
  s.controller = kind;
  s.saturation_V.reset();
  std::unique_ptr<TwrExperiment> e = TwrExperiment::Build(s, nullptr);
  EXPECT_TRUE(e);
  SensorLoopOptions lo = options;
  lo.estimator = estimator;
  lo.period_s = 0.004;
  SensedController loop(e->controller(), lo, seed, &e->design_plant());
  TwrRunOptions run;
  run.pitch_deg = pitch_deg;
  run.sim.control_period = 0.004;
  run.sim.duration = 10.0;
  run.sim.record = Record::kSummary;
  LoopRun out{RunTwr(e->plant(), loop, run), {}};
  out.stats = loop.stats();
  return out;
}

// On the EV3's sensors the robot balances in a small limit cycle: one encoder count in 4 ms is
// 250 deg/s of wheel rate, which LOC's wheel-rate gain turns into volts. The paper's criterion,
// made for noiseless runs, asks |psi_dot| < 5 deg/s at the end and rejects most seeds; this test
// holds the run to the rest of it (10 s, |psi| never above 135 deg, |psi| < 1 deg at the end)
// and bounds the end rate by 150 deg/s, above the cycle's 30-90 deg/s and far below a fall.
TEST(SensedController, LocAtFourMillisecondsBalancesOnTheEv3Sensors) {
  for (std::uint64_t seed : {42u, 1u, 2u}) {
    const LoopRun a = RunSensed(ControllerKind::kLoc, 5.0, seed);
    EXPECT_EQ(a.r.sim.status, RunStatus::kCompleted) << a.r.verdict;
    EXPECT_LT(a.r.metrics.peak_pitch_deg, 5.0 + 1e-9) << "seed " << seed;
    EXPECT_LT(std::abs(a.r.metrics.final_state(2)), 1.0 * kDeg) << a.r.verdict;
    EXPECT_LT(std::abs(a.r.metrics.final_state(3)), 150.0 * kDeg) << a.r.verdict;
  }
  // With the exact state, the drive's 1 % steps and clip alone still meet the paper's criterion.
  const LoopRun exact = RunSensed(ControllerKind::kLoc, 5.0, 42, EstimatorKind::kExact);
  EXPECT_TRUE(exact.r.stable) << exact.r.verdict;
  const LoopRun a = RunSensed(ControllerKind::kLoc, 5.0, 42);
  EXPECT_LE(a.r.metrics.peak_voltage_V, 8.3 + 1e-12);  // the drive's clip
  EXPECT_EQ(a.stats.samples, 2501);
  // Calibrated bias and a 4 ms loop: the pitch estimate stays within a degree of the truth
  // over 10 s (the bias error of the test above, 0.15 deg/s, would give 1.5 deg at most).
  EXPECT_LT(a.stats.peak_abs_pitch_error_rad, 1.5 * kDeg);
  EXPECT_GT(a.stats.peak_abs_pitch_error_rad, 0.0);
}

TEST(SensedController, ASeedGivesTheSameRunAndAnotherSeedAnother) {
  const LoopRun a = RunSensed(ControllerKind::kLoc, 5.0, 42);
  const LoopRun b = RunSensed(ControllerKind::kLoc, 5.0, 42);
  const LoopRun c = RunSensed(ControllerKind::kLoc, 5.0, 43);
  EXPECT_EQ(a.r.metrics.final_state, b.r.metrics.final_state);
  EXPECT_EQ(a.r.metrics.peak_voltage_V, b.r.metrics.peak_voltage_V);
  EXPECT_EQ(a.stats.sum_sq_pitch_error, b.stats.sum_sq_pitch_error);
  EXPECT_NE(a.r.metrics.final_state, c.r.metrics.final_state);
}

// On the saturation-augmented design x6 is the controller's own integrator: the sensed loop
// hands it on and estimates x1..x4 only; the plant applies phi(x6) <= lambda itself.
TEST(SensedController, RunsTheSaturationAugmentedDesignWithXSixAsItsOwn) {
  TwrScenario s;
  s.controller = ControllerKind::kLoc;
  s.saturation_V = 8.3;
  s.saturation_model = SaturationModel::kAugmented;
  std::unique_ptr<TwrExperiment> e = TwrExperiment::Build(s, nullptr);
  ASSERT_TRUE(e);
  SensorLoopOptions lo;
  lo.period_s = 0.004;
  SensedController loop(e->controller(), lo, 42);
  TwrRunOptions run;
  run.pitch_deg = 5.0;
  run.sim.control_period = 0.004;
  run.sim.duration = 10.0;
  run.sim.record = Record::kSummary;
  const TwrRunResult r = RunTwr(e->plant(), loop, run);
  EXPECT_EQ(r.sim.status, RunStatus::kCompleted) << r.verdict;
  EXPECT_LT(std::abs(r.metrics.final_state(2)), 1.0 * kDeg) << r.verdict;
  EXPECT_LE(r.metrics.peak_voltage_V, 8.3 + 1e-12);
  EXPECT_EQ(loop.last_estimate().size(), 6);
}

TEST(SensedController, RefusesAControllerOfAnotherRobot) {
  CareSummary ok;
  LinearController three(Eigen::MatrixXd::Zero(1, 3), ok, "three");
  try {
    SensedController loop(three, SensorLoopOptions{}, 1);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "sensors");
  }
  // The EKF predicts with the design robot's model: without one it has nothing to run.
  TwrScenario s;
  s.controller = ControllerKind::kLoc;
  s.saturation_V.reset();
  std::unique_ptr<TwrExperiment> e = TwrExperiment::Build(s, nullptr);
  ASSERT_TRUE(e);
  SensorLoopOptions lo;
  lo.estimator = EstimatorKind::kEkf;
  try {
    SensedController loop(e->controller(), lo, 1);
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "estimator");
  }
}

// The EKF on a seeded noisy EV3 run (gyro noise, bias walk, 1 deg/s and 1 deg steps, the
// drive's 1 % duty) of LOC from 10 deg in a 4 ms loop. Bound: the pitch error's peak below
// 0.5 deg and its RMS below 0.2 deg over 10 s, for three seeds; about twice what was measured
// (`nfoc simulate --controller loc --pitch 10 --period 0.004 --sensors ev3 --seed 1..5`: peak
// 0.16-0.21 deg, RMS 0.05-0.10 deg), so that a filter twice as bad still passes and one that
// drifts (the gyro estimator's 1 deg) does not.
TEST(Ev3Ekf, PitchErrorStaysBelowHalfADegreeOnASeededNoisyRun) {
  for (std::uint64_t seed : {42u, 1u, 2u}) {
    const LoopRun a = RunSensed(ControllerKind::kLoc, 10.0, seed, EstimatorKind::kEkf);
    EXPECT_EQ(a.r.sim.status, RunStatus::kCompleted) << a.r.verdict;
    EXPECT_EQ(a.stats.samples, 2501);
    EXPECT_LT(a.stats.peak_abs_pitch_error_rad, 0.5 * kDeg) << "seed " << seed;
    EXPECT_LT(a.stats.rms_pitch_error_rad(), 0.2 * kDeg) << "seed " << seed;
    EXPECT_GT(a.stats.peak_abs_pitch_error_rad, 0.0);
    EXPECT_LT(std::abs(a.r.metrics.final_state(2)), 1.0 * kDeg) << a.r.verdict;
  }
}

// Without a calibration the bias is observable only through the model: the encoder's wheel
// and the integrated rate disagree while it is wrong. A still robot (balanced at the origin)
// with a 0.5 deg/s bias and no walk: after 10 s the pitch error stays within a degree (the
// uncorrected bias alone would leave 5 deg).
TEST(Ev3Ekf, LearnsAnUncalibratedBiasThroughTheModel) {
  SensorLoopOptions lo;
  lo.ekf.calibration_s = 0.0;
  lo.params.gyro.bias_walk_rad_s_sqrt_s = 0.0;
  const LoopRun a = RunSensed(ControllerKind::kLoc, 0.0, 7, EstimatorKind::kEkf, lo);
  EXPECT_EQ(a.r.sim.status, RunStatus::kCompleted) << a.r.verdict;
  EXPECT_LT(a.stats.peak_abs_pitch_error_rad, 1.0 * kDeg);
  lo.estimator = EstimatorKind::kGyro;
  GyroEstimatorOptions none;
  none.calibration_s = 0.0;
  lo.gyro_estimator = none;
  const LoopRun g = RunSensed(ControllerKind::kLoc, 0.0, 7, EstimatorKind::kGyro, lo);
  EXPECT_GT(g.stats.peak_abs_pitch_error_rad, 2.0 * kDeg);  // the integrated bias
}

}  // namespace
}  // namespace nfoc
