#include "nfoc/twr/ev3_sensors.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "nfoc/error.hpp"

namespace nfoc {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

// The first problem found, as the field and what is wrong with it; empty field when none.
struct Problem {
  std::string field, why;
};

Problem FirstProblem(const Ev3SensorParams& p) {
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  auto non_negative = [](double v) { return std::isfinite(v) && v >= 0.0; };
  const GyroParams& g = p.gyro;
  if (!positive(g.range_rad_s))
    return {"sensors.gyro_range_deg_s",
            fmt::format("must be finite and > 0, got {}", g.range_rad_s * kRadToDeg)};
  if (!positive(g.resolution_rad_s))
    return {"sensors.gyro_resolution_deg_s",
            fmt::format("must be finite and > 0, got {}", g.resolution_rad_s * kRadToDeg)};
  if (!std::isfinite(g.bias_rad_s))
    return {"sensors.gyro_bias_deg_s",
            fmt::format("must be finite, got {}", g.bias_rad_s * kRadToDeg)};
  if (!non_negative(g.bias_walk_rad_s_sqrt_s))
    return {"sensors.gyro_bias_walk_deg_s_sqrt_s",
            fmt::format("must be finite and >= 0, got {}", g.bias_walk_rad_s_sqrt_s * kRadToDeg)};
  if (!non_negative(g.noise_rad_s))
    return {"sensors.gyro_noise_deg_s",
            fmt::format("must be finite and >= 0, got {}", g.noise_rad_s * kRadToDeg)};
  if (!(std::isfinite(p.encoder.counts_per_turn) && p.encoder.counts_per_turn >= 1.0))
    return {"sensors.encoder_counts_per_turn",
            fmt::format("must be finite and >= 1, got {}", p.encoder.counts_per_turn)};
  const DriveParams& d = p.drive;
  if (!(std::isfinite(d.battery_V) && d.battery_V > 0.0 && d.battery_V <= 20.0))
    return {"sensors.battery_V", fmt::format("must be in (0, 20] V, got {}", d.battery_V)};
  if (!(positive(d.duty_resolution_percent) && d.duty_resolution_percent <= 100.0))
    return {"sensors.duty_resolution_percent",
            fmt::format("must be in (0, 100], got {}", d.duty_resolution_percent)};
  if (!(non_negative(d.dead_band_percent) && d.dead_band_percent < 100.0))
    return {"sensors.dead_band_percent",
            fmt::format("must be in [0, 100), got {}", d.dead_band_percent)};
  return {};
}

}  // namespace

bool Ev3SensorParams::IsValid(std::string* why) const {
  const Problem p = FirstProblem(*this);
  return internal::ReportValid({p.field, p.why}, why);
}

void Ev3SensorParams::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

Ev3Gyro::Ev3Gyro(const GyroParams& params, std::uint64_t seed) : params_(params) {
  Ev3SensorParams all;
  all.gyro = params;
  all.Validate();
  Reset(seed);
}

void Ev3Gyro::Reset(std::uint64_t seed) {
  rng_ = SplitMix64(seed);
  bias_ = params_.bias_rad_s;
  first_ = true;
}

double Ev3Gyro::Quantise(const GyroParams& params, double rate_rad_s) {
  const double clipped = std::clamp(rate_rad_s, -params.range_rad_s, params.range_rad_s);
  return std::round(clipped / params.resolution_rad_s) * params.resolution_rad_s;
}

double Ev3Gyro::Read(double rate_rad_s, double dt_s) {
  // No draw when a sigma is zero, so a noiseless gyro is exactly its deterministic part.
  if (!first_ && params_.bias_walk_rad_s_sqrt_s > 0.0 && dt_s > 0.0)
    bias_ += params_.bias_walk_rad_s_sqrt_s * std::sqrt(dt_s) * rng_.Normal();
  first_ = false;
  double measured = rate_rad_s + bias_;
  if (params_.noise_rad_s > 0.0) measured += params_.noise_rad_s * rng_.Normal();
  if (std::isnan(measured)) return measured;
  return Quantise(params_, measured);
}

Ev3Encoder::Ev3Encoder(const EncoderParams& params)
    : step_(2.0 * std::numbers::pi / params.counts_per_turn) {
  Ev3SensorParams all;
  all.encoder = params;
  all.Validate();
}

double Ev3Encoder::Read(double motor_angle_rad) const {
  return std::floor(motor_angle_rad / step_) * step_;
}

Ev3Drive::Ev3Drive(const DriveParams& params) : params_(params) {
  Ev3SensorParams all;
  all.drive = params;
  all.Validate();
}

double Ev3Drive::Duty(double voltage_V) const {
  if (std::isnan(voltage_V)) return voltage_V;
  const double duty = std::clamp(100.0 * voltage_V / params_.battery_V, -100.0, 100.0);
  const double step = params_.duty_resolution_percent;
  // Rounded, then held inside +-100 % (a step that does not divide 100 could round past it).
  const double q = std::clamp(std::round(duty / step) * step, -100.0, 100.0);
  return std::abs(q) < params_.dead_band_percent ? 0.0 : q;
}

double Ev3Drive::Apply(double voltage_V) const {
  return Duty(voltage_V) / 100.0 * params_.battery_V;
}

}  // namespace nfoc
