#include "nfoc/analysis/recovery_bound.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include <fmt/format.h>
#include <IpIpoptApplication.hpp>
#include <IpSolveStatistics.hpp>
#include <IpTNLP.hpp>

#include "nfoc/error.hpp"

namespace nfoc {

LinearRecoveryDynamics::LinearRecoveryDynamics(Eigen::MatrixXd A, Eigen::VectorXd b)
    : A_(std::move(A)), b_(std::move(b)) {
  if (A_.rows() < 1 || A_.rows() != A_.cols() || A_.rows() > kRecoveryDirections - 2)
    throw InputError("A", fmt::format("must be square with 1 to {} rows, is {} x {}",
                                      kRecoveryDirections - 2, A_.rows(), A_.cols()));
  internal::RequireSize("b", b_, A_.rows(), 1);
  internal::RequireAllFinite("A", A_);
  internal::RequireAllFinite("b", b_);
}

template <class T>
void LinearRecoveryDynamics::Eval(const T* z, const T& v, T* zdot) const {
  const int n = state_dim();
  for (int i = 0; i < n; ++i) {
    T s = b_(i) * v;
    for (int j = 0; j < n; ++j) s += A_(i, j) * z[j];
    zdot[i] = s;
  }
}

void LinearRecoveryDynamics::Rate(const double* z, double v, double* zdot) const {
  Eval(z, v, zdot);
}
void LinearRecoveryDynamics::Rate(const RecoveryDual* z, const RecoveryDual& v,
                                  RecoveryDual* zdot) const {
  Eval(z, v, zdot);
}
void LinearRecoveryDynamics::Rate(const RecoveryDual2* z, const RecoveryDual2& v,
                                  RecoveryDual2* zdot) const {
  Eval(z, v, zdot);
}

const char* ToString(RecoveryStatus status) {
  switch (status) {
    case RecoveryStatus::kRecoverable:
      return "recoverable";
    case RecoveryStatus::kNotRecoverable:
      return "not recoverable";
    case RecoveryStatus::kSolverFailed:
      return "solver failed";
  }
  return "unknown";
}

RecoveryStatus ParseRecoveryStatus(std::string_view name, std::string_view field) {
  return internal::ParseName(name, field,
                             {RecoveryStatus::kRecoverable, RecoveryStatus::kNotRecoverable,
                              RecoveryStatus::kSolverFailed});
}

const char* ToString(RecoveryBoundStatus status) {
  switch (status) {
    case RecoveryBoundStatus::kBracketed:
      return "bracketed";
    case RecoveryBoundStatus::kAllRecoverable:
      return "recoverable up to the search's end";
    case RecoveryBoundStatus::kNoneRecoverable:
      return "not recoverable at the search's start";
    case RecoveryBoundStatus::kSolverFailed:
      return "solver failed";
  }
  return "unknown";
}

RecoveryBoundStatus ParseRecoveryBoundStatus(std::string_view name, std::string_view field) {
  return internal::ParseName(
      name, field,
      {RecoveryBoundStatus::kBracketed, RecoveryBoundStatus::kAllRecoverable,
       RecoveryBoundStatus::kNoneRecoverable, RecoveryBoundStatus::kSolverFailed});
}

bool RecoveryOptions::IsValid(int dim, std::string* why) const {
  const auto check = [&]() -> FieldError {
    if (!(input_limit > 0.0)) return FieldError{"input_limit", "must be positive"};
    if (box.size() != dim)
      return FieldError{"box", fmt::format("needs {} half-widths, has {}", dim, box.size())};
    for (Eigen::Index i = 0; i < box.size(); ++i)
      if (!(box(i) > 0.0))
        return FieldError{"box", fmt::format("half-width {} must be positive, is {}", i, box(i))};
    if (FieldError e = internal::CheckPositive("horizon", horizon)) return e;
    if (!(min_time > 0.0 && min_time < horizon))
      return FieldError{"min_time", "must lie in (0, horizon)"};
    if (intervals < 2 || intervals > 100000)
      return FieldError{"intervals", "must lie in [2, 100000]"};
    if (substeps < 1 || substeps > 1000) return FieldError{"substeps", "must lie in [1, 1000]"};
    if (FieldError e = internal::CheckPositive("feasibility_tolerance", feasibility_tolerance))
      return e;
    if (FieldError e = internal::CheckPositive("solver_tolerance", solver_tolerance)) return e;
    if (FieldError e = internal::CheckPositive("defect_tolerance", defect_tolerance)) return e;
    if (max_iterations < 1) return FieldError{"max_iterations", "must be at least 1"};
    return {};
  };
  return internal::ReportValid(check(), why);
}

void RecoveryOptions::Validate(int dim) const {
  std::string why;
  if (!IsValid(dim, &why)) internal::ThrowIfInvalid(internal::SplitWhy(why));
}

bool RecoveryBoundOptions::IsValid(int dim, std::string* why) const {
  const auto check = [&]() -> FieldError {
    if (FieldError e = internal::CheckFinite("lo", lo)) return e;
    if (FieldError e = internal::CheckFinite("hi", hi)) return e;
    if (!(hi > lo)) return FieldError{"hi", "must exceed lo"};
    if (FieldError e = internal::CheckPositive("resolution", resolution)) return e;
    if (std::string w; !recovery.IsValid(dim, &w)) return internal::SplitWhy(w);
    return {};
  };
  return internal::ReportValid(check(), why);
}

void RecoveryBoundOptions::Validate(int dim) const {
  std::string why;
  if (!IsValid(dim, &why)) internal::ThrowIfInvalid(internal::SplitWhy(why));
}

namespace {

template <class T>
void Rk4Once(const RecoveryDynamics& f, int n, const T* z, const T& v, const T& h, T* out) {
  T k1[kRecoveryDirections], k2[kRecoveryDirections], k3[kRecoveryDirections],
      k4[kRecoveryDirections], w[kRecoveryDirections];
  f.Rate(z, v, k1);
  for (int i = 0; i < n; ++i) w[i] = z[i] + 0.5 * h * k1[i];
  f.Rate(w, v, k2);
  for (int i = 0; i < n; ++i) w[i] = z[i] + 0.5 * h * k2[i];
  f.Rate(w, v, k3);
  for (int i = 0; i < n; ++i) w[i] = z[i] + h * k3[i];
  f.Rate(w, v, k4);
  for (int i = 0; i < n; ++i) out[i] = z[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

// One interval: @p substeps RK4 steps of h / substeps under the held input.
template <class T>
void Rk4(const RecoveryDynamics& f, int n, int substeps, const T* z, const T& v, const T& h,
         T* out) {
  T w[kRecoveryDirections];
  for (int i = 0; i < n; ++i) w[i] = z[i];
  const T dt = h / static_cast<double>(substeps);
  for (int k = 0; k < substeps; ++k) {
    Rk4Once(f, n, w, v, dt, out);
    for (int i = 0; i < n; ++i) w[i] = out[i];
  }
}

enum class Mode { kFeasibility, kMinimumTime };

// Variables: z_0..z_N (n each), v_0..v_{N-1}, s, T; z_N bounded by the box. Constraints: the n N
// defects, then the n rows of z_0 = (1 - s) z0.
class RecoveryNlp final : public Ipopt::TNLP {
 public:
  RecoveryNlp(const RecoveryDynamics& f, const Eigen::VectorXd& z0, const RecoveryOptions& o,
              Mode mode, const RecoverySolution* start)
      : f_(f), z0_(z0), o_(o), mode_(mode), start_(start), n_(f.state_dim()), N_(o.intervals) {
    for (int i = 0; i < n_; ++i)
      if (std::isfinite(o.box(i))) boxed_.push_back(i);
  }

  RecoverySolution solution;

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g,
                    Ipopt::Index& nnz_h_lag, IndexStyleEnum& index_style) override {
    n = n_ * (N_ + 1) + N_ + 2;
    m = n_ * N_ + n_;
    nnz_jac_g = n_ * N_ * (n_ + 3) + 2 * n_;
    nnz_h_lag = N_ * (n_ + 2) * (n_ + 3) / 2;
    index_style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m,
                       Ipopt::Number* g_l, Ipopt::Number* g_u) override {
    constexpr double inf = 1e19;  // IPOPT's nlp_upper_bound_inf default
    for (int j = 0; j < n; ++j) x_l[j] = -inf, x_u[j] = inf;
    for (int i : boxed_) x_l[Z(N_, i)] = -o_.box(i), x_u[Z(N_, i)] = o_.box(i);
    const double lim = std::isfinite(o_.input_limit) ? o_.input_limit : inf;
    for (int k = 0; k < N_; ++k) x_l[V(k)] = -lim, x_u[V(k)] = lim;
    x_l[S()] = 0.0;
    x_u[S()] = mode_ == Mode::kFeasibility ? 1.0 : 0.0;
    if (mode_ == Mode::kFeasibility) {
      x_l[Tix()] = x_u[Tix()] = o_.horizon;
    } else {
      x_l[Tix()] = o_.min_time;
      x_u[Tix()] = o_.horizon;
    }
    for (int r = 0; r < n_ * N_; ++r) g_l[r] = g_u[r] = 0.0;
    for (int i = 0; i < n_; ++i) g_l[n_ * N_ + i] = g_u[n_ * N_ + i] = z0_(i);  // z_0 + s z0 = z0
    (void)m;
    return true;
  }

  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool, Ipopt::Number*,
                          Ipopt::Number*, Ipopt::Index, bool, Ipopt::Number*) override {
    if (!init_x) return true;
    std::fill(x, x + n, 0.0);
    const bool warm = start_ != nullptr && start_->z.rows() == n_ && start_->z.cols() == N_ + 1 &&
                      start_->v.size() == N_;
    // Cold: half of z0, decaying linearly to 0 (the box's centre), no input.
    const double s0 = mode_ == Mode::kMinimumTime ? 0.0 : warm ? 0.1 : 0.5;
    for (int k = 0; k <= N_; ++k)
      for (int i = 0; i < n_; ++i)
        x[Z(k, i)] =
            warm ? start_->z(i, k) : (1.0 - s0) * z0_(i) * (1.0 - static_cast<double>(k) / N_);
    for (int i = 0; i < n_; ++i) x[Z(0, i)] = (1.0 - s0) * z0_(i);
    const double lim = std::isfinite(o_.input_limit) ? o_.input_limit : 1e19;
    for (int k = 0; k < N_; ++k) x[V(k)] = warm ? std::clamp(start_->v(k), -lim, lim) : 0.0;
    x[S()] = s0;
    x[Tix()] = mode_ == Mode::kFeasibility || !warm ? o_.horizon : start_->time;
    return true;
  }

  bool eval_f(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number& obj) override {
    obj = mode_ == Mode::kFeasibility ? x[S()] : x[Tix()];
    return true;
  }

  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number*, bool, Ipopt::Number* g) override {
    std::fill(g, g + n, 0.0);
    g[mode_ == Mode::kFeasibility ? S() : Tix()] = 1.0;
    return true;
  }

  bool eval_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Number* g) override {
    const double h = x[Tix()] / N_;
    double next[kRecoveryDirections];
    for (int k = 0; k < N_; ++k) {
      RecoveryInterval(f_, o_.substeps, x + Z(k, 0), x[V(k)], h, next);
      for (int i = 0; i < n_; ++i) g[k * n_ + i] = x[Z(k + 1, i)] - next[i];
    }
    for (int i = 0; i < n_; ++i) g[n_ * N_ + i] = x[Z(0, i)] + z0_(i) * x[S()];
    return std::all_of(g, g + n_ * N_, [](double e) { return std::isfinite(e); });
  }

  bool eval_jac_g(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Index, Ipopt::Index,
                  Ipopt::Index* iRow, Ipopt::Index* jCol, Ipopt::Number* values) override {
    int e = 0;
    if (values == nullptr) {
      for (int k = 0; k < N_; ++k)
        for (int i = 0; i < n_; ++i) {
          const int r = k * n_ + i;
          for (int j = 0; j < n_; ++j) iRow[e] = r, jCol[e++] = Z(k, j);
          iRow[e] = r, jCol[e++] = V(k);
          iRow[e] = r, jCol[e++] = Tix();
          iRow[e] = r, jCol[e++] = Z(k + 1, i);
        }
      for (int i = 0; i < n_; ++i) {
        iRow[e] = n_ * N_ + i, jCol[e++] = Z(0, i);
        iRow[e] = n_ * N_ + i, jCol[e++] = S();
      }
      return true;
    }
    RecoveryDual z[kRecoveryDirections], next[kRecoveryDirections];
    const RecoveryDual h = RecoveryDual::Variable(x[Tix()], n_ + 1) / static_cast<double>(N_);
    for (int k = 0; k < N_; ++k) {
      for (int j = 0; j < n_; ++j) z[j] = RecoveryDual::Variable(x[Z(k, j)], j);
      const RecoveryDual v = RecoveryDual::Variable(x[V(k)], n_);
      Rk4(f_, n_, o_.substeps, z, v, h, next);
      for (int i = 0; i < n_; ++i) {
        for (int j = 0; j < n_; ++j) values[e++] = -next[i].d[j];
        values[e++] = -next[i].d[n_];
        values[e++] = -next[i].d[n_ + 1];
        values[e++] = 1.0;
      }
    }
    for (int i = 0; i < n_; ++i) values[e++] = 1.0, values[e++] = z0_(i);
    return true;
  }

  // The objective is linear and so are the initial rows: the Hessian of the Lagrangian is
  // -sum_i lambda_(k,i) d^2 Phi_i over each interval's variables (z_k, v_k, T), in that order,
  // which is also the order of their indices, so the local lower triangle is the global one.
  // T is shared: its entries repeat per interval, and IPOPT sums repeated entries.
  bool eval_h(Ipopt::Index, const Ipopt::Number* x, bool, Ipopt::Number, Ipopt::Index,
              const Ipopt::Number* lambda, bool, Ipopt::Index, Ipopt::Index* iRow,
              Ipopt::Index* jCol, Ipopt::Number* values) override {
    const int p = n_ + 2;
    auto global = [&](int k, int a) { return a < n_ ? Z(k, a) : a == n_ ? V(k) : Tix(); };
    int e = 0;
    if (values == nullptr) {
      for (int k = 0; k < N_; ++k)
        for (int a = 0; a < p; ++a)
          for (int b = 0; b <= a; ++b) iRow[e] = global(k, a), jCol[e++] = global(k, b);
      return true;
    }
    RecoveryDual2 z[kRecoveryDirections], next[kRecoveryDirections];
    auto seed = [](double value, int i) {
      RecoveryDual2 r = RecoveryDual2::Variable(RecoveryDual::Variable(value, i), i);
      return r;
    };
    const RecoveryDual2 h = seed(x[Tix()], n_ + 1) / static_cast<double>(N_);
    for (int k = 0; k < N_; ++k) {
      for (int j = 0; j < n_; ++j) z[j] = seed(x[Z(k, j)], j);
      const RecoveryDual2 v = seed(x[V(k)], n_);
      Rk4(f_, n_, o_.substeps, z, v, h, next);
      for (int a = 0; a < p; ++a)
        for (int b = 0; b <= a; ++b) {
          double sum = 0.0;
          for (int i = 0; i < n_; ++i) sum -= lambda[k * n_ + i] * next[i].d[a].d[b];
          values[e++] = sum;
        }
    }
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Ipopt::Index, const Ipopt::Number* x,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Index,
                         const Ipopt::Number*, const Ipopt::Number*, Ipopt::Number,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    RecoverySolution& s = solution;
    s.time = x[Tix()];
    s.shortfall = std::clamp(x[S()], 0.0, 1.0);
    s.t = Eigen::VectorXd::LinSpaced(N_ + 1, 0.0, s.time);
    s.z.resize(n_, N_ + 1);
    for (int k = 0; k <= N_; ++k)
      for (int i = 0; i < n_; ++i) s.z(i, k) = x[Z(k, i)];
    s.v.resize(N_);
    for (int k = 0; k < N_; ++k) s.v(k) = x[V(k)];
  }

 private:
  int Z(int k, int i) const { return k * n_ + i; }
  int V(int k) const { return n_ * (N_ + 1) + k; }
  int S() const { return n_ * (N_ + 1) + N_; }
  int Tix() const { return S() + 1; }

  const RecoveryDynamics& f_;
  const Eigen::VectorXd& z0_;
  const RecoveryOptions& o_;
  Mode mode_;
  const RecoverySolution* start_;
  int n_, N_;
  std::vector<int> boxed_;
};

const char* IpoptStatusName(Ipopt::ApplicationReturnStatus s) {
  using S = Ipopt::ApplicationReturnStatus;
  switch (s) {
    case S::Solve_Succeeded:
      return "Solve_Succeeded";
    case S::Solved_To_Acceptable_Level:
      return "Solved_To_Acceptable_Level";
    case S::Infeasible_Problem_Detected:
      return "Infeasible_Problem_Detected";
    case S::Search_Direction_Becomes_Too_Small:
      return "Search_Direction_Becomes_Too_Small";
    case S::Diverging_Iterates:
      return "Diverging_Iterates";
    case S::User_Requested_Stop:
      return "User_Requested_Stop";
    case S::Feasible_Point_Found:
      return "Feasible_Point_Found";
    case S::Maximum_Iterations_Exceeded:
      return "Maximum_Iterations_Exceeded";
    case S::Restoration_Failed:
      return "Restoration_Failed";
    case S::Error_In_Step_Computation:
      return "Error_In_Step_Computation";
    case S::Maximum_CpuTime_Exceeded:
      return "Maximum_CpuTime_Exceeded";
    case S::Not_Enough_Degrees_Of_Freedom:
      return "Not_Enough_Degrees_Of_Freedom";
    case S::Invalid_Problem_Definition:
      return "Invalid_Problem_Definition";
    case S::Invalid_Option:
      return "Invalid_Option";
    case S::Invalid_Number_Detected:
      return "Invalid_Number_Detected";
    default:
      return "Internal_Error";
  }
}

double MaxDefect(const RecoveryDynamics& f, int substeps, const RecoverySolution& s) {
  const int n = f.state_dim();
  const Eigen::Index N = s.v.size();
  double worst = 0.0, next[kRecoveryDirections];
  for (Eigen::Index k = 0; k < N; ++k) {
    RecoveryInterval(f, substeps, s.z.col(k).data(), s.v(k), s.time / static_cast<double>(N), next);
    for (int i = 0; i < n; ++i) worst = std::max(worst, std::abs(s.z(i, k + 1) - next[i]));
  }
  return worst;
}

RecoverySolution Solve(const RecoveryDynamics& f, const Eigen::VectorXd& z0,
                       const RecoveryOptions& o, Mode mode, const RecoverySolution* start) {
  o.Validate(f.state_dim());
  internal::RequireSize("z0", z0, f.state_dim(), 1);
  internal::RequireAllFinite("z0", z0);
  Ipopt::SmartPtr<RecoveryNlp> nlp = new RecoveryNlp(f, z0, o, mode, start);
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
  Ipopt::OptionsList& opt = *app->Options();
  opt.SetIntegerValue("print_level", 0);
  opt.SetStringValue("sb", "yes");  // no banner on stdout
  opt.SetNumericValue("tol", o.solver_tolerance);
  opt.SetNumericValue("constr_viol_tol", o.defect_tolerance);
  opt.SetNumericValue("acceptable_constr_viol_tol", o.defect_tolerance);
  opt.SetIntegerValue("max_iter", o.max_iterations);
  // IPOPT relaxes every bound, equalities too, by 1e-8 by default: the defects would be 1e-8.
  opt.SetNumericValue("bound_relax_factor", 0.0);

  if (start != nullptr) {
    opt.SetStringValue("warm_start_init_point", "yes");
    opt.SetNumericValue("mu_init", 1e-3);
  }
  RecoverySolution& s = nlp->solution;
  if (app->Initialize() != Ipopt::Solve_Succeeded) {
    s.status = RecoveryStatus::kSolverFailed;
    s.solver_status = "Ipopt initialisation failed";
    return s;
  }
  const Ipopt::ApplicationReturnStatus st = app->OptimizeTNLP(nlp);
  s.solver_status = IpoptStatusName(st);
  if (Ipopt::SmartPtr<Ipopt::SolveStatistics> stats = app->Statistics(); IsValid(stats))
    s.iterations = stats->IterationCount();
  const bool converged = st == Ipopt::Solve_Succeeded || st == Ipopt::Solved_To_Acceptable_Level;
  if (converged && s.z.size() > 0) {
    s.max_defect = MaxDefect(f, o.substeps, s);
    if (!(s.max_defect <= 10.0 * o.defect_tolerance)) {
      s.status = RecoveryStatus::kSolverFailed;
      s.solver_status += fmt::format(" but a defect of {:.3g}", s.max_defect);
    } else if (mode == Mode::kFeasibility) {
      s.status = s.shortfall <= o.feasibility_tolerance ? RecoveryStatus::kRecoverable
                                                        : RecoveryStatus::kNotRecoverable;
    } else {
      s.status = RecoveryStatus::kRecoverable;
    }
  } else if (st == Ipopt::Infeasible_Problem_Detected && mode == Mode::kFeasibility) {
    // s = 1 (start upright, stay there) is always feasible: IPOPT calling the problem
    // infeasible is a failure to find that, not a verdict.
    s.status = RecoveryStatus::kSolverFailed;
  } else {
    s.status = RecoveryStatus::kSolverFailed;
  }
  return s;
}

}  // namespace

void RecoveryInterval(const RecoveryDynamics& f, int substeps, const double* z, double v, double h,
                      double* out) {
  Rk4(f, f.state_dim(), substeps, z, v, h, out);
}

RecoverySolution SolveRecoveryFeasibility(const RecoveryDynamics& f, const Eigen::VectorXd& z0,
                                          const RecoveryOptions& options,
                                          const RecoverySolution* warm) {
  return Solve(f, z0, options, Mode::kFeasibility, warm);
}

RecoverySolution SolveRecoveryMinimumTime(const RecoveryDynamics& f, const Eigen::VectorXd& z0,
                                          const RecoveryOptions& options,
                                          const RecoverySolution& feasible) {
  return Solve(f, z0, options, Mode::kMinimumTime, &feasible);
}

RecoveryBoundResult FindRecoveryBound(const RecoveryDynamics& f,
                                      const std::function<Eigen::VectorXd(double)>& initial,
                                      const RecoveryBoundOptions& options) {
  options.Validate(f.state_dim());
  RecoveryBoundResult r;
  std::optional<RecoverySolution> best;
  // One probe: warm from the last recoverable solution, then cold if the solver fails.
  auto probe = [&](double c) {
    const Eigen::VectorXd z0 = initial(c);
    RecoverySolution s = SolveRecoveryFeasibility(f, z0, options.recovery, best ? &*best : nullptr);
    if (s.status == RecoveryStatus::kSolverFailed && best)
      s = SolveRecoveryFeasibility(f, z0, options.recovery, nullptr);
    r.probes.push_back({c, s.status, s.solver_status, s.shortfall, s.iterations});
    return s;
  };
  auto fail = [&](double c, const RecoverySolution& s) {
    r.status = RecoveryBoundStatus::kSolverFailed;
    r.failed_at = c;
    r.failure_reason = s.solver_status;
    return r;
  };
  double lo = options.lo, hi = options.hi;
  RecoverySolution s = probe(lo);
  if (s.status == RecoveryStatus::kSolverFailed) return fail(lo, s);
  if (s.status == RecoveryStatus::kNotRecoverable) {
    r.status = RecoveryBoundStatus::kNoneRecoverable;
    r.first_unrecoverable = lo;
    return r;
  }
  best = std::move(s);
  r.last_recoverable = lo;
  s = probe(hi);
  if (s.status == RecoveryStatus::kSolverFailed) return fail(hi, s);
  if (s.status == RecoveryStatus::kRecoverable) {
    best = std::move(s);
    r.last_recoverable = hi;
    r.status = RecoveryBoundStatus::kAllRecoverable;
  } else {
    r.first_unrecoverable = hi;
    // An unrecoverable probe at c also says how far it got: (1 - s*) c is recoverable (locally
    // the largest multiple of z0 that is). Probing a third of the resolution either side of that
    // estimate closes the bracket in two probes when it is right; where it is not (or falls
    // near an end of the bracket) the step is plain bisection, so the bracket always shrinks.
    double estimate = (1.0 - s.shortfall) * hi;
    while (hi - lo > options.resolution) {
      const double margin = 0.1 * options.resolution;  // each step shrinks the bracket by this
      double mid = 0.5 * (lo + hi);
      for (double c : {estimate - options.resolution / 3, estimate + options.resolution / 3})
        if (c > lo + margin && c < hi - margin) {
          mid = c;
          break;
        }
      s = probe(mid);
      if (s.status == RecoveryStatus::kSolverFailed) return fail(mid, s);
      if (s.status == RecoveryStatus::kRecoverable) {
        lo = mid;
        best = std::move(s);
      } else {
        hi = mid;
        estimate = (1.0 - s.shortfall) * mid;
      }
    }
    r.last_recoverable = lo;
    r.first_unrecoverable = hi;
    r.status = RecoveryBoundStatus::kBracketed;
  }
  r.minimum_time =
      SolveRecoveryMinimumTime(f, initial(*r.last_recoverable), options.recovery, *best);
  // A cold start (the feasibility probe's own) is the second try, counted in attempts. In the
  // sanitizer build IPOPT calls this problem infeasible from both starts, where Release solves
  // it; the caller then has at_limit, the feasible recovery, to show instead.
  if (r.minimum_time->status == RecoveryStatus::kSolverFailed) {
    RecoverySolution cold =
        Solve(f, initial(*r.last_recoverable), options.recovery, Mode::kMinimumTime, nullptr);
    cold.solver_status = r.minimum_time->solver_status + "; cold start: " + cold.solver_status;
    r.minimum_time = std::move(cold);
    r.minimum_time_attempts = 2;
  }
  r.at_limit = std::move(best);
  return r;
}

}  // namespace nfoc
