#pragma once
// The largest initial condition from which ANY admissible input brings an unstable system back:
// a bound no controller can beat, computed as an optimal-control feasibility problem.
//
// For z' = f(z, v), one input with |v| <= lambda, and a target box |z_i| <= box_i, the recovery
// problem from z(0) = z0 is transcribed directly: N intervals of equal length h = T / N, the
// input held on each (v_k), and the defects
//     z_{k+1} - Phi(z_k, v_k, h) = 0,   k = 0 .. N-1,
// Phi = m classical RK4 steps of h / m: the simulator's kRk4 (control held per step) at
// dt = h / m. The sub-steps keep the NLP small while dt resolves the fast poles (the robot's
// linearisation has one at -277 /s: RK4 at h = 0.02 s is unstable there).
// Two NLPs, both solved by IPOPT with exact first and second derivatives (forward-mode Dual,
// and Dual over Dual, through the RK4 steps):
//  - feasibility, T = horizon fixed: minimise s in [0, 1] subject to z_0 = (1 - s) z0 and
//    |z_N,i| <= box_i. s = 1 (upright from the start) is always feasible, and every feasible
//    trajectory ends in the box, so the NLP stays well scaled however far z0 is from
//    recoverable. s* = 0 (to the solver's tolerance): z0 is recoverable within the horizon;
//    s* > 0: only (1 - s*) z0 is (locally: IPOPT finds a local optimum, so a "not recoverable"
//    is what the search could not improve on).
//  - minimum time, s = 0: minimise T in [min_time, horizon], warm-started from a feasible point.
// A run that IPOPT does not bring to an optimum is a typed failure (kSolverFailed, with IPOPT's
// status), never a verdict.
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "nfoc/analysis/forward_dual.hpp"

namespace nfoc {

/// Directions of the Jacobian of one RK4 step: the n states, the input and the interval length.
inline constexpr int kRecoveryDirections = 5;
using RecoveryDual = Dual<kRecoveryDirections>;
/// Forward over forward: d[i].d[j] is a second derivative (the Lagrangian's exact Hessian).
using RecoveryDual2 = Dual<kRecoveryDirections, RecoveryDual>;

/// z' = f(z, v) with one scalar input. At most kRecoveryDirections - 2 states.
class RecoveryDynamics {
 public:
  virtual ~RecoveryDynamics() = default;
  virtual int state_dim() const = 0;
  /// zdot = f(z, v); z and zdot hold state_dim() entries.
  virtual void Rate(const double* z, double v, double* zdot) const = 0;
  /// The same in duals (for the exact Jacobian) and nested duals (for the exact Hessian).
  virtual void Rate(const RecoveryDual* z, const RecoveryDual& v, RecoveryDual* zdot) const = 0;
  virtual void Rate(const RecoveryDual2* z, const RecoveryDual2& v, RecoveryDual2* zdot) const = 0;
};

/// x' = a x + b u, the scalar test system: null-controllable set |x| < b lambda / a (a, b > 0).
class ScalarRecoveryDynamics final : public RecoveryDynamics {
 public:
  ScalarRecoveryDynamics(double a, double b) : a_(a), b_(b) {}
  int state_dim() const override { return 1; }
  void Rate(const double* z, double v, double* zdot) const override {
    zdot[0] = a_ * z[0] + b_ * v;
  }
  void Rate(const RecoveryDual* z, const RecoveryDual& v, RecoveryDual* zdot) const override {
    zdot[0] = a_ * z[0] + b_ * v;
  }
  void Rate(const RecoveryDual2* z, const RecoveryDual2& v, RecoveryDual2* zdot) const override {
    zdot[0] = a_ * z[0] + b_ * v;
  }

 private:
  double a_, b_;
};

/// z' = A z + b v for any (A, b), n <= kRecoveryDirections - 2.
class LinearRecoveryDynamics final : public RecoveryDynamics {
 public:
  /// @throws InputError("A", ...) / ("b", ...) on sizes or non-finite entries.
  LinearRecoveryDynamics(Eigen::MatrixXd A, Eigen::VectorXd b);
  int state_dim() const override { return static_cast<int>(A_.rows()); }
  void Rate(const double* z, double v, double* zdot) const override;
  void Rate(const RecoveryDual* z, const RecoveryDual& v, RecoveryDual* zdot) const override;
  void Rate(const RecoveryDual2* z, const RecoveryDual2& v, RecoveryDual2* zdot) const override;

 private:
  template <class T>
  void Eval(const T* z, const T& v, T* zdot) const;
  Eigen::MatrixXd A_;
  Eigen::VectorXd b_;
};

struct RecoveryOptions {
  /// |v| <= input_limit; +infinity: unlimited. > 0.
  double input_limit = 1.0;
  /// Half-widths of the target box, one per state, each > 0 (infinity: that state is free).
  Eigen::VectorXd box;
  double horizon = 4.0;    ///< T of the feasibility problem and the largest minimum time [s], > 0
  double min_time = 1e-3;  ///< smallest T the minimum-time problem may take [s], in (0, horizon)
  int intervals = 200;     ///< N, in [2, 100000]
  int substeps = 10;       ///< m: RK4 steps per interval, in [1, 1000]
  /// s* at or below this is "recoverable". Well above IPOPT's tol, well below any real shortfall.
  double feasibility_tolerance = 1e-6;
  double solver_tolerance = 1e-9;  ///< IPOPT's tol (scaled optimality)
  /// IPOPT's constr_viol_tol: the largest defect (and box violation) accepted at a solution.
  double defect_tolerance = 1e-10;
  int max_iterations = 3000;
  /// @p dim: the dynamics' state dimension. @throws InputError naming the field.
  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range for a @p dim-dimensional box; Validate(dim) throws that as InputError(field, what).
  bool IsValid(int dim, std::string* why) const;
  void Validate(int dim) const;
};

enum class RecoveryStatus {
  kRecoverable,     ///< s* <= feasibility_tolerance (feasibility) / the optimum found (min time)
  kNotRecoverable,  ///< IPOPT converged with s* > tolerance, or proved the problem infeasible
  kSolverFailed,    ///< IPOPT stopped without a solution (iterations, restoration, ...)
};
const char* ToString(RecoveryStatus status);
/// Inverts ToString. @throws InputError(field) for any other name, listing the accepted ones.
RecoveryStatus ParseRecoveryStatus(std::string_view name, std::string_view field = "status");

struct RecoverySolution {
  RecoveryStatus status = RecoveryStatus::kSolverFailed;
  std::string solver_status;  ///< IPOPT's ApplicationReturnStatus, e.g. "Solve_Succeeded"
  double shortfall = 0.0;     ///< s*: only (1 - s*) z0 is recoverable (0: z0 itself is)
  double time = 0.0;          ///< T [s]
  double max_defect = 0.0;    ///< max |z_{k+1} - Phi(z_k, v_k, h)|, recomputed in double
  int iterations = 0;
  Eigen::VectorXd t;  ///< N + 1 knots [s]
  Eigen::MatrixXd z;  ///< n x (N + 1)
  Eigen::VectorXd v;  ///< N: the input held on [t_k, t_{k+1})
};

/// Feasibility from @p z0. @p warm: a previous solution (its t, z, v) to start from; its first
/// state is replaced by z0. @throws InputError for invalid options or z0.
RecoverySolution SolveRecoveryFeasibility(const RecoveryDynamics& f, const Eigen::VectorXd& z0,
                                          const RecoveryOptions& options,
                                          const RecoverySolution* warm = nullptr);

/// Minimum time from z0, started from a recoverable @p feasible solution of the same z0.
RecoverySolution SolveRecoveryMinimumTime(const RecoveryDynamics& f, const Eigen::VectorXd& z0,
                                          const RecoveryOptions& options,
                                          const RecoverySolution& feasible);

/// One interval of the transcription: @p substeps RK4 steps of h / substeps, v held.
void RecoveryInterval(const RecoveryDynamics& f, int substeps, const double* z, double v, double h,
                      double* out);

struct RecoveryBoundOptions {
  double lo = 0.0;           ///< the bisection's lower end (expected recoverable)
  double hi = 1.0;           ///< its upper end
  double resolution = 1e-3;  ///< stop when hi - lo <= resolution; > 0
  RecoveryOptions recovery;
  /// @throws InputError naming the field.
  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range for a @p dim-dimensional box; Validate(dim) throws that as InputError(field, what).
  bool IsValid(int dim, std::string* why) const;
  void Validate(int dim) const;
};

struct RecoveryProbe {
  double value = 0.0;
  RecoveryStatus status = RecoveryStatus::kSolverFailed;
  std::string solver_status;
  double shortfall = 0.0;
  int iterations = 0;
};

enum class RecoveryBoundStatus {
  kBracketed,        ///< last_recoverable < bound < first_unrecoverable, within the resolution
  kAllRecoverable,   ///< hi itself is recoverable: the bound is at least hi
  kNoneRecoverable,  ///< lo is not recoverable
  kSolverFailed,     ///< the solver failed at failed_at (why: failure_reason); no bound
};
const char* ToString(RecoveryBoundStatus status);
/// Inverts ToString. @throws InputError(field) for any other name, listing the accepted ones.
RecoveryBoundStatus ParseRecoveryBoundStatus(std::string_view name,
                                             std::string_view field = "status");

struct RecoveryBoundResult {
  RecoveryBoundStatus status = RecoveryBoundStatus::kSolverFailed;
  std::optional<double> last_recoverable;
  std::optional<double> first_unrecoverable;
  std::optional<double> failed_at;
  std::string failure_reason;
  std::vector<RecoveryProbe> probes;  ///< in evaluation order
  /// The feasibility solution at last_recoverable and the minimum-time one from there.
  std::optional<RecoverySolution> at_limit, minimum_time;
  int minimum_time_attempts = 1;  ///< 2 when the warm-started minimum-time solve failed
  bool ok() const {
    return status == RecoveryBoundStatus::kBracketed ||
           status == RecoveryBoundStatus::kAllRecoverable;
  }
};

/// Bisection on a scalar c for the largest recoverable z0 = initial(c), each probe warm-started
/// from the last recoverable solution, each step aimed at the estimate the last unrecoverable
/// probe gives (exact for z0 = c d; any other map only makes the aim worse, never the bracket
/// wrong), until the bracket is within the resolution. @throws InputError for invalid options.
RecoveryBoundResult FindRecoveryBound(const RecoveryDynamics& f,
                                      const std::function<Eigen::VectorXd(double)>& initial,
                                      const RecoveryBoundOptions& options);

}  // namespace nfoc
