#include "nfoc/model/saturation.hpp"

#include <cmath>
#include <utility>

#include <fmt/format.h>

#include "nfoc/error.hpp"

namespace nfoc {

HarrisonSaturation::HarrisonSaturation(double limit) : lambda(limit) {
  internal::RequirePositive("saturation", limit);
}

double HarrisonSaturation::Phi(double s) const {
  if (s > lambda) return lambda;
  if (s < -lambda) return -lambda;
  return lambda * std::sin(M_PI * s / (2.0 * lambda));
}

double HarrisonSaturation::PhiOverS(double s) const {
  if (std::abs(s) > lambda) return lambda / std::abs(s);
  return 0.5 * M_PI * Sinc(M_PI * s / (2.0 * lambda));
}

double HarrisonSaturation::Slope(double s) const {
  if (std::abs(s) > lambda) return 0.0;
  return 0.5 * M_PI * std::cos(M_PI * s / (2.0 * lambda));
}

SaturationAugmentedPlant::SaturationAugmentedPlant(const SdcPlant& base, double lambda,
                                                   Eigen::VectorXd direction)
    : base_(base),
      sat_(lambda),
      direction_(std::move(direction)),
      n_(base.state_dim()),
      m_(base.input_dim()),
      Bb_(n_, m_),
      u_(m_) {
  if (m_ < 1) throw InputError("base", "the saturated plant needs a base plant with inputs");
  internal::RequireSize("direction", direction_, m_, 1);
  internal::RequireAllFinite("direction", direction_);
}

void SaturationAugmentedPlant::Factorise(const ConstVecRef& x, MatRef A, MatRef B) const {
  FactoriseWith(x, sat_.PhiOverS(x(n_)), A, B);
}

double SaturationAugmentedPlant::PhiScaled(double s, int exponent) const {
  // s 2^E overflows to +-inf past double's range, where phi is +-lambda all the same.
  return sat_.Phi(exponent == 0 ? s : std::ldexp(s, exponent));
}

void SaturationAugmentedPlant::FactoriseScaled(const ConstVecRef& s, int exponent, MatRef A,
                                               MatRef B) const {
  if (exponent == 0) return Factorise(s, A, B);
  // D^-1 A D multiplies x6's column by 2^E: phi(x6) / x6 2^E = phi(x6) / s (s != 0: |s| is
  // at least 2^384 whenever E > 0). B_s = 2^E D^-1 B leaves B = e6 as it is.
  FactoriseWith(s, PhiScaled(s(n_), exponent) / s(n_), A, B);
}

void SaturationAugmentedPlant::DynamicsScaled(const ConstVecRef& s, int exponent,
                                              const ConstVecRef& w, VecRef sdot) const {
  if (exponent == 0) return Dynamics(s, w, sdot);
  u_ = PhiScaled(s(n_), exponent) * direction_;
  base_.Dynamics(s.head(n_), u_, sdot.head(n_));
  sdot(n_) = w(0);  // (x6 / 2^E)' = w / 2^E = w_s
}

void SaturationAugmentedPlant::PhysicalInputScaled(const ConstVecRef& s, int exponent,
                                                   const ConstVecRef& /*w*/, VecRef v) const {
  v = PhiScaled(s(n_), exponent) * direction_;
}

void SaturationAugmentedPlant::FactoriseWith(const ConstVecRef& x, double scale, MatRef A,
                                             MatRef B) const {
  // The base A straight into its block (no copy); then only what the assignments below leave is
  // zeroed: x6's row of A and the base states' rows of B. Plain loops: Eigen's block
  // assignments on these runtime sizes cost more than the robot's A(x) itself, for a dozen
  // entries (BENCHMARKS.md's history in git). The column is summed in the product's order,
  // then scaled.
  base_.Factorise(x.head(n_), A.topLeftCorner(n_, n_), Bb_);
  for (Eigen::Index j = 0; j <= n_; ++j) A(n_, j) = 0.0;
  for (Eigen::Index i = 0; i < n_; ++i) {
    double column = Bb_(i, 0) * direction_(0);
    for (Eigen::Index c = 1; c < m_; ++c) column += Bb_(i, c) * direction_(c);
    A(i, n_) = column * scale;
    B(i, 0) = 0.0;
  }
  B(n_, 0) = 1.0;
}

void SaturationAugmentedPlant::PhysicalInput(const ConstVecRef& x, const ConstVecRef& /*w*/,
                                             VecRef v) const {
  v = sat_.Phi(x(n_)) * direction_;
}

void SaturationAugmentedPlant::Dynamics(const ConstVecRef& x, const ConstVecRef& w,
                                        VecRef xdot) const {
  u_ = sat_.Phi(x(n_)) * direction_;
  base_.Dynamics(x.head(n_), u_, xdot.head(n_));
  xdot(n_) = w(0);
}

std::string SaturationAugmentedPlant::StateName(Eigen::Index i) const {
  return i == n_ ? "x6" : base_.StateName(i);
}

QcReading ParseQcReading(std::string_view name) {
  if (name == "printed") return QcReading::kPrinted;
  if (name == "energy") return QcReading::kEnergy;
  throw InputError("qc", fmt::format("unknown reading '{}', expected printed or energy", name));
}

const char* ToString(QcReading reading) {
  switch (reading) {
    case QcReading::kPrinted:
      return "printed";
    case QcReading::kEnergy:
      return "energy";
  }
  return "unknown";
}

double AugmentedQ66(const HarrisonSaturation& sat, double x6, double R11, QcReading reading) {
  if (reading == QcReading::kPrinted) {
    const double phi = sat.Phi(x6);
    return 2.0 * phi * phi * R11;
  }
  const double r = sat.PhiOverS(x6);
  return 2.0 * R11 * r * r;
}

WeightSchedule AugmentedWeightSchedule(const HarrisonSaturation& sat, double R11,
                                       QcReading reading) {
  return [sat, R11, reading](const ConstVecRef& x, MatRef Q, MatRef /*R*/) {
    const Eigen::Index last = x.size() - 1;
    Q(last, last) = AugmentedQ66(sat, x(last), R11, reading);
  };
}

}  // namespace nfoc
