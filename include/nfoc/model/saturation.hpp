#pragma once
// Motor-voltage saturation embedded by state augmentation (Section 4.3, after Harrison 2003):
// the input becomes u = phi(x6) d for a new state x6' = w, with w the artificial control.
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "nfoc/model/plant.hpp"

namespace nfoc {

/// Harrison's smooth saturation (reading-notes item 6):
///   phi(s) = lambda sin(pi s / (2 lambda)) for |s| <= lambda, sign(s) lambda beyond.
struct HarrisonSaturation {
  double lambda;  ///< the voltage limit [V], > 0

  explicit HarrisonSaturation(double limit);
  double Phi(double s) const;
  /// phi(s) / s, continuous through s = 0 where it is pi / 2.
  double PhiOverS(double s) const;
  /// d phi / d s.
  double Slope(double s) const;
};

/// x_c = [x; x6], input w. Eq. (16): A_c = [A(x), B(x) d phi(x6)/x6; 0, 0], B_c = [0; 1].
/// The base plant's input is u = phi(x6) d; with d = (1, 1) both motors get the same voltage,
/// as in the paper.
class SaturationAugmentedPlant final : public SdcPlant {
 public:
  /// @p base must outlive this object. @p direction has base.input_dim() entries.
  SaturationAugmentedPlant(const SdcPlant& base, double lambda, Eigen::VectorXd direction);

  Eigen::Index state_dim() const override { return n_ + 1; }
  Eigen::Index input_dim() const override { return 1; }
  void Factorise(const ConstVecRef& x, MatRef A, MatRef B) const override;
  void Dynamics(const ConstVecRef& x, const ConstVecRef& w, VecRef xdot) const override;
  std::string StateName(Eigen::Index i) const override;

  /// x6 may wind up past double's range (printed Q_c): it is the extended state (SdcPlant).
  /// With E > 0 |x6| is at least 2^(384 + E) >> lambda (Simulate's thresholds), so phi(x6) =
  /// sign(x6) lambda; x6's column of A_s is B(x) d phi(x6) / s, and B_s = (0, .., 0, 1).
  Eigen::Index extended_state() const override { return n_; }
  double extended_state_scale() const override { return sat_.lambda; }
  Eigen::Index extended_state_input() const override { return 0; }
  void FactoriseScaled(const ConstVecRef& s, int exponent, MatRef A, MatRef B) const override;
  void DynamicsScaled(const ConstVecRef& s, int exponent, const ConstVecRef& w,
                      VecRef sdot) const override;
  void PhysicalInputScaled(const ConstVecRef& s, int exponent, const ConstVecRef& w,
                           VecRef v) const override;

  /// The physical input applied at augmented state x: phi(x6) d (w plays no part).
  Eigen::Index physical_input_dim() const override { return m_; }
  void PhysicalInput(const ConstVecRef& x, const ConstVecRef& w, VecRef v) const override;
  const HarrisonSaturation& saturation() const { return sat_; }
  const SdcPlant& base() const { return base_; }

 private:
  const SdcPlant& base_;
  HarrisonSaturation sat_;
  Eigen::VectorXd direction_;
  Eigen::Index n_, m_;
  mutable Eigen::MatrixXd Bb_;  // scratch for the base factorisation's B (A goes into its block)
  mutable Eigen::VectorXd u_;
  void FactoriseWith(const ConstVecRef& x, double phi_over_slot, MatRef A, MatRef B) const;
  double PhiScaled(double s, int exponent) const;  // phi(s 2^E)
};

/// The two readings of Q_c's last entry (reading-notes item 7).
enum class QcReading {
  kPrinted,  ///< q66 = 2 phi(x6)^2 R11, as printed (the default)
  kEnergy,   ///< q66 = 2 R11 phi(x6)^2 / x6^2, so that x_c' Q_c x_c includes u' R u exactly
};
QcReading ParseQcReading(std::string_view name);  ///< "printed" or "energy"
const char* ToString(QcReading reading);

/// q66 under @p reading for the given x6.
double AugmentedQ66(const HarrisonSaturation& sat, double x6, double R11, QcReading reading);

/// The schedule that sets Q_c(x_c)'s last diagonal entry at every update.
WeightSchedule AugmentedWeightSchedule(const HarrisonSaturation& sat, double R11,
                                       QcReading reading);

/// The voltage presets of Section 4.3.
constexpr double kEv3MotorVolts = 8.3;
constexpr double kMaxonEc60Volts = 48.0;

}  // namespace nfoc
