#pragma once
// A generic plant in state-dependent-coefficient (SDC) form, x' = A(x) x + B(x) u.
// NFOC needs only Factorise(); the simulator integrates Dynamics(). They are separate on purpose:
// a factorisation is a design choice (many A(x) give the same f), the dynamics are not.
#include <cmath>
#include <functional>
#include <string>

#include <Eigen/Core>

namespace nfoc {

using VecRef = Eigen::Ref<Eigen::VectorXd>;
using ConstVecRef = Eigen::Ref<const Eigen::VectorXd>;
using MatRef = Eigen::Ref<Eigen::MatrixXd>;
using ConstMatRef = Eigen::Ref<const Eigen::MatrixXd>;

/// sin(x)/x, accurate to rounding for every x including 0: the term SDC factorisations divide
/// by a state with (reading-notes item 3). Below 1e-4 the two-term series is exact to rounding.
inline double Sinc(double x) {
  return std::abs(x) < 1e-4 ? 1.0 - x * x / 6.0 : std::sin(x) / x;
}

/// Optional state-dependent weights of the optimal-control problem posed on a plant: writes
/// Q(x) (n x n) and R(x) (m x m) in place, already sized.
using WeightSchedule = std::function<void(const ConstVecRef& x, MatRef Q, MatRef R)>;

class SdcPlant {
 public:
  virtual ~SdcPlant() = default;

  virtual Eigen::Index state_dim() const = 0;
  virtual Eigen::Index input_dim() const = 0;

  /// Writes A(x) (state_dim x state_dim) and B(x) (state_dim x input_dim). Must not allocate.
  virtual void Factorise(const ConstVecRef& x, MatRef A, MatRef B) const = 0;

  /// Writes x' = f(x, u), the dynamics the simulator integrates. Must not allocate.
  virtual void Dynamics(const ConstVecRef& x, const ConstVecRef& u, VecRef xdot) const = 0;

  /// The input the physical actuators see when input @p u is applied at state @p x. For most
  /// plants that is u itself; a saturation-augmented plant maps its artificial input to phi(x6).
  virtual Eigen::Index physical_input_dim() const { return input_dim(); }
  virtual void PhysicalInput(const ConstVecRef& /*x*/, const ConstVecRef& u, VecRef v) const {
    v = u;
  }

  /// Range extension (optional), for a state that may leave double's range (the
  /// saturation-augmented model's x6, wound up past 1e300 V). A plant returning i >= 0 here is
  /// also simulated in scaled coordinates s = D^-1 x, u_s = 2^-E u, D = diag(1, .., 2^E at i, ..
  /// 1), for an exponent E >= 0 the simulator keeps: multiplying by a power of two is exact, so
  /// the scaled run is the unscaled one without its overflow. The *Scaled forms take s and E:
  ///   FactoriseScaled: A_s = D^-1 A(x) D and B_s = 2^E D^-1 B(x) (both of ordinary size);
  ///   DynamicsScaled:  s' = D^-1 f(D s, 2^E u_s);
  ///   PhysicalInputScaled: the physical input at x = D s under u = 2^E u_s.
  /// With E = 0 each must equal its unscaled form. A controller's cost x'Qx + u'Ru, divided by
  /// 2^2E, is s' D_q Q D_q s + u_s' R u_s with D_q = 2^-E D: exponents -E except 0 at i.
  virtual Eigen::Index extended_state() const { return -1; }
  /// Where |x_i| is above this, the extended state's one-step relative change counts in
  /// SimulationResult's step measures (the saturation plant: lambda, past which x6 is windup;
  /// below it x6 is an ordinary state that passes through zero). 0: every nonzero sample counts.
  virtual double extended_state_scale() const { return 0.0; }
  /// The input j with x_i' = u_j, i the extended state (the saturation plant's w), or -1: what
  /// SimulationOptions::hold = ControlHold::kExtendedRate holds as a rate of x_i.
  virtual Eigen::Index extended_state_input() const { return -1; }
  virtual void FactoriseScaled(const ConstVecRef& s, int /*exponent*/, MatRef A, MatRef B) const {
    Factorise(s, A, B);
  }
  virtual void DynamicsScaled(const ConstVecRef& s, int /*exponent*/, const ConstVecRef& u,
                              VecRef sdot) const {
    Dynamics(s, u, sdot);
  }
  virtual void PhysicalInputScaled(const ConstVecRef& s, int /*exponent*/, const ConstVecRef& u,
                                   VecRef v) const {
    PhysicalInput(s, u, v);
  }

  /// Short name of state i for tables and CSV headers.
  // append, not "x" + std::string: GCC 12's -O3 -Wrestrict false positive on the latter fails
  // consumers built with -Werror.
  virtual std::string StateName(Eigen::Index i) const {
    return std::string("x").append(std::to_string(i + 1));
  }
};

/// Central-difference Jacobians of f at (x0, u0): A = df/dx, B = df/du. Step h relative to
/// max(1, |x_i|). A check on analytic linearisations, not a design tool.
void LineariseNumerically(const SdcPlant& plant, const ConstVecRef& x0, const ConstVecRef& u0,
                          Eigen::MatrixXd& A, Eigen::MatrixXd& B, double h = 1e-6);

}  // namespace nfoc
