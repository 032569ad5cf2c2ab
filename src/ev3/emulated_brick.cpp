#include "nfoc/ev3/emulated_brick.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <stdexcept>

#include "nfoc/ev3/sysfs.hpp"
#include "nfoc/sim/simulate.hpp"

namespace nfoc::ev3 {

namespace {

namespace fs = std::filesystem;

void Put(const fs::path& path, const std::string& text) {
  std::ofstream f(path, std::ios::trunc);
  f << text;
  if (!f) throw std::runtime_error("emulated brick: cannot write " + path.string());
}

// Replaces the file at once (rename), as a sysfs read never sees half a value.
void Replace(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::trunc);
    f << text;
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
}

double WallSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

EmulatedBrick::EmulatedBrick(std::string root, const EmulatedBrickOptions& options)
    : root_(std::move(root)),
      o_(options),
      model_(options.robot),
      gyro_(options.sensors.gyro, options.seed),
      encoder_(options.sensors.encoder) {
  const fs::path r(root_);
  const fs::path sensors = r / "sys/class/lego-sensor", motors = r / "sys/class/tacho-motor";
  const fs::path battery = r / "sys/class/power_supply/lego-ev3-battery";
  for (const fs::path& d :
       {sensors / "sensor0", sensors / "sensor1", motors / "motor0", motors / "motor1", battery})
    fs::create_directories(d);
  // A touch sensor first, so that the runtime has to find the gyro by its driver name.
  Put(sensors / "sensor0/driver_name", "lego-ev3-touch\n");
  Put(sensors / "sensor0/address", "ev3-ports:in1\n");
  Put(sensors / "sensor0/mode", "TOUCH\n");
  Put(sensors / "sensor0/value0", "0\n");
  Put(sensors / "sensor1/driver_name", std::string(kGyroDriver) + "\n");
  Put(sensors / "sensor1/address", "ev3-ports:in2\n");
  Put(sensors / "sensor1/mode", "GYRO-ANG\n");
  Put(sensors / "sensor1/value0", "0\n");
  const char* ports[2] = {"ev3-ports:outB\n", "ev3-ports:outC\n"};
  for (int i = 0; i < 2; ++i) {
    const fs::path m = motors / ("motor" + std::to_string(i));
    Put(m / "address", ports[i]);
    Put(m / "driver_name", "lego-ev3-l-motor\n");
    Put(m / "count_per_rot",
        std::to_string(std::lround(o_.sensors.encoder.counts_per_turn)) + "\n");
    Put(m / "position", "0\n");
    Put(m / "duty_cycle_sp", "0\n");
    Put(m / "command", "");  // ev3dev's is write-only; here it keeps the last command
  }
  Put(battery / "voltage_now",
      std::to_string(std::lround(o_.sensors.drive.battery_V * 1e6)) + "\n");
  state_.x(2) = o_.pitch0_rad;
  state_.peak_abs_pitch_rad = std::abs(o_.pitch0_rad);
}

EmulatedBrick::~EmulatedBrick() {
  Join();
}

std::string EmulatedBrick::motor_dir(int i) const {
  return root_ + "/sys/class/tacho-motor/motor" + std::to_string(i);
}
std::string EmulatedBrick::gyro_dir() const {
  return root_ + "/sys/class/lego-sensor/sensor1";
}

void EmulatedBrick::Start() {
  running_ = true;
  last_ = WallSeconds();
  thread_ = std::thread([this] { Loop(); });
}

void EmulatedBrick::Join() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
}

BrickState EmulatedBrick::state() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return state_;
}

BrickState EmulatedBrick::state_at_stop() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return have_stop_ ? at_stop_ : state_;
}

void EmulatedBrick::Loop() {
  const auto tick = std::chrono::duration<double>(o_.tick_s);
  while (running_) {
    std::this_thread::sleep_for(tick);
    Tick(WallSeconds());
  }
}

void EmulatedBrick::Tick(double now) {
  const BrickFault fault = fault_;
  const double dt = now - last_;
  last_ = now;
  if (fault == BrickFault::kStall) return;  // nothing moves, nothing is written

  for (int i = 0; i < 2; ++i) {
    std::string why;
    if (auto c = ReadAttribute(motor_dir(i) + "/command", &why)) run_[i] = *c == "run-direct";
    // A half-written duty (the runtime truncates, then writes) keeps the last one.
    if (auto d = ReadIntAttribute(motor_dir(i) + "/duty_cycle_sp", &why))
      duty_[i] = static_cast<double>(*d);
  }
  std::string why;
  const bool stop = ReadAttribute(motor_dir(0) + "/command", &why).value_or("") == "stop" &&
                    ReadAttribute(motor_dir(1) + "/command", &why).value_or("") == "stop";

  BrickState s = state();
  if (!s.released && (run_[0] || run_[1])) s.released = true;
  if (s.released) {
    const double battery = o_.sensors.drive.battery_V;
    Eigen::VectorXd u(2);
    u << (run_[0] ? duty_[0] / 100.0 * battery : 0.0),
        (run_[1] ? duty_[1] / 100.0 * battery * o_.right_motor_gain : 0.0);
    const double c = o_.robot.c(), d = o_.robot.d(), fw = o_.robot.fw;
    const double M11 = (2 * o_.robot.m + o_.robot.M) * o_.robot.R * o_.robot.R + 2 * o_.robot.Jw +
                       2 * o_.robot.n * o_.robot.n * o_.robot.Jm;
    const int steps = std::max(1, static_cast<int>(std::ceil(dt / o_.max_step_s)));
    const double h = dt / steps;
    Eigen::VectorXd k1(5), k2(5), k3(5), k4(5), xs(5);
    for (int j = 0; j < steps; ++j) {
      // Lying on the floor: the pitch stops at 90 deg.
      if (std::abs(s.x(2)) >= 1.5707963267948966) {
        s.x(2) = std::copysign(1.5707963267948966, s.x(2));
        s.x(3) = 0.0;
        break;
      }
      Rk4Step(model_, u, h, s.x, k1, k2, k3, k4, xs);
      // The differential mode: semi-implicit Euler is plenty for a first-order rate.
      delta_rate_ += h * (c * (u(0) - u(1)) - 2 * (d + fw) * delta_rate_) / M11;
      s.delta_rad += h * delta_rate_;
    }
    s.t_s += dt;
    s.longest_tick_gap_s = std::max(s.longest_tick_gap_s, dt);
    s.peak_abs_pitch_rad = std::max(s.peak_abs_pitch_rad, std::abs(s.x(2)));
  }
  s.stopped = stop;

  // The sensors.
  if (fault == BrickFault::kGyroRemoved) {
    if (applied_ != fault) std::filesystem::remove(gyro_dir() + "/value0");
  } else if (fault == BrickFault::kGyroNotANumber) {
    if (applied_ != fault) Replace(gyro_dir() + "/value0", "nan\n");
  } else {
    const double rate = gyro_.Read(s.released ? s.x(3) : 0.0, std::max(dt, 1e-6));
    Replace(gyro_dir() + "/value0", std::to_string(std::lround(rate * 57.29577951308232)) + "\n");
  }
  applied_ = fault;
  for (int i = 0; i < 2; ++i) {
    const double wheel = s.x(0) + (i == 0 ? s.delta_rad : -s.delta_rad) - s.x(2);
    const long counts = std::lround(encoder_.Read(wheel) / encoder_.step_rad());
    Replace(motor_dir(i) + "/position", std::to_string(counts) + "\n");
  }

  const std::lock_guard<std::mutex> lock(mutex_);
  state_ = s;
  if (s.released && stop && !have_stop_) {
    have_stop_ = true;
    at_stop_ = s;
  }
}

}  // namespace nfoc::ev3
