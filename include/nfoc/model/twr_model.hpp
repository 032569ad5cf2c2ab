#pragma once
// The planar two-wheel robot of the paper, Section 2: yaw neglected, x = [theta, theta_dot, psi,
// psi_dot] (+ x5 = integral of the wheel-angle error for tracking). x3 = psi is the body pitch.
#include <Eigen/Core>

#include "nfoc/model/parameters.hpp"
#include "nfoc/model/plant.hpp"

namespace nfoc {

/// sin(x)/x, accurate to rounding for every x including 0 (reading-notes item 3).
double Sinc(double x);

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

/// Eq. (3): five states (x5' = x1), the two motor voltages (v1, v2) as inputs. The flagship plant.
/// For tracking a wheel-angle reference r, the simulator runs this model on the error
/// coordinates (x1 - r, x2, x3, x4, x5): the dynamics do not depend on x1, so that is exact.
class TwrModel final : public SdcPlant {
 public:
  static constexpr Eigen::Index kStates = 5;
  static constexpr Eigen::Index kInputs = 2;

  explicit TwrModel(const RobotParameters& p);
  Eigen::Index state_dim() const override { return kStates; }
  Eigen::Index input_dim() const override { return kInputs; }
  void Factorise(const ConstVecRef& x, MatRef A, MatRef B) const override;
  void Dynamics(const ConstVecRef& x, const ConstVecRef& u, VecRef xdot) const override;
  std::string StateName(Eigen::Index i) const override;

  /// Eq. (4): the model linearised at the upright equilibrium (the Jacobian of f at 0).
  void Linearised(Eigen::MatrixXd& A, Eigen::MatrixXd& B) const;

  const RobotParameters& parameters() const { return p_; }
  const TwrCoefficients& coefficients() const { return k_; }

 private:
  RobotParameters p_;
  TwrCoefficients k_;
  TwrLagrangeConstants q_;
};

}  // namespace nfoc
