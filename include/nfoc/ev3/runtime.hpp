#pragma once
// The balancing loop that runs on the brick (front-end layer). One sample every period_s on
// absolute deadlines (clock_nanosleep, CLOCK_MONOTONIC):
//   read the gyro and both wheel encoders -> GyroEstimator (pitch from the integrated rate, wheel
//   angle from the mean encoder + pitch) -> the controller's two voltages u -> plus the heading
//   hold dv = -(kp (phi_l - phi_r) + kd (phi_l' - phi_r')) on the left, minus on the right ->
//   duty = 100 v / battery -> duty_cycle_sp of each motor.
// Before the loop, calibration_s of gyro samples with the robot held still give the bias; the
// motors are started (run-direct) only after that.
//
// Safety: every way out of RunBalancer() commands both motors `stop` (Ev3Brick::Stop): the end of
// the duration, a stop request (SIGINT/SIGTERM through stop_flag), a fall (|pitch estimate| above
// fall_pitch_rad for longer than fall_time_s), a sensor that reads no number, a device that
// vanished, readings frozen for stale_time_s, a controller with no solution, a duty write that
// failed, and overruns (too many in the first startup_window_s, or max_consecutive_overruns in
// a row later). The summary says which, and how long the loop took.
#include <csignal>
#include <cstdio>
#include <string>
#include <string_view>

#include "nfoc/control/controller.hpp"
#include "nfoc/ev3/sysfs.hpp"
#include "nfoc/twr/sensed_controller.hpp"

namespace nfoc::ev3 {

struct RuntimeOptions {
  double period_s = 0.004;       ///< sample period [s], in [1e-5, 1]
  double duration_s = 0.0;       ///< balancing time [s] after calibration; 0: until stopped
  double calibration_s = 1.0;    ///< still-robot gyro samples for the bias [s]; >= 0
  double initial_pitch_rad = 0;  ///< the pitch the robot is held at and released from
  double gyro_sign = 1.0;        ///< +1 or -1: the gyro's mounting (+ = pitching forward)
  /// The estimator's tracking filters (its calibration_s is unused: calibration is live here).
  GyroEstimatorOptions estimator;
  double fall_pitch_rad = 0.7853981633974483;  ///< 45 deg
  double fall_time_s = 0.2;                    ///< how long beyond fall_pitch_rad is a fall
  double stale_time_s = 0.5;  ///< gyro and both encoders unchanged this long: a stalled device
  double startup_window_s = 1.0;
  /// More overruns than this fraction of the window's samples: the CPU cannot hold the period.
  double startup_overrun_fraction = 0.1;
  int max_consecutive_overruns = 10;
  double heading_kp_V_per_rad = 2.0;  ///< heading hold on phi_l - phi_r (wheel angles)
  double heading_kd_V_per_rad_s = 0.05;
  double battery_period_s = 1.0;  ///< how often voltage_now is re-read [s]
  std::FILE* log = nullptr;       ///< CSV, one row per sample (header written first); optional
  /// Set (by a signal handler) to ask for a stop; checked every sample. Optional.
  const volatile std::sig_atomic_t* stop_flag = nullptr;

  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range; Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  /// @throws InputError naming the field ("period", "fall_pitch", ...).
  void Validate() const;
};

enum class RunEnd {
  kCompleted,         ///< duration_s reached
  kStopRequested,     ///< stop_flag set (SIGINT/SIGTERM)
  kFell,              ///< |pitch estimate| beyond the limit for too long
  kSensorError,       ///< an attribute read no number
  kDeviceLost,        ///< an attribute vanished
  kStale,             ///< readings frozen
  kStartupOverruns,   ///< the CPU cannot hold the period (first window)
  kOverruns,          ///< max_consecutive_overruns in a row
  kControllerFailed,  ///< the controller formed no control
  kActuatorError,     ///< a motor write failed
};
const char* ToString(RunEnd end);
/// Inverts ToString. @throws InputError(field) for any other name, listing the accepted ones.
RunEnd ParseRunEnd(std::string_view name, std::string_view field = "end");
/// 0 for kCompleted and kStopRequested (the owner's normal ways out), else 1.
int ExitCode(RunEnd end);

struct RuntimeSummary {
  RunEnd end = RunEnd::kCompleted;
  std::string reason;                      ///< one line: what ended the run
  long samples = 0;                        ///< balancing samples (calibration not counted)
  long overruns = 0;                       ///< samples whose work ended after the next deadline
  double mean_loop_s = 0, max_loop_s = 0;  ///< deadline -> duty written, per sample
  double mean_compute_s = 0, max_compute_s = 0;  ///< estimator + controller + heading hold
  double bias_rad_s = 0;                         ///< the calibrated gyro bias
  double last_pitch_rad = 0;                     ///< the last pitch estimate
  bool motors_stopped = false;                   ///< both `stop` commands written
  std::string stop_error;                        ///< why not, when not
};

/// One sample's computation between the reads and the duty write: the estimator, the controller,
/// the heading hold and the duty cycles. RunBalancer() runs it; bench/ev3_update_cost.cpp counts
/// its instructions (the CPU figure of BENCHMARKS.md).
class BalanceStep {
 public:
  /// @p controller must outlive this; five states, two voltages (not checked here).
  BalanceStep(Controller& controller, const RuntimeOptions& options);
  void Calibrate(double gyro_rad_s);  ///< one still-robot reading (before Start)
  void Start();                       ///< ends the calibration; released at initial_pitch_rad
  /// One sample from the readings (rad/s, rad, rad, V). False when the controller formed no
  /// control (the duties are then 0).
  bool Update(double gyro_rad_s, double left_rad, double right_rad, double battery_V);

  const Eigen::VectorXd& estimate() const { return x_; }  ///< [theta, theta', psi, psi', x5]
  double bias_rad_s() const { return estimator_.bias_rad_s(); }
  double v_left = 0, v_right = 0;        ///< [V]
  double duty_left = 0, duty_right = 0;  ///< [%], before DutyCycleSp

 private:
  Controller& controller_;
  const RuntimeOptions& o_;
  GyroEstimator estimator_;
  Eigen::VectorXd x_ = Eigen::VectorXd::Zero(5);
  Eigen::Vector2d u_;
  long k_ = 0;
  double last_diff_ = 0.0;
};

/// Calibrates, starts the motors, balances, and always ends with Ev3Brick::Stop().
/// @p controller: five states [theta, theta_dot, psi, psi_dot, x5], two voltages.
/// @throws InputError for invalid options or another controller (before touching the motors).
RuntimeSummary RunBalancer(const Ev3Brick& brick, Controller& controller,
                           const RuntimeOptions& options);

}  // namespace nfoc::ev3
