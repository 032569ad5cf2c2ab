#include "nfoc/twr/sensed_controller.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nfoc/error.hpp"
#include "nfoc/sim/simulate.hpp"

namespace nfoc {

SensorSet ParseSensorSet(std::string_view name) {
  if (name == "ideal") return SensorSet::kIdeal;
  if (name == "ev3") return SensorSet::kEv3;
  throw InputError("sensors", fmt::format("unknown '{}', expected ideal or ev3", name));
}

const char* ToString(SensorSet set) {
  switch (set) {
    case SensorSet::kIdeal:
      return "ideal";
    case SensorSet::kEv3:
      return "ev3";
  }
  return "unknown";
}

EstimatorKind ParseEstimator(std::string_view name) {
  if (name == "exact") return EstimatorKind::kExact;
  if (name == "gyro") return EstimatorKind::kGyro;
  if (name == "ekf") return EstimatorKind::kEkf;
  throw InputError("estimator", fmt::format("unknown '{}', expected exact, gyro or ekf", name));
}

const char* ToString(EstimatorKind kind) {
  switch (kind) {
    case EstimatorKind::kExact:
      return "exact";
    case EstimatorKind::kGyro:
      return "gyro";
    case EstimatorKind::kEkf:
      return "ekf";
  }
  return "unknown";
}

bool GyroEstimatorOptions::IsValid(std::string* why) const {
  auto bad = [&](const char* field, double v) {
    if (std::isfinite(v) && v >= 0.0) return false;
    if (why) *why = fmt::format("{}: must be finite and >= 0, got {}", field, v);
    return true;
  };
  return !(bad("calibration_s", calibration_s) ||
           bad("bias_time_constant_s", bias_time_constant_s) ||
           bad("wheel_rate_time_constant_s", wheel_rate_time_constant_s));
}

void GyroEstimatorOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

GyroEstimator::GyroEstimator(const GyroEstimatorOptions& options, double period_s)
    : options_(options), period_(period_s) {
  options_.Validate();
  internal::RequirePositive("period", period_s);
}

void GyroEstimator::Reset() {
  bias_ = bias_sum_ = 0.0;
  calibration_count_ = 0;
  first_ = true;
  psi_ = last_rate_ = last_theta_ = theta_dot_ = 0.0;
}

void GyroEstimator::Calibrate(double gyro_rad_s) {
  bias_sum_ += gyro_rad_s;
  ++calibration_count_;
  bias_ = bias_sum_ / static_cast<double>(calibration_count_);
}

void GyroEstimator::Start(double pitch0_rad) {
  psi_ = pitch0_rad;
  first_ = true;
}

void GyroEstimator::Update(double gyro_rad_s, double encoder_rad, Eigen::Ref<Eigen::Vector4d> x4) {
  if (options_.bias_time_constant_s > 0.0 && !first_) {
    // Exact discretisation of the first-order low-pass, stable for any period.
    const double a = 1.0 - std::exp(-period_ / options_.bias_time_constant_s);
    bias_ += a * (gyro_rad_s - bias_);
  }
  const double rate = gyro_rad_s - bias_;
  if (!first_) psi_ += 0.5 * period_ * (last_rate_ + rate);
  const double theta = encoder_rad + psi_;
  if (!first_) {
    const double raw = (theta - last_theta_) / period_;
    const double tau = options_.wheel_rate_time_constant_s;
    theta_dot_ =
        tau > 0.0 ? theta_dot_ + (1.0 - std::exp(-period_ / tau)) * (raw - theta_dot_) : raw;
  }
  first_ = false;
  last_rate_ = rate;
  last_theta_ = theta;
  x4 << theta, theta_dot_, psi_, rate;
}

bool EkfOptions::IsValid(std::string* why) const {
  auto bad = [&](const char* field, double v) {
    if (std::isfinite(v) && v >= 0.0) return false;
    if (why) *why = fmt::format("{}: must be finite and >= 0, got {}", field, v);
    return true;
  };
  return !(bad("calibration_s", calibration_s) || bad("acceleration_noise", acceleration_noise) ||
           bad("bias_prior_rad_s", bias_prior_rad_s));
}

void EkfOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

namespace {
double GyroVariance(const GyroParams& g) {
  return g.noise_rad_s * g.noise_rad_s + g.resolution_rad_s * g.resolution_rad_s / 12.0;
}
}  // namespace

Ev3Ekf::Ev3Ekf(const SdcPlant& model, const EkfOptions& options, const Ev3SensorParams& sensors,
               double period_s, double reference_rad)
    : model_(model),
      options_(options),
      sensors_(sensors),
      period_(period_s),
      reference_(reference_rad),
      substeps_(1) {
  options_.Validate();
  sensors_.Validate();
  internal::RequirePositive("period", period_s);
  internal::RequireFinite("reference", reference_rad);
  if (model_.state_dim() < 5)
    throw InputError("estimator", fmt::format("ekf needs the robot's model of at least 5 states, "
                                              "got {}",
                                              model_.state_dim()));
  // RK4 substeps of at most 1 ms, as the plant's own integration.
  substeps_ = std::max(1, static_cast<int>(std::ceil(period_s / 1e-3 - 1e-9)));
  const Eigen::Index n = model_.state_dim();
  x_.setZero(n);
  k1_.resize(n);
  k2_.resize(n);
  k3_.resize(n);
  k4_.resize(n);
  tmp_.resize(n);
  Reset();
}

void Ev3Ekf::Reset() {
  x_.setZero();
  z_bias_ = bias_sum_ = 0.0;
  calibration_count_ = 0;
  P_.setZero();
}

void Ev3Ekf::Calibrate(double gyro_rad_s) {
  bias_sum_ += gyro_rad_s;
  ++calibration_count_;
}

void Ev3Ekf::Start(const ConstVecRef& x0) {
  x_ = x0;
  const GyroParams& g = sensors_.gyro;
  double bias_var = options_.bias_prior_rad_s * options_.bias_prior_rad_s;
  if (calibration_count_ > 0) {
    const auto n = static_cast<double>(calibration_count_);
    z_bias_ = bias_sum_ / n;
    // The mean's own variance, and the walk since the middle of the calibration.
    bias_var = GyroVariance(g) / n +
               g.bias_walk_rad_s_sqrt_s * g.bias_walk_rad_s_sqrt_s * 0.5 * n * period_;
  }
  const double step = 2.0 * 3.14159265358979323846 / sensors_.encoder.counts_per_turn;
  P_.setZero();
  // The release is known: the wheel to a count, the lean to a tenth of a degree, at rest.
  P_(0, 0) = step * step / 12.0;
  P_(1, 1) = 1e-6;
  P_(2, 2) = std::pow(0.1 * 0.017453292519943295, 2);
  P_(3, 3) = 1e-6;
  P_(4, 4) = bias_var;
}

void Ev3Ekf::SetOwnStates(const ConstVecRef& x) {
  x_.tail(x_.size() - 4) = x.tail(x_.size() - 4);
}

void Ev3Ekf::Propagate(const Eigen::VectorXd& from, const ConstVecRef& u,
                       Eigen::VectorXd& to) const {
  to = from;
  u_ = u;
  for (int k = 0; k < substeps_; ++k)
    Rk4Step(model_, u_, period_ / substeps_, to, k1_, k2_, k3_, k4_, tmp_);
}

void Ev3Ekf::Predict(const ConstVecRef& u) {
  Eigen::VectorXd next, probe, moved;
  Propagate(x_, u, next);
  // F = d(next x1..x4, b) / d(x1..x4, b); the bias is a random walk (its row is e5).
  Eigen::Matrix<double, 5, 5> F = Eigen::Matrix<double, 5, 5>::Identity();
  for (int j = 0; j < 4; ++j) {
    probe = x_;
    const double d = 1e-6 * (1.0 + std::abs(x_(j)));
    probe(j) += d;
    Propagate(probe, u, moved);
    F.block<4, 1>(0, j) = (moved.head<4>() - next.head<4>()) / d;
  }
  const double T = period_, q = options_.acceleration_noise * options_.acceleration_noise;
  const double walk = sensors_.gyro.bias_walk_rad_s_sqrt_s;
  // White acceleration over T on each of theta and psi: [[T^3/3, T^2/2], [T^2/2, T]] q.
  Eigen::Matrix<double, 5, 5> Qd = Eigen::Matrix<double, 5, 5>::Zero();
  for (int i : {0, 2}) {
    Qd(i, i) = q * T * T * T / 3.0;
    Qd(i, i + 1) = Qd(i + 1, i) = q * T * T / 2.0;
    Qd(i + 1, i + 1) = q * T;
  }
  Qd(4, 4) = walk * walk * T;
  P_ = F * P_ * F.transpose() + Qd;
  x_ = next;
}

void Ev3Ekf::ScalarUpdate(const Eigen::Matrix<double, 1, 5>& H, double innovation,
                          double variance) {
  const Eigen::Matrix<double, 5, 1> PHt = P_ * H.transpose();
  const double S = (H * PHt)(0, 0) + variance;
  if (!(S > 0.0) || !std::isfinite(innovation)) return;
  const Eigen::Matrix<double, 5, 1> K = PHt / S;
  x_.head<4>() += K.head<4>() * innovation;
  z_bias_ += K(4) * innovation;
  // Joseph form: stays symmetric positive semi-definite in floating point.
  const Eigen::Matrix<double, 5, 5> IKH = Eigen::Matrix<double, 5, 5>::Identity() - K * H;
  P_ = IKH * P_ * IKH.transpose() + K * variance * K.transpose();
}

void Ev3Ekf::Update(double gyro_rad_s, double encoder_rad) {
  const GyroParams& g = sensors_.gyro;
  const double step = 2.0 * 3.14159265358979323846 / sensors_.encoder.counts_per_turn;
  Eigen::Matrix<double, 1, 5> H;
  H << 1.0, 0.0, -1.0, 0.0, 0.0;
  const double predicted_encoder = x_(0) + reference_ - x_(2);
  ScalarUpdate(H, encoder_rad + 0.5 * step - predicted_encoder, step * step / 12.0);
  // A reading at the range says only that the rate is beyond it.
  if (std::abs(gyro_rad_s) < g.range_rad_s - 0.5 * g.resolution_rad_s) {
    H << 0.0, 0.0, 0.0, 1.0, 1.0;
    ScalarUpdate(H, gyro_rad_s - (x_(3) + z_bias_), GyroVariance(g));
  }
}

double EstimationStats::rms_pitch_error_rad() const {
  return samples > 0 ? std::sqrt(sum_sq_pitch_error / static_cast<double>(samples)) : 0.0;
}

bool SensorLoopOptions::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    if (FieldError e = internal::FirstError(params)) return e;
    if (FieldError e = internal::FirstError(gyro_estimator)) return e;
    if (FieldError e = internal::FirstError(ekf)) return e;
    if (FieldError e = internal::CheckPositive("period", period_s)) return e;
    if (FieldError e = internal::CheckFinite("reference", reference_rad)) return e;
    return {};
  };
  return internal::ReportValid(check(), why);
}

void SensorLoopOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

namespace {
const SensorLoopOptions& Checked(const SensorLoopOptions& o) {
  o.Validate();
  return o;
}
}  // namespace

SensedController::SensedController(Controller& inner, const SensorLoopOptions& options,
                                   std::uint64_t seed, const SdcPlant* model)
    : ControllerWrapper(inner),
      options_(Checked(options)),
      seed_(seed),
      gyro_(options_.params.gyro, seed),
      encoder_(options_.params.encoder),
      drive_(options_.params.drive),
      estimator_(options_.gyro_estimator, options_.period_s) {
  augmented_ = inner_.state_dim() == 6 && inner_.input_dim() == 1;
  if (!augmented_ && (inner_.state_dim() != 5 || inner_.input_dim() != 2))
    throw InputError("sensors",
                     fmt::format("need a controller of the five-state robot driving two motor "
                                 "voltages or of the saturation-augmented robot driving w, got {} "
                                 "states and {} inputs",
                                 inner_.state_dim(), inner_.input_dim()));
  estimate_.setZero(inner_.state_dim());
  command_.setZero(inner_.input_dim());
  applied_.setZero(inner_.input_dim());
  if (options_.estimator == EstimatorKind::kEkf) {
    if (!model || model->state_dim() != inner_.state_dim() ||
        model->input_dim() != inner_.input_dim())
      throw InputError("estimator", "ekf needs the design robot's model of the controller's size");
    ekf_.emplace(*model, options_.ekf, options_.params, options_.period_s, options_.reference_rad);
  }
}

void SensedController::Reset(std::uint64_t seed) {
  seed_ = seed;
  Reset();
}

void SensedController::Reset() {
  gyro_.Reset(seed_);
  estimator_.Reset();
  if (ekf_) ekf_->Reset();
  applied_.setZero();
  first_ = true;
  integral_ = 0.0;
  stats_ = {};
  inner_.Reset();
}

bool SensedController::Compute(const ConstVecRef& x, VecRef u) {
  const bool ev3 = options_.sensors == SensorSet::kEv3;
  const double T = options_.period_s;
  if (first_) {
    // Held still at the initial pitch before the release at t = 0.
    const double calibration_s =
        ekf_ ? options_.ekf.calibration_s : options_.gyro_estimator.calibration_s;
    const auto n = static_cast<long>(std::llround(calibration_s / T));
    for (long k = 0; k < n; ++k) {
      const double still = ev3 ? gyro_.Read(0.0, T) : 0.0;
      if (ekf_)
        ekf_->Calibrate(still);
      else
        estimator_.Calibrate(still);
    }
    if (ekf_) ekf_->Start(x);
    estimator_.Start(x(2));
    integral_ = x(4);
  }
  const double gyro = ev3 ? gyro_.Read(x(3), T) : x(3);
  const double motor_angle = x(0) + options_.reference_rad - x(2);
  const double encoder = ev3 ? encoder_.Read(motor_angle) : motor_angle;

  if (options_.estimator == EstimatorKind::kExact) {
    estimate_ = x;
  } else {
    if (!first_) integral_ += T * estimate_(0);  // rectangle rule: the last sample's theta - r
    if (ekf_) {
      // x5 and x6 are the controller's own: hand the filter their values of the last period.
      if (!first_) {
        ekf_->SetOwnStates(estimate_);
        ekf_->Predict(applied_);
      }
      ekf_->Update(gyro, encoder);
      estimate_.head<4>() = ekf_->state().head<4>();
    } else {
      Eigen::Vector4d x4;
      estimator_.Update(gyro, encoder, x4);
      estimate_.head<4>() = x4;
      estimate_(0) -= options_.reference_rad;
    }
    estimate_(4) = integral_;
    if (augmented_) estimate_(5) = x(5);  // the controller's own integrator, known exactly
    const double e = estimate_(2) - x(2);
    ++stats_.samples;
    stats_.peak_abs_pitch_error_rad = std::max(stats_.peak_abs_pitch_error_rad, std::abs(e));
    stats_.sum_sq_pitch_error += e * e;
  }
  first_ = false;

  const bool ok = inner_.Compute(estimate_, command_);
  // The augmented plant applies phi(x6) to the motors itself (see the header).
  for (Eigen::Index i = 0; i < command_.size(); ++i)
    u(i) = ev3 && !augmented_ ? drive_.Apply(command_(i)) : command_(i);
  applied_ = u;
  return ok;
}

}  // namespace nfoc
