#pragma once
// What the EV3 brick measures and drives (robot layer): the gyro's pitch-rate reading, the wheel
// encoders' counts and the battery-scaled duty cycle of the motor drive. Each model is its own
// class; the parameters live in Ev3SensorParams, read from the robot TOML's [sensors] table.
//
// Units: SI and radians inside. Field names in messages are the TOML keys, which carry their
// units (gyro_range_deg_s, battery_V); a message gives the value in those units.
#include <cstdint>
#include <string>

#include "nfoc/twr/measured_controller.hpp"  // SplitMix64

namespace nfoc {

struct GyroParams {
  double range_rad_s = 440.0 * 0.017453292519943295;  ///< readings saturate at +-range
  double resolution_rad_s = 0.017453292519943295;     ///< reading step (rounded to nearest)
  double bias_rad_s = 0.5 * 0.017453292519943295;     ///< constant offset at the start
  /// Std of the bias random walk after one second [rad/s/sqrt(s)]; 0: a constant bias.
  double bias_walk_rad_s_sqrt_s = 0.02 * 0.017453292519943295;
  double noise_rad_s = 0.5 * 0.017453292519943295;  ///< std of the white noise per reading
};

struct EncoderParams {
  double counts_per_turn = 360.0;  ///< the count is the number of edges passed (floor)
};

struct DriveParams {
  double battery_V = 8.3;                ///< what duty 100 % gives at the motor
  double duty_resolution_percent = 1.0;  ///< duty step (rounded to nearest)
  double dead_band_percent = 0.0;        ///< |duty| below this drives nothing; 0: none
};

struct Ev3SensorParams {
  GyroParams gyro;
  EncoderParams encoder;
  DriveParams drive;

  /// False, with "sensors.<key>: <why>" in @p why, when a field is out of range: a gyro range or
  /// resolution <= 0, a negative noise, bias walk or dead band, counts per turn < 1, a duty
  /// resolution outside (0, 100], a battery outside (0, 20] V, or anything non-finite.
  bool IsValid(std::string* why) const;
  /// @throws InputError naming the field ("sensors.<key>") when !IsValid().
  void Validate() const;
};

/// The gyro. Reading k: (true rate + bias + white noise), saturated at +-range and rounded to the
/// resolution. The bias takes one random-walk step before each reading after the first.
class Ev3Gyro {
 public:
  /// @throws InputError for invalid parameters.
  Ev3Gyro(const GyroParams& params, std::uint64_t seed);
  /// Restarts the bias at params.bias_rad_s and the noise from @p seed.
  void Reset(std::uint64_t seed);
  /// One reading [rad/s] of @p rate_rad_s, @p dt_s after the previous one.
  double Read(double rate_rad_s, double dt_s);
  /// The deterministic part: saturation then rounding to the resolution.
  static double Quantise(const GyroParams& params, double rate_rad_s);
  double bias_rad_s() const { return bias_; }  ///< the true bias now
  const GyroParams& params() const { return params_; }

 private:
  GyroParams params_;
  SplitMix64 rng_;
  double bias_ = 0.0;
  bool first_ = true;
};

/// One wheel's encoder. It turns with the motor shaft, which is fixed to the body: it reads the
/// wheel angle relative to the body, theta - psi in the paper's coordinates (the motor's terms
/// in its kinetic energy and back-EMF go with theta_dot - psi_dot), zero at theta = psi = 0.
class Ev3Encoder {
 public:
  /// @throws InputError for invalid parameters.
  explicit Ev3Encoder(const EncoderParams& params);
  /// The reading [rad] of a motor angle theta - psi [rad]: whole counts, floor.
  double Read(double motor_angle_rad) const;
  double step_rad() const { return step_; }

 private:
  double step_;
};

/// The motor drive. A commanded voltage becomes a duty cycle of the battery, clipped to
/// +-100 %, rounded to the duty resolution and zeroed inside the dead band; the motor sees
/// duty / 100 * battery_V. So the drive clips at +-battery_V whatever the controller designed.
class Ev3Drive {
 public:
  /// @throws InputError for invalid parameters.
  explicit Ev3Drive(const DriveParams& params);
  double Duty(double voltage_V) const;   ///< [%]; NaN stays NaN
  double Apply(double voltage_V) const;  ///< the voltage the motor sees [V]
  const DriveParams& params() const { return params_; }

 private:
  DriveParams params_;
};

}  // namespace nfoc
