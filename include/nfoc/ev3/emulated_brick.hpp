#pragma once
// An EV3 brick emulated through ev3dev's file interface, for testing nfoc-ev3 without the robot
// (front-end layer). It lays out an ev3dev-shaped tree under a directory (a gyro on in2, a touch
// sensor on in1, tacho motors on outB and outC, the battery), and a thread steps the robot in
// wall-clock time:
//  - until a motor is commanded run-direct the robot is held still at its initial pitch (the
//    owner holding it during calibration); then it is released;
//  - each tick (about 1 ms) it reads duty_cycle_sp and command of both motors, integrates the
//    five-state TwrModel (RK4, steps of at most max_step_s) under v = duty / 100 * battery
//    (0 for a motor not in run-direct; the right one scaled by right_motor_gain, a mismatch for
//    the heading hold to correct), and a differential wheel mode
//      M11 delta'' = c (v_l - v_r) - 2 (d + fw) delta'     (delta = half the wheel difference)
//    that mirrors the planar wheel equation without coupling to the pitch;
//  - it writes the gyro's value0 (Ev3Gyro, whole deg/s) and each motor's position (Ev3Encoder,
//    counts of theta +- delta - psi), each by rename, so a reader never sees half a file.
// Faults on request: value0 removed, value0 not a number, or every file frozen (a stall).
#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include <Eigen/Core>

#include "nfoc/twr/ev3_sensors.hpp"
#include "nfoc/twr/model.hpp"
#include "nfoc/twr/parameters.hpp"

namespace nfoc::ev3 {

struct EmulatedBrickOptions {
  RobotParameters robot = Ev3Spec().Resolve();
  Ev3SensorParams sensors;
  double pitch0_rad = 0.0;
  std::uint64_t seed = 1;
  double max_step_s = 5e-4;
  double right_motor_gain = 0.95;
  double tick_s = 1e-3;
};

enum class BrickFault { kNone, kGyroRemoved, kGyroNotANumber, kStall };

struct BrickState {
  bool released = false;
  double t_s = 0.0;  ///< since the release
  Eigen::VectorXd x = Eigen::VectorXd::Zero(5);
  double delta_rad = 0.0;  ///< half the wheel-angle difference
  double peak_abs_pitch_rad = 0.0;
  bool stopped = false;  ///< both motors' command is `stop`
  /// The longest wall time between two of the brick's own ticks since the release [s]: the
  /// emulator's scheduling, which a run's verdict must not be blamed on.
  double longest_tick_gap_s = 0.0;
};

class EmulatedBrick {
 public:
  /// Lays out the tree under @p root (created if absent). @throws std::runtime_error.
  EmulatedBrick(std::string root, const EmulatedBrickOptions& options);
  ~EmulatedBrick();
  EmulatedBrick(const EmulatedBrick&) = delete;
  EmulatedBrick& operator=(const EmulatedBrick&) = delete;

  void Start();  ///< starts the thread
  void Join();   ///< stops it
  void Inject(BrickFault fault) { fault_ = fault; }

  BrickState state() const;
  /// The state when both motors were first seen commanded `stop` after the release (the moment
  /// the runtime let go); the current state when that has not happened.
  BrickState state_at_stop() const;

  const std::string& root() const { return root_; }
  std::string motor_dir(int i) const;  ///< 0 left (outB), 1 right (outC)
  std::string gyro_dir() const;

 private:
  void Loop();
  void Tick(double now);

  std::string root_;
  EmulatedBrickOptions o_;
  std::atomic<bool> running_{false};
  std::atomic<BrickFault> fault_{BrickFault::kNone};
  BrickFault applied_ = BrickFault::kNone;
  std::thread thread_;
  mutable std::mutex mutex_;
  BrickState state_, at_stop_;
  bool have_stop_ = false;
  double delta_rate_ = 0.0, last_ = 0.0;
  double duty_[2] = {0, 0};
  bool run_[2] = {false, false};
  TwrModel model_;
  Ev3Gyro gyro_;
  Ev3Encoder encoder_;
};

}  // namespace nfoc::ev3
