#pragma once
// Whether the robot falls whatever its motors do: from z0 = (theta_dot, psi, psi_dot), for EVERY
// voltage history with |v1|, |v2| <= lambda, |psi| passes the criterion's max_pitch within the
// horizon. Where a run stops because the controller cannot form a control (NFOC's precision
// cap), this says whether the stop hid anything: from a state beyond recovery the robot falls
// whatever control the solver would have found, so the run's fate is the fall.
//
// The proof is a validated enclosure of the differential inclusion z' in f(z, V) of Eq. (3),
// V = [-2 lambda, 2 lambda] the sum of the voltages, in interval arithmetic with outward rounding
// (MPFI through Boost.Multiprecision). The set Z_k at t_k = k h is a zonotope in the coordinates
// (theta_dot, psi, p) of Flow (fall_certificate.cpp: p is the momentum the motors cannot change).
// An a-priori box B whose interior holds hull(Z_k) + [0, h] F(B) holds every solution over
// [t_k, t_k + h] (each is z_k plus the integral of f over a path in B). Z_{k+1} is Z_k mapped by
// the linearisation at its centre, the step's mean voltage a new generator, and an interval
// remainder: Taylor's third order over the hull and the path's drift within B. The robot has
// fallen by t_{k+1} when Z_{k+1}'s pitch interval lies wholly beyond +-max_pitch. The sets only
// grow: it proves falls decided within tens of milliseconds, and otherwise says "not proved",
// never "recoverable".
// First, the constant histories +lambda, 0 and -lambda are simulated: where one keeps |psi|
// within the limit over the horizon, no proof exists and the enclosure is not tried.
#include <string>

#include <Eigen/Core>

#include "nfoc/twr/model.hpp"

namespace nfoc {

struct FallCertificateOptions {
  double max_pitch_deg = 135.0;  ///< the fall: |psi| beyond this (StabilityCriterion's), (0, 180]
  /// The longest time the enclosure is followed [s], > 0. Its boxes outgrow any proof within a
  /// few tens of milliseconds, and a fall decided later is not one the stop decided.
  double horizon_s = 0.05;
  double step_s = 5e-5;  ///< h [s], in (0, horizon_s]
  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range; Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  void Validate() const;
};

struct FallCertificate {
  bool falls = false;  ///< proved: every admissible voltage history passes max_pitch
  /// falls: every solution has |psi| > max_pitch at this time after z0 [s] (it passed the limit
  /// by then); else the time the enclosure was followed to.
  double by_s = 0.0;
  int steps = 0;
  /// Not proved: why ("a constant ... V keeps |psi| <= ...", "no a-priori box", the horizon).
  std::string why;
  /// One clause: "no |v| <= 48 V keeps |psi| <= 135 deg: every voltage history passes it within
  /// 0.0123 s (validated enclosure)" or "fall not proved: <why>".
  std::string Describe(double lambda_V, double max_pitch_deg) const;
};

/// The certificate for the robot @p model from z0 = (theta_dot [rad/s], psi [rad], psi_dot [rad/s])
/// with both motors within +-@p lambda_V (> 0 and finite). The wheel angle and its integral do
/// not enter Eq. (3). @throws InputError("lambda" / "z0" / an option's field) on bad input.
FallCertificate CertifyFall(const TwrModel& model, double lambda_V, const Eigen::Vector3d& z0,
                            const FallCertificateOptions& options);

}  // namespace nfoc
