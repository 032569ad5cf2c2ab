#pragma once
// The controller as it runs on the brick: it sees the gyro and the encoders, not the state.
// SensedController wraps any TWR controller whose input is the two motor voltages. At each
// Compute() (one control sample) it reads the true state, forms the sensor readings, runs an
// estimator, calls the inner controller on the estimate and passes its command through the
// drive model.
//
// Two kinds of inner controller:
// - five states, two voltages (LOC, NFOC without a limit or with --saturation-model clip): the
//   command goes through the drive model;
// - the saturation-augmented robot, six states and the one input w = x6' (Eq. 16): x6 is the
//   controller's own integrator on the brick, so it is handed on as it is, and the motors see
//   phi(x6), which the plant applies itself. The drive's duty rounding and dead band are not
//   modelled on this path; its clip at +-battery_V holds as long as lambda <= battery_V
//   (|phi| < lambda), which TwrScenario::Validate requires.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "nfoc/control/controller.hpp"
#include "nfoc/model/plant.hpp"
#include "nfoc/twr/ev3_sensors.hpp"

namespace nfoc {

enum class SensorSet {
  kIdeal,  ///< the readings are the state and the drive passes the command through
  kEv3,    ///< Ev3Gyro, Ev3Encoder, Ev3Drive
};
SensorSet ParseSensorSet(std::string_view name);  ///< "ideal" or "ev3"; InputError("sensors")
const char* ToString(SensorSet set);

enum class EstimatorKind {
  kExact,  ///< the controller sees the true state (the readings are formed but unused)
  kGyro,   ///< GyroEstimator
  kEkf,    ///< Ev3Ekf
};
/// "exact", "gyro" or "ekf"; InputError("estimator").
EstimatorKind ParseEstimator(std::string_view name);
const char* ToString(EstimatorKind kind);

struct GyroEstimatorOptions {
  /// Before t = 0 the robot is held still at its initial pitch for this long and the mean gyro
  /// reading over those samples is the bias estimate [s]; 0: the bias estimate starts at 0.
  double calibration_s = 1.0;
  /// During the run the bias estimate follows the gyro reading through a first-order low-pass
  /// of this time constant (NXTway-GS's offset tracking; a balancing robot's mean pitch rate is
  /// zero) [s]; 0: no tracking.
  double bias_time_constant_s = 0.0;
  /// The differenced wheel rate goes through a first-order low-pass of this time constant [s];
  /// 0: the raw difference. Off by default: LOC's wheel-rate gain outweighs the back-EMF, so the
  /// wheel's fast mode is stable only with prompt rate feedback (10 ms of lag already loses the
  /// unlimited loop), though a count in 4 ms is 4.4 rad/s of rate noise.
  double wheel_rate_time_constant_s = 0.0;

  /// False with "<field>: <why>" in @p why for a negative or non-finite field.
  bool IsValid(std::string* why) const;
  /// @throws InputError(field, why) for what IsValid reports.
  void Validate() const;
};

/// Pitch from the integrated gyro rate (trapezoid) minus the bias estimate, starting from the
/// known initial pitch (the EV3 has no absolute pitch sensor: the robot is released from a
/// known lean); wheel angle = encoder + pitch, its rate by differencing. One Update() a period.
class GyroEstimator {
 public:
  /// @throws InputError for invalid options or a period that is not > 0.
  GyroEstimator(const GyroEstimatorOptions& options, double period_s);

  /// Starts a calibration: forgets the readings and the estimate.
  void Reset();
  /// One still-robot reading toward the bias estimate (before Start()).
  void Calibrate(double gyro_rad_s);
  /// Ends the calibration; the run starts at pitch @p pitch0_rad.
  void Start(double pitch0_rad);
  /// One sample: writes [theta, theta_dot, psi, psi_dot] to @p x4.
  void Update(double gyro_rad_s, double encoder_rad, Eigen::Ref<Eigen::Vector4d> x4);

  double bias_rad_s() const { return bias_; }  ///< the bias estimate

 private:
  GyroEstimatorOptions options_;
  double period_;
  double bias_ = 0.0, bias_sum_ = 0.0;
  long calibration_count_ = 0;
  bool first_ = true;
  double psi_ = 0.0, last_rate_ = 0.0, last_theta_ = 0.0, theta_dot_ = 0.0;
};

struct EkfOptions {
  /// As GyroEstimatorOptions::calibration_s: the still robot's mean gyro reading starts the bias
  /// estimate [s]; 0: it starts at 0 with the bias's whole prior variance.
  double calibration_s = 1.0;
  /// Process noise: white accelerations on theta_ddot and psi_ddot [rad/s^2/sqrt(s)], what the
  /// model leaves out (the plant is not the design robot, the drive's rounding).
  double acceleration_noise = 2.0;
  /// Prior std of the bias when there is no calibration [rad/s].
  double bias_prior_rad_s = 2.0 * 0.017453292519943295;

  /// False with "<field>: <why>" in @p why for a negative or non-finite field.
  bool IsValid(std::string* why) const;
  /// @throws InputError(field, why) for what IsValid reports.
  void Validate() const;
};

/// An extended Kalman filter on the five-state robot from the gyro and the encoders. Its state
/// is z = [x1, x2, x3, x4, b]: theta - r, theta_dot, psi, psi_dot and the gyro bias b (a random
/// walk); x5 (the integral of theta - r) and, on the saturation-augmented robot, x6 are the
/// controller's own and carried along exactly. One period of the design model (RK4 substeps of
/// at most 1 ms under the held input) predicts z; its Jacobian is by forward differences. The
/// readings update it one at a time:
///   gyro    y_g = x4 + b + v_g,        var v_g = noise^2 + resolution^2 / 12, skipped when the
///                                      reading is at the gyro's range (saturated);
///   encoder y_e + step/2 = x1 + r - x3 + v_e, var v_e = step^2 / 12 (the count floors).
/// Like GyroEstimator it starts from the known release: x at t = 0 is given (the pitch the robot
/// is let go from, wheels at rest).
class Ev3Ekf {
 public:
  /// @p model: the design robot's plant (5 or 6 states, x1..x4 mechanical); it must outlive this.
  /// @throws InputError for invalid options or a period that is not > 0.
  Ev3Ekf(const SdcPlant& model, const EkfOptions& options, const Ev3SensorParams& sensors,
         double period_s, double reference_rad);

  void Reset();                       ///< forgets everything, starts a calibration
  void Calibrate(double gyro_rad_s);  ///< one still-robot reading (before Start())
  void Start(const ConstVecRef& x0);  ///< the release state (plant coordinates)
  /// One period under the held input @p u (the plant's input, as applied).
  void Predict(const ConstVecRef& u);
  /// The readings of this sample: the gyro and the encoder (theta - psi) [rad].
  void Update(double gyro_rad_s, double encoder_rad);
  /// The state estimate in plant coordinates (x5, x6 as last set).
  const Eigen::VectorXd& state() const { return x_; }
  void SetOwnStates(const ConstVecRef& x);  ///< x5 and beyond from @p x
  double bias_rad_s() const { return z_bias_; }
  const Eigen::Matrix<double, 5, 5>& covariance() const { return P_; }

 private:
  void Propagate(const Eigen::VectorXd& from, const ConstVecRef& u, Eigen::VectorXd& to) const;
  void ScalarUpdate(const Eigen::Matrix<double, 1, 5>& H, double innovation, double variance);

  const SdcPlant& model_;
  EkfOptions options_;
  Ev3SensorParams sensors_;
  double period_, reference_;
  int substeps_;
  Eigen::VectorXd x_;  // the plant-coordinate estimate; x_(0..3) with z_bias_ are the filter's
  double z_bias_ = 0.0;
  Eigen::Matrix<double, 5, 5> P_;
  double bias_sum_ = 0.0;
  long calibration_count_ = 0;
  mutable Eigen::VectorXd k1_, k2_, k3_, k4_, tmp_, u_;
};

/// The estimation error over a run: psi_hat - psi at each sample.
struct EstimationStats {
  long samples = 0;
  double peak_abs_pitch_error_rad = 0.0;
  double sum_sq_pitch_error = 0.0;
  double rms_pitch_error_rad() const;
};

struct SensorLoopOptions {
  SensorSet sensors = SensorSet::kEv3;
  Ev3SensorParams params;
  EstimatorKind estimator = EstimatorKind::kGyro;
  GyroEstimatorOptions gyro_estimator;
  EkfOptions ekf;
  /// Time between Compute() calls [s]: the control period (or dt for the every-step loop).
  double period_s = 0.004;
  /// The state's x1 is theta - r: the encoder reads theta - psi with theta = x1 + r.
  double reference_rad = 0.0;

  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range; Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  /// @throws InputError naming the field.
  void Validate() const;
};

class SensedController final : public ControllerWrapper {
 public:
  /// @p inner must outlive this wrapper; it must be a five-state, two-voltage controller or a
  /// six-state, one-input (w) controller of the saturation-augmented robot. @p model, the
  /// design robot's plant of the same size, is what the EKF predicts with (needed for kEkf
  /// only); it must outlive this wrapper.
  /// @throws InputError for invalid options or another controller ("sensors"), or kEkf without
  /// a model of the controller's size ("estimator").
  SensedController(Controller& inner, const SensorLoopOptions& options, std::uint64_t seed,
                   const SdcPlant* model = nullptr);

  /// Starts a new run with the noise from @p seed.
  void Reset(std::uint64_t seed);
  /// The same with the last seed: a run's noise depends on its seed only.
  void Reset() override;

  bool Compute(const ConstVecRef& x, VecRef u) override;

  const EstimationStats& stats() const { return stats_; }
  /// The state handed to the inner controller by the last Compute().
  const Eigen::VectorXd& last_estimate() const { return estimate_; }
  const SensorLoopOptions& options() const { return options_; }

 private:
  SensorLoopOptions options_;
  std::uint64_t seed_;
  Ev3Gyro gyro_;
  Ev3Encoder encoder_;
  Ev3Drive drive_;
  GyroEstimator estimator_;
  std::optional<Ev3Ekf> ekf_;
  Eigen::VectorXd estimate_, applied_;  // applied_: the plant input of the last period
  Eigen::VectorXd command_;
  bool augmented_ = false;  // the inner controller drives w; x6 is its own state
  bool first_ = true;
  double integral_ = 0.0;  // the controller's own x5, from the estimated theta - r
  EstimationStats stats_;
};

}  // namespace nfoc
