#pragma once
// The physical bound on the robot's stabilisation range (issue 20): the largest initial pitch
// (other states zero) from which SOME voltage history |v1| = |v2| = |v| <= lambda brings the
// robot upright. No controller can do better; analysis/recovery_bound.hpp computes it.
//
// "Upright" is a box on z = (x2, x3, x4) = (theta_dot, psi, psi_dot). The dynamics of Eq. (3)
// do not depend on x1 (wheel angle) or x5 (its integral), so at the hand-over the LQR's
// reference is the wheel angle where the robot stands (x1 = x5 = 0). The box is certified when
// it lies inside the LQR's ellipsoid {x' P x <= c}, c = lambda^2 / max_r k_r P^-1 k_r', on
// which |K x| <= lambda: the linearised closed loop (Eq. 4) stays there unsaturated and
// converges. That certificate is the linearised model's; the box is small (1 deg by default)
// where Eq. (3) and Eq. (4) differ by O(psi^2).
#include <optional>
#include <string>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "nfoc/analysis/recovery_bound.hpp"
#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/model.hpp"
#include "nfoc/twr/parameters.hpp"

namespace nfoc {

/// Eq. (3) on z = (theta_dot, psi, psi_dot), both motors at v [V].
class TwrRecoveryDynamics final : public RecoveryDynamics {
 public:
  explicit TwrRecoveryDynamics(const TwrModel& model) : q_(model.lagrange_constants()) {}
  int state_dim() const override { return 3; }
  void Rate(const double* z, double v, double* zdot) const override { Eval(z, v, zdot); }
  void Rate(const RecoveryDual* z, const RecoveryDual& v, RecoveryDual* zdot) const override {
    Eval(z, v, zdot);
  }
  void Rate(const RecoveryDual2* z, const RecoveryDual2& v, RecoveryDual2* zdot) const override {
    Eval(z, v, zdot);
  }

 private:
  template <class T>
  void Eval(const T* z, const T& v, T* zdot) const {
    TwrVoltageAccelerations(q_, z[0], z[1], z[2], T(2.0) * v, zdot[0], zdot[2]);
    zdot[1] = z[2];
  }
  TwrLagrangeConstants q_;
};

/// Eq. (4) on the same z: rows and columns (x2, x3, x4) of A, b = B (1, 1)'.
LinearRecoveryDynamics TwrLinearRecoveryDynamics(const TwrModel& model);

/// The target box's half-widths, in the interface's degrees.
struct TwrRecoveryBox {
  double wheel_rate_deg_s = 10.0;
  double pitch_deg = 1.0;
  double pitch_rate_deg_s = 5.0;
  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range; Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  /// @throws InputError("box", ...) unless each is positive and finite.
  void Validate() const;
  Eigen::VectorXd Radians() const;  ///< (x2, x3, x4) half-widths [rad/s, rad, rad/s]
};

struct TwrBoundOptions {
  std::optional<double> saturation_V;  ///< lambda [V]; none: unlimited
  TwrRecoveryBox box;
  bool linearised = false;  ///< Eq. (4) instead of Eq. (3)
  double lo_deg = 0.0;
  double hi_deg = 135.0;  ///< the range criterion's divergence limit
  double resolution_deg = 0.01;
  double horizon_s = 4.0;
  int intervals = 200;
  int substeps = 10;  ///< RK4 steps per interval: dt = horizon / (intervals substeps) = 2 ms
  /// The finer replay's step is the NLP's divided by this (the NLP's own step is replayed too).
  int replay_refinement = 8;
  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range; Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  /// @throws InputError naming the field (saturation, box, resolution, ...).
  void Validate() const;
};

struct TwrBoxCertificate {
  bool certified = false;
  /// max over the box's vertices of x' P x / c: at most 1 when certified (0 when unlimited).
  double level_ratio = 0.0;
};

/// The box against the LQR (LOC) design of @p weights on @p model's Eq. (4).
TwrBoxCertificate CertifyTwrBox(const TwrModel& model, const TwrWeights& weights,
                                const TwrRecoveryBox& box, std::optional<double> saturation_V);

/// Hu and Lin's null-controllable slab for Eq. (4): with one real unstable pole p, left
/// eigenvector w and input column b, |w'z| < |w'b| lambda / p; for z = (0, psi, 0) the largest
/// pitch is |w'b| lambda / (p |w_psi|) [deg].
double TwrSlabBoundDeg(const TwrModel& model, double saturation_V);

/// The optimal history replayed in the simulator (sim/simulate.hpp, kRk4, control held per
/// step) on Eq. (3) or (4): the end state's largest |z_i| / box_i.
struct TwrReplay {
  int substeps = 1;        ///< RK4 steps per NLP interval
  double end_ratio = 0.0;  ///< <= 1: in the box
  Eigen::VectorXd end_z;   ///< (x2, x3, x4) at T
};

struct TwrBoundResult {
  RecoveryBoundResult search;                     ///< over the pitch in degrees
  std::optional<double> bound_deg;                ///< the last recoverable pitch
  std::optional<double> first_unrecoverable_deg;  ///< none when all were recoverable
  std::optional<double> slab_deg;  ///< Eq. (4)'s closed form at the same lambda (limited only)
  TwrBoxCertificate certificate;
  std::optional<TwrReplay> replay, replay_fine;  ///< of the minimum-time history
  bool ok() const { return search.ok(); }
};

/// @throws InputError for invalid options or parameters.
TwrBoundResult ComputeTwrBound(const RobotParameters& params, const TwrWeights& weights,
                               const TwrBoundOptions& options);

/// Replays @p s (from pitch @p pitch_deg) with @p substeps RK4 steps per interval.
TwrReplay ReplayTwrRecovery(const TwrModel& model, bool linearised, double pitch_deg,
                            const RecoverySolution& s, const TwrRecoveryBox& box, int substeps);

/// The history written for the bound: the minimum-time recovery, or where that solve failed,
/// the feasible recovery found at the limit; nullptr when neither is recoverable.
const RecoverySolution* TwrBoundHistory(const TwrBoundResult& r);

/// A recovery history at the bound as CSV: t,v,theta_dot,psi,psi_dot (s, V, rad/s, rad,
/// rad/s); v on row k is held over [t_k, t_{k+1}) (the last row repeats it).
std::string TwrRecoveryCsv(const RecoverySolution& s);

/// Writes bound.csv (the history above) and bound.png/svg (voltage and states against time) into
/// @p dir. Returns "" or why there is no figure (gnuplot missing or failing); the CSV is written
/// either way. @throws InputError("out", ...) when @p dir cannot be written.
std::string WriteTwrBound(const TwrBoundResult& r, const TwrBoundOptions& options,
                          const std::string& dir);

/// What WriteTwrBound wrote, for the reports: @p dir as the caller gave it, and its return value.
struct TwrBoundFiles {
  std::string dir;
  std::string figure_problem;  ///< "" when bound.png/svg were drawn
};

/// Returns `nfoc bound --json`'s object: status, saturation_V, model, bound_deg,
/// first_unrecoverable_deg, slab_deg (null when absent), resolution_deg, search_hi_deg, box (its
/// half-widths, lqr_certified, lqr_level_ratio), horizon_s, intervals, failed_at_deg and
/// failure_reason (when the search failed), minimum_time (when solved), history, the replays'
/// end ratios and every probe; with @p files (only when r.ok()), csv and figure_problem too.
nlohmann::json TwrBoundJson(const TwrBoundResult& r, const TwrBoundOptions& options,
                            const TwrBoundFiles* files = nullptr);

/// Returns `nfoc bound`'s text, one '\n'-terminated line each: the model, limit and box, the
/// bound or why there is none, the closed form, the minimum time, the replays, the count of
/// NLP solves and, with @p files (only when r.ok()), what was written.
std::string TwrBoundReport(const TwrBoundResult& r, const TwrBoundOptions& options,
                           const TwrBoundFiles* files = nullptr);

}  // namespace nfoc
