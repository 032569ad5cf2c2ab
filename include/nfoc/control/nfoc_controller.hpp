#pragma once
// Nonlinear freezing optimal control (Section 3.2, also known as SDRE): at each update, freeze
// A(x), B(x) (and Q(x), R(x)) at the current state, solve the CARE, apply u = -R^-1 B' P x.
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "nfoc/control/controller.hpp"
#include "nfoc/model/plant.hpp"
#include "nfoc/riccati/care.hpp"
#include "nfoc/riccati/care_multiprecision.hpp"

namespace nfoc {

/// Warm-started gain update: consecutive updates see nearby states, so the previous P is close to
/// the new solution and a few Newton steps from it replace the Hamiltonian Schur solve. For
/// n <= 8 that is FixedCareSolver (stack matrices, a cubic prediction of P, a Lyapunov operator
/// inverted once and reused while it contracts, acceptance on both the residual and P's estimated
/// error (FixedCareOptions::correction_tolerance), a Lyapunov certificate of the closed loop);
/// beyond, Newton-Kleinman steps
/// on the reference workspace. Anything short of the tolerance (no certificate, no convergence in
/// max_iterations, a non-finite input) falls back to the reference SolveCare.
struct WarmStartOptions {
  bool enabled = true;
  /// Accept the warm P when CareRelativeResidual(P) is at or below this.
  double residual_tolerance = 1e-12;
  /// Correction steps allowed before falling back (each is one product with the inverse of the
  /// packed Lyapunov operator, or for n > 8 one Newton-Kleinman Lyapunov solve). 8, not 6: from
  /// the far starts of the 48 V run Newton needs 7 or 8, and a fallback then costs the wasted
  /// steps plus the reference solve (6 fell back 23 times per 10 000 updates there, 8 once).
  int max_iterations = 8;

  /// residual_tolerance in (0, 1), max_iterations in [1, 20]: false and a message naming the
  /// field otherwise.
  bool IsValid(std::string* why) const;
  /// @throws InputError("WarmStartOptions", why) when !IsValid(&why).
  void Validate() const;
};

/// Where double precision cannot certify a solution (the saturated robot's windup), NFOC solves
/// the frozen CARE in MPFR (MultiprecisionCareSolver) and forms u = -K x in that precision.
enum class PrecisionMode {
  kAuto,    ///< double first; else the working precision is raised until a solution certifies
  kDouble,  ///< double only: such an update fails (the run stops as kControlFailed)
  kFixed,   ///< double first; else exactly PrecisionOptions::bits, no raising
};

struct PrecisionOptions {
  PrecisionMode mode = PrecisionMode::kAuto;
  int bits = 256;        ///< kFixed: the working precision [bits]
  int start_bits = 128;  ///< kAuto: the first precision tried after double fails
  /// kAuto: the cap; beyond it the update fails as kPrecisionExhausted. The most the solver
  /// takes, so that the 48 V runs near the edge of the range are followed until the robot
  /// balances or falls (their first failures need more than half of it, BENCHMARKS.md
  /// section 4), at the cost of slow updates there.
  int max_bits = MultiprecisionCareOptions::kMaxBits;
  /// The multiprecision certificate's bound on the relative residual, in (0, 1); absent,
  /// WarmStartOptions::residual_tolerance (1e-12). Newton stops once it holds, so P carries an
  /// error of about this size that the wound-up loop amplifies in the trajectory, differently
  /// for runs that took different starts; a tighter bound isolates rounding.
  std::optional<double> residual_tolerance;
  /// Bits within [MultiprecisionCareOptions::kMinBits, kMaxBits], start_bits <= max_bits.
  bool IsValid(std::string* why) const;
  /// @throws InputError("precision", why) when !IsValid(&why).
  void Validate() const;
  /// "auto", "double" or the fixed number of bits.
  std::string ToString() const;
};
/// "auto", "double" or a whole number of bits in [64, 65536]. @throws InputError naming @p field.
PrecisionOptions ParsePrecision(std::string_view text, std::string_view field = "precision");

/// Updates by the precision that certified them, since the last Reset() (a run's own counts).
struct PrecisionCounts {
  long double_updates = 0;
  std::vector<std::pair<int, long>> multiprecision;  ///< (bits, updates), bits ascending
  int max_bits = 0;  ///< highest working precision that certified an update; 53 double only, 0 none
  long multiprecision_updates() const;
  /// Adds another run's counts (a sweep's total): counts summed, the highest precision kept.
  void Add(const PrecisionCounts& other);
};

/// What an NfocController's updates did (NfocController::stats()), for sweeps, benchmarks and
/// tuning. The warm counters run from construction; the precision counts from the last Reset().
struct NfocStats {
  /// Updates solved by the warm path, and updates where it was tried but the reference solve
  /// had to be used. Updates without a previous usable P count in neither.
  long warm_solves = 0;
  long warm_fallbacks = 0;
  /// Over the fixed-size (n <= 8) warm solves: correction steps taken, and how many of them
  /// refactorised the Lyapunov operator (the expensive kind).
  long warm_steps = 0;
  long warm_factorisations = 0;
  /// Multiprecision solves tried, one per precision tried for an update, and how many of them
  /// ran the full (sign-function) solve: no warm start certified and, below twice the held
  /// precision, none was merely short of precision. From construction.
  long multiprecision_solves = 0;
  long full_solves = 0;
  /// Updates by the precision that certified them, since the last Reset() (Simulate resets at
  /// the start of every run, so these are a run's own).
  PrecisionCounts precision;
};

namespace internal {
class FastCarePath;  // the fixed-size warm path, one instantiation per n <= 8
}

class NfocController final : public Controller {
 public:
  /// @p plant must outlive the controller. Q (n x n) symmetric PSD, R (m x m) symmetric PD.
  /// @throws InputError for wrong sizes or invalid options.
  NfocController(const SdcPlant& plant, const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                 CareOptions options = {}, WeightSchedule schedule = {});
  ~NfocController() override;

  Eigen::Index state_dim() const override { return plant_.state_dim(); }
  Eigen::Index input_dim() const override { return plant_.input_dim(); }
  std::string name() const override { return "nfoc"; }
  bool Compute(const ConstVecRef& x, VecRef u) override;
  /// Follows a plant with an extended state through its scaled coordinates, unless the precision
  /// mode is double (which cannot solve them).
  bool follows_scaled_state() const override;
  /// At exponent E > 0 the frozen CARE of the scaled coordinates, A_s, B_s, D_q Q D_q, R, is
  /// solved in MPFR (double cannot hold D_q Q D_q), the warm start carried across exponent
  /// changes, and u_s = -K_s s formed in the working precision. The weight schedule sees the
  /// extended state as +-DBL_MAX, past any saturation limit; a weight on it that vanishes there
  /// (Q_c's energy reading) cannot be followed and fails the update with that cause.
  bool ComputeScaled(const ConstVecRef& s, int exponent, VecRef u) override;
  /// The next update solves from scratch (the reference path), as the first one did.
  void Reset() override;
  const Eigen::MatrixXd& gain() const override { return ws_.K; }
  const CareSummary& last_summary() const override { return summary_; }

  /// Freezes at @p x and solves; the gain lands in gain(). Returns the summary.
  const CareSummary& UpdateGain(const ConstVecRef& x);

  /// What happens when the double-precision solve fails for numerical reasons (eigenvalues too
  /// near the imaginary axis, a singular basis, an inaccurate result). @throws InputError.
  void set_precision(const PrecisionOptions& options);
  const PrecisionOptions& precision() const { return precision_; }
  /// stats().precision.
  PrecisionCounts precision_counts() const;

  /// Warm start in front of the reference solve (on by default, see WarmStartOptions).
  /// @throws InputError for a tolerance outside (0, 1) or max_iterations outside [1, 20].
  void set_warm_start(const WarmStartOptions& options);
  const WarmStartOptions& warm_start() const { return warm_; }

  /// The counters of the updates so far (see NfocStats for what each counts and since when).
  NfocStats stats() const;

  /// The Riccati solution P of the last update (valid when last_summary() is usable).
  const Eigen::MatrixXd& riccati_solution() const { return ws_.P; }

  /// A(x), B(x) of the last update.
  const Eigen::MatrixXd& frozen_A() const { return A_; }
  const Eigen::MatrixXd& frozen_B() const { return B_; }

 private:
  const SdcPlant& plant_;
  Eigen::MatrixXd Q_, R_, A_, B_;
  CareOptions options_;
  WeightSchedule schedule_;
  CareWorkspace ws_;
  CareSummary summary_;
  PrecisionOptions precision_;
  std::unique_ptr<MultiprecisionCareSolver> mp_;  // made at the first update double cannot solve
  bool mp_active_ = false;                        // the last update was solved by mp_
  int mp_bits_ = 0;                               // where the next multiprecision update starts
  int mp_streak_ = 0;                             // updates certified at mp_bits_ in a row
  int mp_failed_lower_ = 0;  // tries at a lower precision failed in a row: each doubles the wait
  long double_updates_ = 0;
  std::vector<std::pair<int, long>> mp_counts_;  // (bits, updates), bits ascending
  Eigen::MatrixXd P_before_;  // the last usable P, kept across a failed reference solve
  WarmStartOptions warm_;
  bool have_previous_P_ = false;    // ws_.P holds the last usable solution
  bool weights_symmetric_ = false;  // of Q_ and R_, checked when they change
  // summary_ was written whole by CertifiedSummary, and since then only its residual and steps.
  bool summary_certified_ = false;
  long warm_solves_ = 0;
  long warm_fallbacks_ = 0;
  long warm_steps_ = 0;
  long warm_factorisations_ = 0;
  long multiprecision_solves_ = 0;
  long full_solves_ = 0;
  std::unique_ptr<internal::FastCarePath> fast_;  // null for n > 8 or m > 8

  bool TryWarmUpdate();
  bool TryFixedSizeUpdate();
  void CertifiedSummary(double residual, int steps);
  void MultiprecisionUpdate(const ConstVecRef& x, bool have_double_start, int exponent = 0);
  // x6 (the extended state) at the last usable update, as mantissa and binary exponent: the
  // multiprecision warm start is scaled by how far it moved since.
  double last_ext_ = 0.0;
  int last_ext_exponent_ = 0;
  void NoteExtendedState(const ConstVecRef& x, int exponent);
  Eigen::VectorXd start_scale_;
  Eigen::VectorXd x_schedule_;  // ComputeScaled's state as the weight schedule sees it
  Eigen::VectorXi q_exp_;       // the weights' exponents of the scaled coordinates
};

}  // namespace nfoc
