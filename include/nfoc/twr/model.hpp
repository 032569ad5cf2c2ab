#pragma once
// The planar two-wheel robot of the paper, Section 2: yaw neglected, x = [theta, theta_dot, psi,
// psi_dot] (+ x5 = integral of the wheel-angle error for tracking). x3 = psi is the body pitch.
#include <cmath>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "nfoc/model/plant.hpp"
#include "nfoc/twr/parameters.hpp"

namespace nfoc {

/// The state-independent coefficients of Section 2.2-2.3 (a, f21, f42, c, d), computed once.
struct TwrCoefficients {
  explicit TwrCoefficients(const RobotParameters& p);
  double a;    ///< constant part of the mass-matrix determinant
  double f21;  ///< M L^2 + 2 n^2 Jm + Jpsi
  double f42;  ///< 2 n^2 Jm + 2 Jw + 2 m R^2 + M R^2
  double two_n2_Jm;
  double MRL;  ///< M R L
  double MgL;  ///< M g L
  double c, d, fw;
};

/// The state-independent parts of the Lagrangian form the models' Dynamics() evaluates (mass
/// matrix, gravity and Coriolis factors, voltage-to-force gains), computed once: Dynamics() runs
/// four times a simulation step. Each is the subexpression the per-call formula had, in the same
/// order of operations, so hoisting them changed no bit of any trajectory.
struct TwrLagrangeConstants {
  explicit TwrLagrangeConstants(const RobotParameters& p);
  double M11, M22;  ///< mass-matrix diagonal
  double M11M22;    ///< M11 M22, the constant part of its determinant
  double two_n2Jm;  ///< 2 n^2 Jm: M12 = MLR cos(psi) - two_n2Jm
  double MLR;       ///< M L R (Coriolis: MLR sin(psi) psi_dot^2)
  double MgL;       ///< M g L (gravity: MgL sin(psi))
  double c;         ///< RobotParameters::c()
  double two_d_fw;  ///< 2 (d + fw)
  double two_d;     ///< 2 d
};

/// The accelerations (theta'', psi'') of the Lagrangian (Section 2.2) under generalised forces
/// (F_theta, F_psi), by solving the 2x2 mass-matrix system directly: written independently of the
/// SDC expressions so that tests comparing the two mean something. A template on the scalar so
/// that the recovery bound (analysis/recovery_bound.hpp) differentiates the same formula exactly
/// (T = Dual); for T = double these are the bits the models' Dynamics() always had.
template <class T>
void TwrForcedAccelerations(const TwrLagrangeConstants& q, const T& psi, const T& psi_dot,
                            const T& F_theta, const T& F_psi, T& theta_ddot, T& psi_ddot) {
  using std::cos;
  using std::sin;
  const T s = sin(psi), co = cos(psi);
  const T M12 = q.MLR * co - q.two_n2Jm;
  const T rhs1 = F_theta + q.MLR * s * psi_dot * psi_dot;
  const T rhs2 = F_psi + q.MgL * s;
  const T det = q.M11M22 - M12 * M12;
  theta_ddot = (q.M22 * rhs1 - M12 * rhs2) / det;
  psi_ddot = (-M12 * rhs1 + q.M11 * rhs2) / det;
}

/// The same under the sum of the motor voltages vs = v1 + v2 [V] (Section 2.3), at wheel rate
/// theta_dot and pitch rate psi_dot: Eq. (3)'s x2' and x4'.
template <class T>
void TwrVoltageAccelerations(const TwrLagrangeConstants& q, const T& theta_dot, const T& psi,
                             const T& psi_dot, const T& vs, T& theta_ddot, T& psi_ddot) {
  const T F_theta = q.c * vs - q.two_d_fw * theta_dot + q.two_d * psi_dot;
  const T F_psi = -q.c * vs + q.two_d * (theta_dot - psi_dot);
  TwrForcedAccelerations(q, psi, psi_dot, F_theta, F_psi, theta_ddot, psi_ddot);
}

/// Generalised forces (F_theta, F_psi) produced by motor voltages (v1, v2) at state x
/// (Section 2.3, after Yamamoto 2009). Only x2 and x4 are read.
Eigen::Vector2d VoltagesToForces(const RobotParameters& p, const ConstVecRef& x,
                                 const Eigen::Vector2d& v);

/// Section 2.2: four states, the generalised forces as inputs.
class TwrForceModel final : public SdcPlant {
 public:
  explicit TwrForceModel(const RobotParameters& p);
  Eigen::Index state_dim() const override { return 4; }
  Eigen::Index input_dim() const override { return 2; }
  void Factorise(const ConstVecRef& x, MatRef A, MatRef B) const override;
  void Dynamics(const ConstVecRef& x, const ConstVecRef& u, VecRef xdot) const override;
  std::string StateName(Eigen::Index i) const override;
  const RobotParameters& parameters() const { return p_; }

 private:
  RobotParameters p_;
  TwrCoefficients k_;
  TwrLagrangeConstants q_;
};

/// Which SDC factorisation of Eq. (3) TwrModel::Factorise returns (issue 20). The dynamics are
/// the same for every choice; A(x) is not, and with it the frozen Riccati equation and NFOC's law.
///
/// Only the centripetal terms c_i(x3) x4^2 sin(x3) of x2' and x4' (c_2 = M R L f21, c_4 =
/// M R L f22(x3), over the determinant a + b(x3)) have two smooth homes: the pitch-rate column
/// as (c_i x4 sin x3) x4, the paper's Eq. (3), or the pitch column as (c_i x4^2 sinc x3) x3.
/// The gravity terms in sin(x3) have only the pitch column (sin(x3) / x4 is not bounded), and
/// the damping and voltage terms are linear already. alpha puts the share alpha of each
/// centripetal term in the pitch-rate column and 1 - alpha in the pitch column; every alpha in
/// [0, 1] factorises f exactly, and the blend is affine in alpha (Cimen's SDC families).
struct TwrSdc {
  double alpha = 1.0;  ///< 1: the paper's (pitch-rate column); 0: the pitch column

  /// alpha finite and within [0, 1].
  bool IsValid(std::string* why) const;
  /// "paper", "pitch" or "alpha:A" (A printed to round-trip).
  std::string ToString() const;
  bool IsPaper() const { return alpha == 1.0; }
};
/// "paper" (alpha = 1), "pitch" (alpha = 0) or "alpha:A" with A in [0, 1].
/// @throws InputError naming @p field for an unknown name or an alpha outside [0, 1].
TwrSdc ParseTwrSdc(std::string_view text, std::string_view field = "sdc");

/// Eq. (3): five states (x5' = x1), the two motor voltages (v1, v2) as inputs. The flagship plant.
/// For tracking a wheel-angle reference r, the simulator runs this model on the error
/// coordinates (x1 - r, x2, x3, x4, x5): the dynamics do not depend on x1, so that is exact.
class TwrModel final : public SdcPlant {
 public:
  static constexpr Eigen::Index kStates = 5;
  static constexpr Eigen::Index kInputs = 2;

  /// @throws InputError("sdc", ...) for an invalid @p sdc.
  explicit TwrModel(const RobotParameters& p, const TwrSdc& sdc = {});
  Eigen::Index state_dim() const override { return kStates; }
  Eigen::Index input_dim() const override { return kInputs; }
  void Factorise(const ConstVecRef& x, MatRef A, MatRef B) const override;
  void Dynamics(const ConstVecRef& x, const ConstVecRef& u, VecRef xdot) const override;
  std::string StateName(Eigen::Index i) const override;

  /// Eq. (4): the model linearised at the upright equilibrium (the Jacobian of f at 0).
  void Linearised(Eigen::MatrixXd& A, Eigen::MatrixXd& B) const;

  const RobotParameters& parameters() const { return p_; }
  const TwrCoefficients& coefficients() const { return k_; }
  const TwrLagrangeConstants& lagrange_constants() const { return q_; }
  const TwrSdc& sdc() const { return sdc_; }

 private:
  RobotParameters p_;
  TwrCoefficients k_;
  TwrLagrangeConstants q_;
  TwrSdc sdc_;
};

}  // namespace nfoc
