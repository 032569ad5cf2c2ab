#include "nfoc/twr/measured_controller.hpp"

#include <cmath>
#include <numbers>

#include "nfoc/error.hpp"
#include "nfoc/twr/run.hpp"

namespace nfoc {

std::uint64_t SplitMix64::Next() {
  std::uint64_t z = (state_ += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

double SplitMix64::Uniform01() {
  return static_cast<double>(Next() >> 11) * 0x1.0p-53;
}

double SplitMix64::Normal() {
  if (have_cached_) {
    have_cached_ = false;
    return cached_;
  }
  // u1 in (0, 1]: log(u1) is finite.
  const double u1 = 1.0 - Uniform01();
  const double u2 = Uniform01();
  const double r = std::sqrt(-2.0 * std::log(u1));
  const double a = 2.0 * std::numbers::pi * u2;
  cached_ = r * std::sin(a);
  have_cached_ = true;
  return r * std::cos(a);
}

std::uint64_t StreamSeed(std::uint64_t seed, std::uint64_t run, std::uint64_t stream) {
  // Three chained SplitMix64 finalisations: every input bit reaches every output bit.
  SplitMix64 a(seed);
  SplitMix64 b(a.Next() ^ run);
  SplitMix64 c(b.Next() ^ stream);
  return c.Next();
}

bool MeasurementOptions::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    if (FieldError e = internal::CheckNonNegative("noise.pitch_deg", pitch_noise_deg)) return e;
    if (FieldError e = internal::CheckNonNegative("noise.pitch_rate_deg_s", pitch_rate_noise_deg_s))
      return e;
    if (delay_steps < 0) return FieldError{"delay_steps", "must be >= 0"};
    if (delay_steps > 1000000) return FieldError{"delay_steps", "must be at most 1e6 steps"};
    return {};
  };
  return internal::ReportValid(check(), why);
}

void MeasurementOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

MeasuredController::MeasuredController(Controller& inner, const MeasurementOptions& options,
                                       std::uint64_t noise_seed)
    : ControllerWrapper(inner), options_(options), seed_(noise_seed), rng_(noise_seed) {
  options_.Validate();
  if (inner_.state_dim() < 4)
    throw InputError("controller", "needs at least the four TWR states to add noise to");
  pitch_sigma_rad_ = options_.pitch_noise_deg * kDegToRad;
  rate_sigma_rad_s_ = options_.pitch_rate_noise_deg_s * kDegToRad;
  history_.setZero(inner_.state_dim(), options_.delay_steps + 1);
}

void MeasuredController::Reset(std::uint64_t noise_seed) {
  seed_ = noise_seed;
  Reset();
}

void MeasuredController::Reset() {
  rng_ = SplitMix64(seed_);
  count_ = 0;
  last_read_ = 0;
  inner_.Reset();
}

bool MeasuredController::Compute(const ConstVecRef& x, VecRef u) {
  const Eigen::Index slots = history_.cols();
  const auto write = static_cast<Eigen::Index>(count_ % slots);
  auto y = history_.col(write);
  y = x;
  // No draw when a sigma is zero: then y is x bit for bit.
  if (pitch_sigma_rad_ > 0.0) y(2) += pitch_sigma_rad_ * rng_.Normal();
  if (rate_sigma_rad_s_ > 0.0) y(3) += rate_sigma_rad_s_ * rng_.Normal();
  if (count_ == 0)
    for (Eigen::Index j = 0; j < slots; ++j)
      if (j != write) history_.col(j) = y;
  ++count_;
  // The oldest slot, written d steps ago (or the first measurement while fewer exist).
  last_read_ = static_cast<Eigen::Index>(count_ % slots);
  return inner_.Compute(history_.col(last_read_), u);
}

}  // namespace nfoc
