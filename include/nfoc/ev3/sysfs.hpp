#pragma once
// The EV3's devices as ev3dev shows them (front-end layer: nothing in the library includes this).
// ev3dev exposes every motor and sensor as a directory of text attributes under /sys/class:
//   lego-sensor/sensorN/   driver_name ("lego-ev3-gyro"), address ("ev3-ports:in2"), mode
//                          (written "GYRO-RATE"), value0 (an integer: deg/s in that mode)
//   tacho-motor/motorN/    address ("ev3-ports:outB"), position (counts), count_per_rot,
//                          duty_cycle_sp (-100..100, an integer percentage), command
//                          ("run-direct": follow duty_cycle_sp at once; "stop")
//   power_supply/*/        voltage_now (microvolts)
// Every path is prefixed by a root directory ("/" on the brick, a temporary tree in tests).
// Attributes are opened, read and closed at every access: a device that vanishes is then seen
// at the next read (a held descriptor would keep reading a deleted file).
//
// Units: SI and radians inside; deg/s, counts, percent and microvolts are the files' units.
#include <optional>
#include <string>
#include <string_view>

namespace nfoc::ev3 {

/// The ev3dev driver name of the EV3 gyro sensor.
inline constexpr std::string_view kGyroDriver = "lego-ev3-gyro";

/// The text of one attribute with trailing whitespace removed; nullopt and "<path>: <why>" in
/// @p why when it cannot be opened or read.
std::optional<std::string> ReadAttribute(const std::string& path, std::string* why);
/// An attribute as a whole decimal integer (surrounding whitespace allowed); nullopt with
/// "<path>: <why>" for an unreadable file or text that is not an integer.
std::optional<long> ReadIntAttribute(const std::string& path, std::string* why);
/// Writes @p text (one write, as sysfs wants); false with "<path>: <why>".
bool WriteAttribute(const std::string& path, std::string_view text, std::string* why);

/// A duty cycle [%] as the integer duty_cycle_sp takes: rounded to nearest, clamped to
/// -100..100; NaN gives 0 (no drive rather than a full one).
int DutyCycleSp(double percent);

/// Which ports to use. The motors are found by the end of their `address` ("outB" matches
/// "ev3-ports:outB"); the gyro by its driver_name, on @p gyro_port only when that is not empty.
struct Ev3Ports {
  std::string left_motor = "outB";
  std::string right_motor = "outC";
  std::string gyro;  ///< "" any port; else e.g. "in2"
};

struct MotorFiles {
  std::string dir;  ///< .../tacho-motor/motorN
  double rad_per_count = 0.0;
};

/// The brick's devices, found and checked once; then reads and writes by path.
class Ev3Brick {
 public:
  /// Finds the gyro and the two motors under @p root, checks that every attribute the runtime
  /// uses exists and reads (count_per_rot > 0, a battery voltage in (0, 20] V), and sets the
  /// gyro's mode to GYRO-RATE. Writes nothing to the motors. nullopt with a one-line message
  /// naming the path in @p why when anything is missing or wrong (a sensor on the gyro port
  /// that is not the gyro included).
  static std::optional<Ev3Brick> Open(const std::string& root, const Ev3Ports& ports,
                                      std::string* why);

  /// The gyro's rate [rad/s] (value0 in GYRO-RATE mode, deg/s). False with "<path>: <why>".
  bool ReadGyro(double* rate_rad_s, std::string* why) const;
  /// Wheel angles relative to the body [rad] (position / count_per_rot turns).
  bool ReadWheels(double* left_rad, double* right_rad, std::string* why) const;
  /// The battery [V] (voltage_now, microvolts).
  bool ReadBattery(double* volts, std::string* why) const;
  /// Writes duty_cycle_sp (DutyCycleSp of each) to both motors.
  bool SetDuty(double left_percent, double right_percent, std::string* why) const;
  /// command = run-direct on both motors: from then on they follow duty_cycle_sp.
  bool RunDirect(std::string* why) const;
  /// duty_cycle_sp = 0 and command = stop on both motors, each tried whatever the others did;
  /// false with the first failure in @p why.
  bool Stop(std::string* why) const;

  const std::string& gyro_dir() const { return gyro_dir_; }
  const MotorFiles& left() const { return left_; }
  const MotorFiles& right() const { return right_; }
  const std::string& battery_path() const { return battery_; }

 private:
  Ev3Brick() = default;
  std::string gyro_dir_;
  MotorFiles left_, right_;
  std::string battery_;
};

}  // namespace nfoc::ev3
