#include "nfoc/ev3/runtime.hpp"

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>

#include <fmt/format.h>

#include "nfoc/error.hpp"

namespace nfoc::ev3 {

namespace {

double Now() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

struct Deadline {
  timespec ts{};
  void Start() { clock_gettime(CLOCK_MONOTONIC, &ts); }
  void Advance(long ns) {
    ts.tv_nsec += ns;
    while (ts.tv_nsec >= 1000000000L) ts.tv_nsec -= 1000000000L, ++ts.tv_sec;
  }
  double seconds() const {
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  }
  // Sleeps until the deadline; a signal cuts the sleep short (the caller checks its flag).
  void Sleep(const volatile std::sig_atomic_t* stop) const {
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR)
      if (stop && *stop) return;
  }
};

// A failed read: a vanished file is a lost device, anything else a sensor error.
RunEnd ReadFailure(const std::string& why) {
  const std::string path = why.substr(0, why.find(": "));
  return ::access(path.c_str(), F_OK) != 0 ? RunEnd::kDeviceLost : RunEnd::kSensorError;
}

// Stops the motors when the run leaves by any path, an exception included.
class StopGuard {
 public:
  StopGuard(const Ev3Brick& brick, RuntimeSummary& s) : brick_(brick), s_(s) {}
  ~StopGuard() {
    std::string why;
    s_.motors_stopped = brick_.Stop(&why);
    if (!s_.motors_stopped) s_.stop_error = why;
  }
  StopGuard(const StopGuard&) = delete;
  StopGuard& operator=(const StopGuard&) = delete;

 private:
  const Ev3Brick& brick_;
  RuntimeSummary& s_;
};

}  // namespace

bool RuntimeOptions::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    if (!(period_s >= 1e-5 && period_s <= 1.0))
      return FieldError{"period", fmt::format("must be in [1e-5, 1] s, got {}", period_s)};
    if (FieldError e = internal::CheckNonNegative("duration", duration_s)) return e;
    if (FieldError e = internal::CheckNonNegative("calibration", calibration_s)) return e;
    if (FieldError e = internal::CheckFinite("pitch", initial_pitch_rad)) return e;
    if (gyro_sign != 1.0 && gyro_sign != -1.0)
      return FieldError{"gyro_sign", fmt::format("must be 1 or -1, got {}", gyro_sign)};
    if (FieldError e = internal::FirstError(estimator)) return e;
    if (FieldError e = internal::CheckPositive("fall_pitch", fall_pitch_rad)) return e;
    if (FieldError e = internal::CheckNonNegative("fall_time", fall_time_s)) return e;
    if (FieldError e = internal::CheckPositive("stale_time", stale_time_s)) return e;
    if (FieldError e = internal::CheckPositive("startup_window", startup_window_s)) return e;
    if (!(startup_overrun_fraction >= 0.0 && startup_overrun_fraction <= 1.0))
      return FieldError{"startup_overrun_fraction",
                        fmt::format("must be in [0, 1], got {}", startup_overrun_fraction)};
    if (max_consecutive_overruns < 1)
      return FieldError{"max_consecutive_overruns",
                        fmt::format("must be at least 1, got {}", max_consecutive_overruns)};
    if (FieldError e = internal::CheckFinite("heading_kp", heading_kp_V_per_rad)) return e;
    if (FieldError e = internal::CheckFinite("heading_kd", heading_kd_V_per_rad_s)) return e;
    if (FieldError e = internal::CheckPositive("battery_period", battery_period_s)) return e;
    return {};
  };
  return internal::ReportValid(check(), why);
}

void RuntimeOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

const char* ToString(RunEnd end) {
  switch (end) {
    case RunEnd::kCompleted:
      return "completed";
    case RunEnd::kStopRequested:
      return "stop_requested";
    case RunEnd::kFell:
      return "fell";
    case RunEnd::kSensorError:
      return "sensor_error";
    case RunEnd::kDeviceLost:
      return "device_lost";
    case RunEnd::kStale:
      return "stale_sensors";
    case RunEnd::kStartupOverruns:
      return "startup_overruns";
    case RunEnd::kOverruns:
      return "overruns";
    case RunEnd::kControllerFailed:
      return "controller_failed";
    case RunEnd::kActuatorError:
      return "actuator_error";
  }
  return "unknown";
}

RunEnd ParseRunEnd(std::string_view name, std::string_view field) {
  return internal::ParseName(
      name, field,
      {RunEnd::kCompleted, RunEnd::kStopRequested, RunEnd::kFell, RunEnd::kSensorError,
       RunEnd::kDeviceLost, RunEnd::kStale, RunEnd::kStartupOverruns, RunEnd::kOverruns,
       RunEnd::kControllerFailed, RunEnd::kActuatorError});
}

int ExitCode(RunEnd end) {
  return end == RunEnd::kCompleted || end == RunEnd::kStopRequested ? 0 : 1;
}

BalanceStep::BalanceStep(Controller& controller, const RuntimeOptions& options)
    : controller_(controller), o_(options), estimator_(options.estimator, options.period_s) {
  estimator_.Reset();
  controller_.Reset();
}

void BalanceStep::Calibrate(double gyro_rad_s) {
  estimator_.Calibrate(o_.gyro_sign * gyro_rad_s);
}

void BalanceStep::Start() {
  estimator_.Start(o_.initial_pitch_rad);
}

bool BalanceStep::Update(double gyro_rad_s, double left_rad, double right_rad, double battery_V) {
  const double T = o_.period_s;
  if (k_ > 0) x_(4) += T * x_(0);  // rectangle rule on the last sample's theta, as simulated
  Eigen::Vector4d x4;
  estimator_.Update(o_.gyro_sign * gyro_rad_s, 0.5 * (left_rad + right_rad), x4);
  x_.head<4>() = x4;
  const bool ok = controller_.Compute(x_, u_) && u_.allFinite();
  const double diff = left_rad - right_rad;
  const double diff_rate = k_ > 0 ? (diff - last_diff_) / T : 0.0;
  last_diff_ = diff;
  ++k_;
  if (!ok) {
    v_left = v_right = duty_left = duty_right = 0.0;
    return false;
  }
  const double dv = -(o_.heading_kp_V_per_rad * diff + o_.heading_kd_V_per_rad_s * diff_rate);
  v_left = u_(0) + dv;
  v_right = u_(1) - dv;
  duty_left = 100.0 * v_left / battery_V;
  duty_right = 100.0 * v_right / battery_V;
  return true;
}

namespace {

// The run itself; RunBalancer() stops the motors however it returns.
void Balance(const Ev3Brick& brick, Controller& controller, const RuntimeOptions& o,
             RuntimeSummary& s) {
  const double T = o.period_s;
  const long period_ns = std::lround(T * 1e9);
  auto stop_requested = [&] { return o.stop_flag && *o.stop_flag; };
  auto end = [&](RunEnd e, std::string reason) {
    s.end = e;
    s.reason = std::move(reason);
  };

  BalanceStep step(controller, o);
  std::string why;
  double gyro = 0.0, left = 0.0, right = 0.0, battery = 0.0;
  if (!brick.ReadBattery(&battery, &why)) return end(ReadFailure(why), why);

  // Calibration: the robot is held still; the motors stay off.
  Deadline next;
  next.Start();
  const long calibration = std::lround(o.calibration_s / T);
  for (long k = 0; k < calibration; ++k) {
    next.Advance(period_ns);
    next.Sleep(o.stop_flag);
    if (stop_requested()) return end(RunEnd::kStopRequested, "stop requested during calibration");
    if (!brick.ReadGyro(&gyro, &why)) return end(ReadFailure(why), why);
    step.Calibrate(gyro);
  }
  step.Start();
  s.bias_rad_s = step.bias_rad_s();

  if (o.log)
    std::fputs(
        "t_s,gyro_rad_s,left_rad,right_rad,battery_V,theta,theta_dot,psi,psi_dot,x5,v_left_V,"
        "v_right_V,duty_left,duty_right,lateness_s,compute_s,loop_s,overrun\n",
        o.log);
  if (!brick.SetDuty(0, 0, &why) || !brick.RunDirect(&why)) return end(RunEnd::kActuatorError, why);

  const long window = std::max(1L, std::lround(o.startup_window_s / T));
  const long allowed_startup =
      std::lround(o.startup_overrun_fraction * static_cast<double>(window));
  const long battery_every = std::max(1L, std::lround(o.battery_period_s / T));
  const long samples = o.duration_s > 0 ? std::lround(o.duration_s / T) : -1;
  int consecutive = 0;
  double fall_since = -1.0, last_change = 0.0;
  double last_reading[3] = {NAN, NAN, NAN};
  double sum_loop = 0.0, sum_compute = 0.0;
  next.Start();
  const double t0 = next.seconds();
  for (long k = 0; samples < 0 || k < samples; ++k) {
    next.Advance(period_ns);
    next.Sleep(o.stop_flag);
    if (stop_requested()) return end(RunEnd::kStopRequested, "stop requested (signal)");
    const double wake = Now();
    const double t = next.seconds() - t0;
    if (!brick.ReadGyro(&gyro, &why) || !brick.ReadWheels(&left, &right, &why))
      return end(ReadFailure(why), why);
    if (k % battery_every == battery_every - 1 && !brick.ReadBattery(&battery, &why))
      return end(ReadFailure(why), why);
    if (!(battery > 0.0)) return end(RunEnd::kSensorError, brick.battery_path() + ": not positive");

    const double c0 = Now();
    if (!step.Update(gyro, left, right, battery))
      return end(RunEnd::kControllerFailed,
                 "no control: " + controller.last_summary().BriefReport());
    const double c1 = Now();
    const Eigen::VectorXd& x = step.estimate();
    const double v_left = step.v_left, v_right = step.v_right;
    const double duty_left = step.duty_left, duty_right = step.duty_right;
    if (!brick.SetDuty(duty_left, duty_right, &why)) return end(RunEnd::kActuatorError, why);
    const double done = Now();

    const double loop = done - next.seconds();
    const bool overrun = loop > T;
    ++s.samples;
    sum_loop += loop;
    sum_compute += c1 - c0;
    s.max_loop_s = std::max(s.max_loop_s, loop);
    s.max_compute_s = std::max(s.max_compute_s, c1 - c0);
    s.mean_loop_s = sum_loop / static_cast<double>(s.samples);
    s.mean_compute_s = sum_compute / static_cast<double>(s.samples);
    s.last_pitch_rad = x(2);
    if (o.log)
      std::fprintf(o.log,
                   "%.6f,%.6g,%.6g,%.6g,%.4g,%.6g,%.6g,%.6g,%.6g,%.6g,%.4g,%.4g,%d,%d,%.3g,%.3g,"
                   "%.3g,%d\n",
                   t, gyro, left, right, battery, x(0), x(1), x(2), x(3), x(4), v_left, v_right,
                   DutyCycleSp(duty_left), DutyCycleSp(duty_right), wake - next.seconds(), c1 - c0,
                   loop, overrun ? 1 : 0);

    if (overrun) {
      ++s.overruns;
      ++consecutive;
      // The missed deadlines are skipped, not caught up in a burst.
      while (next.seconds() + T < done) next.Advance(period_ns);
    } else {
      consecutive = 0;
    }
    // In the first window either rule says the CPU cannot hold the period at all.
    if (k < window && (s.overruns > allowed_startup || consecutive >= o.max_consecutive_overruns))
      return end(RunEnd::kStartupOverruns,
                 fmt::format("the CPU does not hold the {:g} ms period: {} overruns in the first "
                             "{} samples, loop time mean {:.3f} ms, max {:.3f} ms",
                             T * 1e3, s.overruns, k + 1, s.mean_loop_s * 1e3, s.max_loop_s * 1e3));
    if (consecutive >= o.max_consecutive_overruns)
      return end(RunEnd::kOverruns,
                 fmt::format("{} overruns in a row of the {:g} ms period (loop time max {:.3f} ms)",
                             consecutive, T * 1e3, s.max_loop_s * 1e3));

    if (std::abs(x(2)) > o.fall_pitch_rad) {
      if (fall_since < 0) fall_since = t;
      if (t - fall_since >= o.fall_time_s)
        return end(RunEnd::kFell,
                   fmt::format("pitch estimate {:.1f} deg beyond {:.1f} deg for {:g} s",
                               x(2) * 57.29577951308232, o.fall_pitch_rad * 57.29577951308232,
                               o.fall_time_s));
    } else {
      fall_since = -1.0;
    }
    if (gyro != last_reading[0] || left != last_reading[1] || right != last_reading[2]) {
      last_reading[0] = gyro, last_reading[1] = left, last_reading[2] = right;
      last_change = t;
    } else if (t - last_change >= o.stale_time_s) {
      return end(RunEnd::kStale, fmt::format("gyro and encoders unchanged for {:g} s: a stalled "
                                             "device",
                                             t - last_change));
    }
  }
  end(RunEnd::kCompleted, fmt::format("ran {:g} s", o.duration_s));
}

}  // namespace

RuntimeSummary RunBalancer(const Ev3Brick& brick, Controller& controller, const RuntimeOptions& o) {
  o.Validate();
  if (controller.state_dim() != 5 || controller.input_dim() != 2)
    throw InputError("controller",
                     fmt::format("need the five-state robot driving two motor voltages, got {} "
                                 "states and {} inputs",
                                 controller.state_dim(), controller.input_dim()));
  RuntimeSummary s;
  {
    const StopGuard guard(brick, s);  // every way out of Balance(), an exception too, stops
    Balance(brick, controller, o, s);
  }
  return s;
}

}  // namespace nfoc::ev3
