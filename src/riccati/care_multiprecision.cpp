#include "nfoc/riccati/care_multiprecision.hpp"

#include <mpfr.h>

#include <algorithm>
#include <cmath>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "nfoc/error.hpp"

namespace nfoc {

bool MultiprecisionCareOptions::IsValid(std::string* why) const {
  auto fail = [&](std::string text) {
    if (why) *why = std::move(text);
    return false;
  };
  if (bits < kMinBits || bits > kMaxBits)
    return fail(fmt::format("bits must be in [{}, {}], got {}", kMinBits, kMaxBits, bits));
  if (!(residual_tolerance > 0.0 && residual_tolerance < 1.0))
    return fail(fmt::format("residual_tolerance must be in (0, 1), got {}", residual_tolerance));
  if (max_newton_steps < 1 || max_newton_steps > 200)
    return fail(fmt::format("max_newton_steps must be in [1, 200], got {}", max_newton_steps));
  if (max_sign_iterations < 1 || max_sign_iterations > 2000)
    return fail(
        fmt::format("max_sign_iterations must be in [1, 2000], got {}", max_sign_iterations));
  return true;
}

void MultiprecisionCareOptions::Validate() const {
  if (std::string why; !IsValid(&why)) throw InputError("MultiprecisionCareOptions", why);
}

namespace {

constexpr mpfr_rnd_t kRnd = MPFR_RNDN;
using Index = Eigen::Index;

// MPFR caches constants (log 2, the exponential's tables) per thread. A worker thread of a sweep
// that solved in MPFR frees its cache when it ends; otherwise the cache outlives the thread
// unreachable (LeakSanitizer reports it from every multithreaded range search).
struct ThreadCacheRelease {
  ~ThreadCacheRelease() { mpfr_free_cache2(MPFR_FREE_LOCAL_CACHE); }
};
void HoldThreadCache() {
  thread_local ThreadCacheRelease release;
  (void)release;
}

// A dense column-major matrix of MPFR numbers at one precision, initialised once per size and
// precision and reused (MPFR allocates each number's limbs at mpfr_init2).
class Mat {
 public:
  Mat() = default;
  Mat(const Mat&) = delete;
  Mat& operator=(const Mat&) = delete;
  ~Mat() { Release(); }

  void Resize(Index rows, Index cols, mpfr_prec_t bits) {
    if (rows == rows_ && cols == cols_ && bits == bits_) return;
    Release();
    v_.resize(static_cast<std::size_t>(rows * cols));
    for (auto& e : v_) mpfr_init2(&e, bits);
    rows_ = rows;
    cols_ = cols;
    bits_ = bits;
  }
  void Swap(Mat& o) noexcept {
    v_.swap(o.v_);
    std::swap(rows_, o.rows_);
    std::swap(cols_, o.cols_);
    std::swap(bits_, o.bits_);
  }
  mpfr_ptr operator()(Index i, Index j) { return &v_[static_cast<std::size_t>(i + j * rows_)]; }
  mpfr_srcptr operator()(Index i, Index j) const {
    return &v_[static_cast<std::size_t>(i + j * rows_)];
  }
  Index rows() const { return rows_; }
  Index cols() const { return cols_; }
  mpfr_prec_t bits() const { return bits_; }

 private:
  void Release() {
    for (auto& e : v_) mpfr_clear(&e);
    v_.clear();
    rows_ = cols_ = 0;
    bits_ = 0;
  }
  std::vector<__mpfr_struct> v_;
  Index rows_ = 0, cols_ = 0;
  mpfr_prec_t bits_ = 0;
};

// A handful of scalar temporaries.
class Scalars {
 public:
  explicit Scalars(int count) : v_(static_cast<std::size_t>(count)) {
    for (auto& e : v_) mpfr_init2(&e, 64);
  }
  ~Scalars() {
    for (auto& e : v_) mpfr_clear(&e);
  }
  Scalars(const Scalars&) = delete;
  Scalars& operator=(const Scalars&) = delete;
  void SetPrecision(mpfr_prec_t bits) {
    for (auto& e : v_) mpfr_set_prec(&e, bits);
  }
  mpfr_ptr operator[](int i) { return &v_[static_cast<std::size_t>(i)]; }

 private:
  std::vector<__mpfr_struct> v_;
};

void Load(Mat& M, const Eigen::Ref<const Eigen::MatrixXd>& X) {
  for (Index j = 0; j < X.cols(); ++j)
    for (Index i = 0; i < X.rows(); ++i) mpfr_set_d(M(i, j), X(i, j), kRnd);
}

void Round(const Mat& M, Eigen::MatrixXd& X) {
  X.resize(M.rows(), M.cols());
  for (Index j = 0; j < M.cols(); ++j)
    for (Index i = 0; i < M.rows(); ++i) X(i, j) = mpfr_get_d(M(i, j), kRnd);
}

void Copy(Mat& to, const Mat& from) {
  for (Index j = 0; j < from.cols(); ++j)
    for (Index i = 0; i < from.rows(); ++i) mpfr_set(to(i, j), from(i, j), kRnd);
}

// C = op(A) op(B), C distinct from A and B; fused multiply-adds, one rounding per term.
void Multiply(Mat& C, const Mat& A, bool ta, const Mat& B, bool tb) {
  const Index rows = ta ? A.cols() : A.rows();
  const Index inner = ta ? A.rows() : A.cols();
  const Index cols = tb ? B.rows() : B.cols();
  for (Index j = 0; j < cols; ++j)
    for (Index i = 0; i < rows; ++i) {
      mpfr_ptr c = C(i, j);
      mpfr_set_zero(c, 1);
      for (Index k = 0; k < inner; ++k)
        mpfr_fma(c, ta ? A(k, i) : A(i, k), tb ? B(j, k) : B(k, j), c, kRnd);
    }
}

// sqrt(sum of squares) of M, into out.
void FrobeniusNorm(const Mat& M, mpfr_ptr out) {
  mpfr_set_zero(out, 1);
  for (Index j = 0; j < M.cols(); ++j)
    for (Index i = 0; i < M.rows(); ++i) mpfr_fma(out, M(i, j), M(i, j), out, kRnd);
  mpfr_sqrt(out, out, kRnd);
}

// In-place LU with partial pivoting of the square M; false on an exactly zero pivot.
bool LuFactor(Mat& M, std::vector<Index>& piv, mpfr_ptr t) {
  const Index N = M.rows();
  piv.resize(static_cast<std::size_t>(N));
  for (Index k = 0; k < N; ++k) {
    Index p = k;
    for (Index i = k + 1; i < N; ++i)
      if (mpfr_cmpabs(M(i, k), M(p, k)) > 0) p = i;
    piv[static_cast<std::size_t>(k)] = p;
    if (mpfr_zero_p(M(p, k))) return false;
    if (p != k)
      for (Index j = 0; j < N; ++j) mpfr_swap(M(k, j), M(p, j));
    for (Index i = k + 1; i < N; ++i) {
      mpfr_div(M(i, k), M(i, k), M(k, k), kRnd);
      mpfr_neg(t, M(i, k), kRnd);
      for (Index j = k + 1; j < N; ++j) mpfr_fma(M(i, j), t, M(k, j), M(i, j), kRnd);
    }
  }
  return true;
}

// Solves LU X = b in place for every column of b (LuFactor's output).
void LuSolve(const Mat& LU, const std::vector<Index>& piv, Mat& b, mpfr_ptr t) {
  const Index N = LU.rows();
  for (Index c = 0; c < b.cols(); ++c) {
    for (Index k = 0; k < N; ++k) {
      const Index p = piv[static_cast<std::size_t>(k)];
      if (p != k) mpfr_swap(b(k, c), b(p, c));
    }
    for (Index i = 1; i < N; ++i)
      for (Index k = 0; k < i; ++k) {
        mpfr_neg(t, LU(i, k), kRnd);
        mpfr_fma(b(i, c), t, b(k, c), b(i, c), kRnd);
      }
    for (Index i = N - 1; i >= 0; --i) {
      for (Index k = i + 1; k < N; ++k) {
        mpfr_neg(t, LU(i, k), kRnd);
        mpfr_fma(b(i, c), t, b(k, c), b(i, c), kRnd);
      }
      mpfr_div(b(i, c), b(i, c), LU(i, i), kRnd);
    }
  }
}

// Is the symmetric M positive definite? LDL' in the working precision, requiring every pivot
// to exceed 8 n 2^-bits of its diagonal entry: Cholesky's backward error is of that order
// relative to the diagonal, so a pivot above it cannot be a rounding artefact.
bool CertifyPositiveDefinite(const Mat& M, Mat& W, Scalars& s) {
  const Index n = M.rows();
  Copy(W, M);
  mpfr_ptr t = s[0], margin = s[1];
  for (Index j = 0; j < n; ++j) {
    // W(j, j) -= sum_k W(j, k)^2 W(k, k) with W(j, k) = l_jk (below) and W(k, k) = d_k.
    for (Index k = 0; k < j; ++k) {
      mpfr_mul(t, W(j, k), W(k, k), kRnd);
      mpfr_neg(t, t, kRnd);
      mpfr_fma(W(j, j), t, W(j, k), W(j, j), kRnd);
    }
    mpfr_mul_d(margin, M(j, j), 8.0 * static_cast<double>(n), kRnd);
    mpfr_mul_2si(margin, margin, -static_cast<long>(W.bits()), kRnd);
    if (!(mpfr_sgn(W(j, j)) > 0) || mpfr_cmp(W(j, j), margin) <= 0) return false;
    for (Index i = j + 1; i < n; ++i) {
      for (Index k = 0; k < j; ++k) {
        mpfr_mul(t, W(i, k), W(k, k), kRnd);
        mpfr_neg(t, t, kRnd);
        mpfr_fma(W(i, j), t, W(j, k), W(i, j), kRnd);
      }
      mpfr_div(W(i, j), W(i, j), W(j, j), kRnd);
    }
  }
  return true;
}

}  // namespace

class MultiprecisionCareSolver::Impl {
 public:
  Impl(Index n, Index m)
      : n_(n),
        m_(m),
        N_(n * (n + 1) / 2),
        q_exp_(Eigen::VectorXi::Zero(n)),
        zero_exponents_(Eigen::VectorXi::Zero(n)),
        s_(8) {}

  const MultiprecisionCareSummary& Solve(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                         const Eigen::Ref<const Eigen::MatrixXd>& B,
                                         const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                         const Eigen::Ref<const Eigen::MatrixXd>& R,
                                         const MultiprecisionCareOptions& o,
                                         const Eigen::Ref<const Eigen::VectorXi>& q_exp) {
    MultiprecisionCareSummary& sum = summary_;
    sum = MultiprecisionCareSummary{};
    sum.bits = o.bits;
    if (!A.allFinite() || !B.allFinite() || !Q.allFinite() || !R.allFinite()) {
      sum.status = CareStatus::kNonFiniteInput;
      sum.message = "A, B, Q or R has a non-finite entry";
      return sum;
    }
    HoldThreadCache();
    SetPrecision(o.bits);
    Load(A_, A);
    Load(Q_, Q);
    for (Index j = 0; j < n_; ++j)  // Q's upper triangle, mirrored: Q exactly symmetric
      for (Index i = j + 1; i < n_; ++i) mpfr_set(Q_(i, j), Q_(j, i), kRnd);
    Rescale(q_exp);
    for (Index j = 0; j < n_; ++j)
      for (Index i = 0; i < n_; ++i)
        if (const long e = static_cast<long>(q_exp(i)) + q_exp(j); e != 0)
          mpfr_mul_2si(Q_(i, j), Q_(i, j), e, kRnd);
    q_definite_ = CertifyPositiveDefinite(Q_, W_, s_);
    if (!FormFactor(B, R)) {
      sum.status = CareStatus::kRNotPositiveDefinite;
      sum.message = "R is not symmetric positive definite in the working precision";
      return sum;
    }

    std::string why;
    const bool scaled_start = have_start_scale_;
    have_start_scale_ = false;
    if (have_warm_) {
      if (scaled_start) {
        // At least one step: the scaled start is exact only asymptotically, and accepted as it
        // is it would carry its own error up to the tolerance (the windup then amplifies it in
        // the trajectory); one quadratic step squares it.
        ScaledStart();
        if (Newton(o, why, 1)) {
          sum.warm_started = true;
          return Accept();
        }
        why = "from the caller's scaled start: " + why;
      }
      // The last two solutions extrapolated next: along the windup P's entries grow
      // geometrically (like x6^2, x6 and 1), and the last P alone is then too small to be
      // stabilising once x6 doubles in a step.
      if (have_previous_warm_) {
        std::string predicted;
        Predict();
        if (Newton(o, predicted)) {
          sum.warm_started = true;
          return Accept();
        }
        why +=
            (why.empty() ? "" : "; ") + fmt::format("from the extrapolated start: {}", predicted);
      }
      Copy(Pt_, Pwarm_);
      std::string plain;
      if (Newton(o, plain)) {
        sum.warm_started = true;
        return Accept();
      }
      why += (why.empty() ? "" : "; ") + fmt::format("from the last solution: {}", plain);
    }
    if (sum.precision_short && !o.full_solve_when_precision_short) {
      sum.status = CareStatus::kInaccurate;
      sum.message = fmt::format(
          "no certified solution at {} bits: {}; the full solve left to a higher precision", o.bits,
          why);
      return sum;
    }
    std::string sign_why;
    if (SignFunctionStart(o, sign_why)) {
      std::string newton_why;
      if (Newton(o, newton_why)) return Accept();
      why += (why.empty() ? "" : "; ") + fmt::format("from the sign function: {}", newton_why);
      sum.status = CareStatus::kInaccurate;
    } else {
      why += (why.empty() ? "" : "; ") + sign_why;
      if (sum.status == CareStatus::kNotSolved) sum.status = CareStatus::kInaccurate;
    }
    sum.message = fmt::format("no certified solution at {} bits: {}", o.bits, why);
    return sum;
  }

  void SetWarmStart(const Eigen::Ref<const Eigen::MatrixXd>& P) {
    internal::RequireSize("P", P, n_, n_);
    internal::RequireAllFinite("P", P);
    if (Pwarm_.bits() == 0) Pwarm_.Resize(n_, n_, 64);
    // 64 bits hold a double exactly; the next Solve rounds it into its own precision.
    for (Index j = 0; j < n_; ++j)
      for (Index i = 0; i < n_; ++i) mpfr_set_d(Pwarm_(i, j), 0.5 * (P(i, j) + P(j, i)), kRnd);
    have_warm_ = true;
    have_previous_warm_ = false;
    q_exp_.setZero();
  }

  void SetStartScaling(const Eigen::Ref<const Eigen::VectorXd>& d) {
    if (d.size() != n_)
      throw InputError("d", fmt::format("has {} entries for {} states", d.size(), n_));
    for (Index i = 0; i < n_; ++i)
      if (!std::isfinite(d(i)) || d(i) == 0.0)
        throw InputError("d", fmt::format("entry {} is {}, not finite and nonzero", i, d(i)));
    start_scale_ = d;
    have_start_scale_ = true;
  }

  void Reset() {
    have_start_scale_ = false;
    have_warm_ = have_previous_warm_ = false;
    q_exp_.setZero();
  }
  bool has_warm_start() const { return have_warm_; }
  const Eigen::MatrixXd& P() const { return P_d_; }
  const Eigen::MatrixXd& K() const { return K_d_; }
  const MultiprecisionCareSummary& summary() const { return summary_; }

  // x is loaded exactly (a double fits in any precision of 53 bits or more).
  void ApplyGain(const Eigen::Ref<const Eigen::VectorXd>& x, Eigen::Ref<Eigen::VectorXd> u) const {
    for (Index c = 0; c < n_; ++c) mpfr_set_d(xs_(c, 0), x(c), kRnd);
    mpfr_ptr acc = gain_acc_[0];
    for (Index r = 0; r < K_.rows(); ++r) {
      mpfr_set_zero(acc, 1);
      for (Index c = 0; c < n_; ++c) mpfr_fma(acc, K_(r, c), xs_(c, 0), acc, kRnd);
      u(r) = -mpfr_get_d(acc, kRnd);
    }
  }

 private:
  void SetPrecision(int bits) {
    const auto b = static_cast<mpfr_prec_t>(bits);
    if (A_.bits() == b) return;
    A_.Resize(n_, n_, b);
    Q_.Resize(n_, n_, b);
    F_.Resize(n_, m_, b);
    T_.Resize(m_, m_, b);
    Rm_.Resize(m_, m_, b);
    Pt_.Resize(n_, n_, b);
    PF_.Resize(n_, m_, b);
    AtP_.Resize(n_, n_, b);
    PGP_.Resize(n_, n_, b);
    Res_.Resize(n_, n_, b);
    Ac_.Resize(n_, n_, b);
    M_.Resize(n_, n_, b);
    W_.Resize(n_, n_, b);
    Xc_.Resize(n_, n_, b);
    L_.Resize(N_, N_, b);
    rhs_.Resize(N_, 1, b);
    s_.SetPrecision(b);
  }

  // R = L L' by Cholesky, T = L^-T, F = B T (so G = B R^-1 B' = F F' and K = T (PF)').
  bool FormFactor(const Eigen::Ref<const Eigen::MatrixXd>& B,
                  const Eigen::Ref<const Eigen::MatrixXd>& R) {
    Load(Rm_, R);
    for (Index j = 0; j < m_; ++j)
      for (Index i = j + 1; i < m_; ++i) mpfr_set(Rm_(i, j), Rm_(j, i), kRnd);
    mpfr_ptr t = s_[0];
    // Cholesky, lower triangle of Rm_.
    for (Index j = 0; j < m_; ++j) {
      for (Index k = 0; k < j; ++k) {
        mpfr_neg(t, Rm_(j, k), kRnd);
        mpfr_fma(Rm_(j, j), t, Rm_(j, k), Rm_(j, j), kRnd);
      }
      if (!(mpfr_sgn(Rm_(j, j)) > 0)) return false;
      mpfr_sqrt(Rm_(j, j), Rm_(j, j), kRnd);
      for (Index i = j + 1; i < m_; ++i) {
        for (Index k = 0; k < j; ++k) {
          mpfr_neg(t, Rm_(i, k), kRnd);
          mpfr_fma(Rm_(i, j), t, Rm_(j, k), Rm_(i, j), kRnd);
        }
        mpfr_div(Rm_(i, j), Rm_(i, j), Rm_(j, j), kRnd);
      }
    }
    // T = L^-T: upper triangular, solve L' T = I column by column (back substitution).
    for (Index c = 0; c < m_; ++c)
      for (Index i = m_ - 1; i >= 0; --i) {
        mpfr_set_si(T_(i, c), i == c ? 1 : 0, kRnd);
        for (Index k = i + 1; k < m_; ++k) {
          mpfr_neg(t, Rm_(k, i), kRnd);
          mpfr_fma(T_(i, c), t, T_(k, c), T_(i, c), kRnd);
        }
        mpfr_div(T_(i, c), T_(i, c), Rm_(i, i), kRnd);
      }
    Bm_.Resize(n_, m_, A_.bits());
    Load(Bm_, B);
    Multiply(F_, Bm_, false, T_, false);
    return true;
  }

  // Res(P) = A'P + PA - PGP + Q for P = Pt_; returns the relative residual.
  double Residual() {
    Multiply(AtP_, A_, true, Pt_, false);
    Multiply(PF_, Pt_, false, F_, false);
    Multiply(PGP_, PF_, false, PF_, true);
    for (Index j = 0; j < n_; ++j)
      for (Index i = 0; i <= j; ++i) {
        mpfr_ptr r = Res_(i, j);
        mpfr_add(r, AtP_(i, j), AtP_(j, i), kRnd);
        mpfr_sub(r, r, PGP_(i, j), kRnd);
        mpfr_add(r, r, Q_(i, j), kRnd);
        mpfr_set(Res_(j, i), r, kRnd);
      }
    mpfr_ptr num = s_[2], den = s_[3], t = s_[4];
    FrobeniusNorm(Res_, num);
    FrobeniusNorm(AtP_, den);
    mpfr_mul_2si(den, den, 1, kRnd);
    FrobeniusNorm(PGP_, t);
    mpfr_add(den, den, t, kRnd);
    FrobeniusNorm(Q_, t);
    mpfr_add(den, den, t, kRnd);
    if (mpfr_zero_p(den)) return mpfr_get_d(num, kRnd);
    mpfr_div(num, num, den, kRnd);
    return mpfr_get_d(num, kRnd);
  }

  // Ac = A - G P = A - F (PF)' (needs PF_ from Residual()).
  void ClosedLoop() {
    lyapunov_factored_ = false;
    mpfr_ptr t = s_[0];
    for (Index j = 0; j < n_; ++j)
      for (Index i = 0; i < n_; ++i) {
        mpfr_set(Ac_(i, j), A_(i, j), kRnd);
        for (Index k = 0; k < m_; ++k) {
          mpfr_neg(t, F_(i, k), kRnd);
          mpfr_fma(Ac_(i, j), t, PF_(j, k), Ac_(i, j), kRnd);
        }
      }
  }

  // Index of (i, j), i <= j, in the upper triangle stored column by column.
  static Index Vech(Index i, Index j) { return j * (j + 1) / 2 + i; }

  // L_ = the operator X -> Ac'X + X Ac on symmetric X (in Vech coordinates), LU-factored; false
  // when it is singular in the working precision. Once per Ac: the closed-loop certificate and
  // the Newton step that follows it share the factors.
  bool FactorLyapunov() {
    if (lyapunov_factored_) return true;
    for (Index c = 0; c < N_; ++c)
      for (Index r = 0; r < N_; ++r) mpfr_set_zero(L_(r, c), 1);
    // Row (i, j), column (k, l): the coefficient of x_kl in (Ac'X + X Ac)_ij, with
    // X = sum x_kl (e_k e_l' + e_l e_k') (k < l) or x_kk e_k e_k'.
    for (Index j = 0; j < n_; ++j)
      for (Index i = 0; i <= j; ++i) {
        const Index row = Vech(i, j);
        for (Index l = 0; l < n_; ++l)
          for (Index k = 0; k <= l; ++k) {
            mpfr_ptr e = L_(row, Vech(k, l));
            if (j == l) mpfr_add(e, e, Ac_(k, i), kRnd);
            if (i == k) mpfr_add(e, e, Ac_(l, j), kRnd);
            if (k != l) {
              if (j == k) mpfr_add(e, e, Ac_(l, i), kRnd);
              if (i == l) mpfr_add(e, e, Ac_(k, j), kRnd);
            }
          }
      }
    lyapunov_factored_ = LuFactor(L_, piv_, s_[0]);
    return lyapunov_factored_;
  }

  // Solves Ac'X + X Ac = -Res for symmetric X and adds it to P; false when the Lyapunov
  // operator is singular in the working precision.
  bool LyapunovStep() {
    if (!FactorLyapunov()) return false;
    for (Index j = 0; j < n_; ++j)
      for (Index i = 0; i <= j; ++i) mpfr_neg(rhs_(Vech(i, j), 0), Res_(i, j), kRnd);
    LuSolve(L_, piv_, rhs_, s_[0]);
    for (Index j = 0; j < n_; ++j)
      for (Index i = 0; i <= j; ++i) {
        mpfr_add(Pt_(i, j), Pt_(i, j), rhs_(Vech(i, j), 0), kRnd);
        if (i != j) mpfr_set(Pt_(j, i), Pt_(i, j), kRnd);
      }
    return true;
  }

  // -(Ac'V + V Ac) > 0 for the symmetric V (needs ClosedLoop()); AtP_ is its scratch, free once
  // the residual is formed.
  bool DecreasesAlongClosedLoop(const Mat& V) {
    Multiply(M_, Ac_, true, V, false);  // Ac'V; M = -(Ac'V + (Ac'V)')
    for (Index j = 0; j < n_; ++j)
      for (Index i = 0; i <= j; ++i) {
        mpfr_add(s_[5], M_(i, j), M_(j, i), kRnd);
        mpfr_neg(s_[5], s_[5], kRnd);
        mpfr_set(AtP_(i, j), s_[5], kRnd);
        mpfr_set(AtP_(j, i), s_[5], kRnd);
      }
    return CertifyPositiveDefinite(AtP_, W_, s_);
  }

  // Is Ac = A - GP Hurwitz (needs ClosedLoop())? With Q > 0, V = x'Px shows it: P > 0 and
  // -(Ac'P + P Ac) = Q + PGP - Res(P) > 0. With Q singular or indefinite it need not: that matrix
  // has rank at most rank(Q) + m, and the stabilising P may itself be singular or indefinite. Then
  // V = x'Xx with Ac'X + X Ac = -I does, X > 0 and -(Ac'X + X Ac) > 0 as computed, which holds
  // exactly when Ac is Hurwitz (given the precision to resolve it).
  bool Certified() {
    summary_.closed_loop_certificate = false;
    p_definite_ = CertifyPositiveDefinite(Pt_, W_, s_);
    if (p_definite_ && DecreasesAlongClosedLoop(Pt_)) return true;
    if (q_definite_ || !FactorLyapunov()) return false;
    for (Index j = 0; j < n_; ++j)
      for (Index i = 0; i <= j; ++i) mpfr_set_si(rhs_(Vech(i, j), 0), i == j ? -1 : 0, kRnd);
    LuSolve(L_, piv_, rhs_, s_[0]);
    for (Index j = 0; j < n_; ++j)
      for (Index i = 0; i <= j; ++i) {
        mpfr_set(Xc_(i, j), rhs_(Vech(i, j), 0), kRnd);
        mpfr_set(Xc_(j, i), rhs_(Vech(i, j), 0), kRnd);
      }
    summary_.closed_loop_certificate =
        CertifyPositiveDefinite(Xc_, W_, s_) && DecreasesAlongClosedLoop(Xc_);
    return summary_.closed_loop_certificate;
  }

  // Newton-Kleinman from Pt_ until the certificate holds, after at least min_steps steps. Stops
  // when the residual no longer falls (the working precision's floor) or after max_newton_steps.
  bool Newton(const MultiprecisionCareOptions& o, std::string& why, int min_steps = 0) {
    double last = Residual();
    double best = last;
    int stalled = 0;
    int below_tolerance_steps = 0;
    for (int step = 0;; ++step) {
      if (!std::isfinite(last)) {
        why = "the residual became non-finite";
        return false;
      }
      ClosedLoop();
      summary_.relative_residual = last;
      if (last <= o.residual_tolerance && step >= min_steps) {
        if (Certified()) return true;
        // At the floor a further step rarely helps; two are allowed before giving up.
        if (++below_tolerance_steps > 2) {
          summary_.precision_short = true;
          // With Q > 0 the stabilising P certifies itself and fails only for want of
          // precision; otherwise X, which also needs the precision to resolve Ac's slowest pole.
          why = q_definite_
                    ? fmt::format(
                          "relative residual {:.2e} but the Lyapunov certificate fails ({}): "
                          "more precision is needed",
                          last,
                          p_definite_ ? "-(Ac'P + P Ac) not positive definite"
                                      : "P not positive definite")
                    : fmt::format(
                          "relative residual {:.2e} but the closed loop's Lyapunov certificate "
                          "fails (Q is not positive definite, so x'Xx with Ac'X + X Ac = -I is "
                          "tried, and X or -(Ac'X + X Ac) is not positive definite): more "
                          "precision is needed, or P is not the stabilising solution",
                          last);
          return false;
        }
      }
      if (step == o.max_newton_steps) {
        why = fmt::format("no certificate after {} Newton steps (relative residual {:.2e})", step,
                          last);
        return false;
      }
      if (!LyapunovStep()) {
        why = "the Lyapunov equation of a Newton step is singular in the working precision";
        return false;
      }
      ++summary_.newton_steps;
      const double next = Residual();
      // Newton-Kleinman's P decreases monotonically but its residual need not: a residual that
      // has not fallen below 0.9 of the best for three steps is the working precision's floor.
      if (next < 0.9 * best) {
        best = next;
        stalled = 0;
      } else if (++stalled == 3 && next > o.residual_tolerance) {
        summary_.relative_residual = next;
        why = fmt::format("Newton stalled at relative residual {:.2e}", next);
        return false;
      }
      last = next;
    }
  }

  // P from the sign of the Hamiltonian H = [A, -G; -Q, -A'] (Roberts), into Pt_.
  bool SignFunctionStart(const MultiprecisionCareOptions& o, std::string& why) {
    const Index n2 = 2 * n_;
    const mpfr_prec_t b = A_.bits();
    Z_.Resize(n2, n2, b);
    Zi_.Resize(n2, n2, b);
    Zlu_.Resize(n2, n2, b);
    Multiply(PGP_, F_, false, F_, true);  // G = F F' (PGP_ is scratch here)
    for (Index j = 0; j < n_; ++j)
      for (Index i = 0; i < n_; ++i) {
        mpfr_set(Z_(i, j), A_(i, j), kRnd);
        mpfr_neg(Z_(i, j + n_), PGP_(i, j), kRnd);
        mpfr_neg(Z_(i + n_, j), Q_(i, j), kRnd);
        mpfr_neg(Z_(i + n_, j + n_), A_(j, i), kRnd);
      }
    mpfr_ptr t = s_[0], c = s_[1], nz = s_[2], ni = s_[3], change = s_[4], size = s_[5];
    mpfr_ptr tol = s_[6];
    // Converged when the change is below 2^(-bits/2) of Z's size: the last quadratic step then
    // brings it to the working precision's floor.
    mpfr_set_ui(tol, 1, kRnd);
    mpfr_mul_2si(tol, tol, -static_cast<long>(b / 2), kRnd);
    bool scale = true, determinant = false;
    int cycling = 0;
    double last_ratio = 1e300, scaled_ratio = 1e300;
    for (int it = 1;; ++it) {
      summary_.sign_iterations = it;
      if (it > o.max_sign_iterations) {
        summary_.sign_iteration_exhausted = true;
        why = fmt::format("the sign iteration did not converge in {} iterations",
                          o.max_sign_iterations);
        return false;
      }
      Copy(Zlu_, Z_);
      if (!LuFactor(Zlu_, piv_, t)) {
        why = "the Hamiltonian is singular in the working precision (an eigenvalue at zero)";
        summary_.status = CareStatus::kImaginaryAxisEigenvalues;
        return false;
      }
      for (Index j = 0; j < n2; ++j)
        for (Index i = 0; i < n2; ++i) mpfr_set_si(Zi_(i, j), i == j ? 1 : 0, kRnd);
      LuSolve(Zlu_, piv_, Zi_, t);
      mpfr_set_ui(c, 1, kRnd);
      if (scale && !determinant) {  // c = sqrt(||Z^-1||_1 / ||Z||_1) (Higham's norm scaling)
        OneNorm(Z_, nz);
        OneNorm(Zi_, ni);
        mpfr_div(c, ni, nz, kRnd);
        mpfr_sqrt(c, c, kRnd);
      } else if (scale) {  // c = |det Z|^(-1 / 2n) (Byers' determinant scaling), from Zlu_
        mpfr_set_zero(nz, 1);
        for (Index i = 0; i < n2; ++i) {
          mpfr_abs(ni, Zlu_(i, i), kRnd);
          mpfr_log(ni, ni, kRnd);
          mpfr_add(nz, nz, ni, kRnd);
        }
        mpfr_div_si(nz, nz, -static_cast<long>(n2), kRnd);
        mpfr_exp(c, nz, kRnd);
      }
      // Z <- (c Z + Z^-1 / c) / 2, and the change's 1-norm.
      mpfr_set_zero(change, 1);
      for (Index j = 0; j < n2; ++j)
        for (Index i = 0; i < n2; ++i) {
          mpfr_div(t, Zi_(i, j), c, kRnd);
          mpfr_fma(t, c, Z_(i, j), t, kRnd);
          mpfr_mul_2si(t, t, -1, kRnd);
          mpfr_sub(Zi_(i, j), t, Z_(i, j), kRnd);  // Zi_ now holds the change
          mpfr_set(Z_(i, j), t, kRnd);
        }
      OneNorm(Zi_, change);
      OneNorm(Z_, size);
      if (!mpfr_number_p(change)) {
        why = "the sign iteration became non-finite";
        return false;
      }
      // Scaling only slows the final quadratic phase, but switched off while eigenvalues of
      // very different size remain (1e4 beside 1e-100 in the windup: they barely move the change's
      // norm) the small ones converge linearly, a bit a step. So it stays on until c is near 1.
      if (scale) {
        mpfr_sub_ui(t, c, 1, kRnd);
        if (std::abs(mpfr_get_d(t, kRnd)) < 1e-2) scale = false;
      }
      // Norm scaling can cycle on the windup's extremely non-normal H (the change stuck at a
      // fixed fraction of Z); determinant scaling does not, so it takes over when that happens.
      mpfr_div(t, change, size, kRnd);
      if (scale && !determinant && it > 1 && mpfr_get_d(t, kRnd) > 0.9 * scaled_ratio &&
          ++cycling >= 3)
        determinant = true;
      scaled_ratio = std::min(scaled_ratio, mpfr_get_d(t, kRnd));
      mpfr_mul(t, size, tol, kRnd);
      if (mpfr_cmp(change, t) <= 0) break;
      // An ill-conditioned H stagnates at cond(H) times the precision, above tol: once unscaled
      // and below 2^(-bits/4), stop when the change no longer falls quadratically
      // (Newton-Kleinman polishes what is left).
      mpfr_div(t, change, size, kRnd);
      const double ratio = mpfr_get_d(t, kRnd);
      if (!scale && std::log2(ratio) < -static_cast<double>(b) / 4 && ratio > 0.5 * last_ratio)
        break;
      last_ratio = ratio;
    }
    // trace(sign H) = #unstable - #stable.
    mpfr_set_zero(t, 1);
    for (Index i = 0; i < n2; ++i) mpfr_add(t, t, Z_(i, i), kRnd);
    const long stable = std::lround((static_cast<double>(n2) - mpfr_get_d(t, kRnd)) / 2.0);
    if (stable != n_) {
      summary_.status = CareStatus::kImaginaryAxisEigenvalues;
      why = fmt::format("the Hamiltonian has {} stable eigenvalues at {} bits (need {})", stable,
                        static_cast<long>(b), n_);
      return false;
    }
    // [W12; W22 + I] P = -[W11 + I; W21] in the least-squares sense by Householder QR (the
    // normal equations would square a condition that grows like x6^2 in the windup).
    Lhs_.Resize(n2, n_, b);
    Rhs_.Resize(n2, n_, b);
    for (Index j = 0; j < n_; ++j)
      for (Index k = 0; k < n_; ++k) {
        mpfr_set(Lhs_(k, j), Z_(k, j + n_), kRnd);
        mpfr_set(Lhs_(k + n_, j), Z_(k + n_, j + n_), kRnd);
        if (k == j) mpfr_add_ui(Lhs_(k + n_, j), Lhs_(k + n_, j), 1, kRnd);
        mpfr_neg(Rhs_(k, j), Z_(k, j), kRnd);
        if (k == j) mpfr_sub_ui(Rhs_(k, j), Rhs_(k, j), 1, kRnd);
        mpfr_neg(Rhs_(k + n_, j), Z_(k + n_, j), kRnd);
      }
    if (!HouseholderSolve(Lhs_, Rhs_, Pt_)) {
      why = "the stable invariant subspace has a singular basis at this precision";
      return false;
    }
    for (Index j = 0; j < n_; ++j)
      for (Index i = 0; i < j; ++i) {
        mpfr_add(t, Pt_(i, j), Pt_(j, i), kRnd);
        mpfr_mul_2si(t, t, -1, kRnd);
        mpfr_set(Pt_(i, j), t, kRnd);
        mpfr_set(Pt_(j, i), t, kRnd);
      }
    return true;
  }

  // Least squares min ||L X - R|| for L (rows x cols, rows >= cols) of full column rank, by
  // Householder reflections applied to both; X (cols x R.cols()) from the triangular factor.
  // L and R are overwritten. False when a column is exactly dependent.
  bool HouseholderSolve(Mat& L, Mat& R, Mat& X) {
    const Index rows = L.rows(), cols = L.cols();
    mpfr_ptr norm = s_[0], alpha = s_[1], dot = s_[2], t = s_[3], vtv = s_[4];
    for (Index k = 0; k < cols; ++k) {
      mpfr_set_zero(norm, 1);
      for (Index i = k; i < rows; ++i) mpfr_fma(norm, L(i, k), L(i, k), norm, kRnd);
      mpfr_sqrt(norm, norm, kRnd);
      if (mpfr_zero_p(norm)) return false;
      // alpha = -sign(L_kk) ||x||; v = x - alpha e1 stored in L(k.., k).
      mpfr_set(alpha, norm, kRnd);
      if (mpfr_sgn(L(k, k)) > 0) mpfr_neg(alpha, alpha, kRnd);
      mpfr_sub(L(k, k), L(k, k), alpha, kRnd);
      mpfr_set_zero(vtv, 1);
      for (Index i = k; i < rows; ++i) mpfr_fma(vtv, L(i, k), L(i, k), vtv, kRnd);
      // H y = y - 2 v (v'y) / (v'v), for the remaining columns of L and every column of R.
      auto reflect = [&](Mat& M, Index j) {
        mpfr_set_zero(dot, 1);
        for (Index i = k; i < rows; ++i) mpfr_fma(dot, L(i, k), M(i, j), dot, kRnd);
        mpfr_mul_2si(dot, dot, 1, kRnd);
        mpfr_div(dot, dot, vtv, kRnd);
        mpfr_neg(dot, dot, kRnd);
        for (Index i = k; i < rows; ++i) mpfr_fma(M(i, j), dot, L(i, k), M(i, j), kRnd);
      };
      for (Index j = k + 1; j < cols; ++j) reflect(L, j);
      for (Index j = 0; j < R.cols(); ++j) reflect(R, j);
      mpfr_set(L(k, k), alpha, kRnd);  // the triangular factor's diagonal
    }
    for (Index c = 0; c < R.cols(); ++c)
      for (Index i = cols - 1; i >= 0; --i) {
        mpfr_set(X(i, c), R(i, c), kRnd);
        for (Index k = i + 1; k < cols; ++k) {
          mpfr_neg(t, L(i, k), kRnd);
          mpfr_fma(X(i, c), t, X(k, c), X(i, c), kRnd);
        }
        mpfr_div(X(i, c), X(i, c), L(i, i), kRnd);
      }
    return true;
  }

  static void OneNorm(const Mat& M, mpfr_ptr out) {
    mpfr_set_zero(out, 1);
    Scalars col(1);
    col.SetPrecision(M.bits());
    for (Index j = 0; j < M.cols(); ++j) {
      mpfr_set_zero(col[0], 1);
      for (Index i = 0; i < M.rows(); ++i) {
        if (mpfr_sgn(M(i, j)) >= 0)
          mpfr_add(col[0], col[0], M(i, j), kRnd);
        else
          mpfr_sub(col[0], col[0], M(i, j), kRnd);
      }
      if (mpfr_cmp(col[0], out) > 0) mpfr_set(out, col[0], kRnd);
    }
  }

  // The warm starts from the last exponents' coordinates into q_exp's: P_ij 2^(d_i + d_j).
  void Rescale(const Eigen::Ref<const Eigen::VectorXi>& q_exp) {
    if (q_exp == q_exp_) return;
    const Eigen::VectorXi d = q_exp - q_exp_;
    q_exp_ = q_exp;
    for (Mat* P : {&Pwarm_, &Pprev_}) {
      if (P == &Pwarm_ ? !have_warm_ : !have_previous_warm_) continue;
      for (Index j = 0; j < n_; ++j)
        for (Index i = 0; i < n_; ++i)
          if (const long e = static_cast<long>(d(i)) + d(j); e != 0)
            mpfr_mul_2si((*P)(i, j), (*P)(i, j), e, kRnd);
    }
  }

  // Pt_ = D Pwarm_ D, D = diag(start_scale_).
  void ScaledStart() {
    for (Index j = 0; j < n_; ++j)
      for (Index i = 0; i <= j; ++i) {
        mpfr_mul_d(Pt_(i, j), Pwarm_(i, j), start_scale_(i), kRnd);
        mpfr_mul_d(Pt_(i, j), Pt_(i, j), start_scale_(j), kRnd);
      }
    for (Index j = 0; j < n_; ++j)
      for (Index i = j + 1; i < n_; ++i) mpfr_set(Pt_(i, j), Pt_(j, i), kRnd);
  }

  // Pt_ from the last two solutions, entry by entry: P1 (P1 / P0) where both have one sign and
  // the ratio is within [1/16, 16] (a geometric trend), else P1.
  void Predict() {
    mpfr_ptr r = s_[0], lo = s_[1];
    for (Index j = 0; j < n_; ++j)
      for (Index i = 0; i <= j; ++i) {
        mpfr_srcptr p1 = Pwarm_(i, j), p0 = Pprev_(i, j);
        mpfr_set(Pt_(i, j), p1, kRnd);
        if (mpfr_zero_p(p0) || mpfr_sgn(p0) != mpfr_sgn(p1)) continue;
        mpfr_div(r, p1, p0, kRnd);
        mpfr_set_d(lo, 1.0 / 16.0, kRnd);
        if (mpfr_cmp(r, lo) >= 0 && mpfr_cmp_ui(r, 16) <= 0) mpfr_mul(Pt_(i, j), p1, r, kRnd);
      }
    for (Index j = 0; j < n_; ++j)
      for (Index i = j + 1; i < n_; ++i) mpfr_set(Pt_(i, j), Pt_(j, i), kRnd);
  }

  // Pt_ is certified: keep it as the warm start, form K = T (PF)' and the rounded copies.
  const MultiprecisionCareSummary& Accept() {
    if (have_warm_) {
      Pprev_.Swap(Pwarm_);
      have_previous_warm_ = true;
    }
    Pwarm_.Resize(n_, n_, A_.bits());
    Copy(Pwarm_, Pt_);
    have_warm_ = true;
    K_.Resize(m_, n_, A_.bits());
    Multiply(K_, T_, false, PF_, true);  // PF_ is P F for the accepted P (from Residual())
    xs_.Resize(n_, 1, A_.bits());
    gain_acc_.SetPrecision(A_.bits());
    Round(Pt_, P_d_);
    Round(K_, K_d_);
    summary_.status = CareStatus::kSuccess;
    summary_.message.clear();
    return summary_;
  }

  Index n_, m_, N_;
  // The weights' exponents of the last solve (the warm starts' coordinates), and the plain
  // Solve's (all 0).
  Eigen::VectorXi q_exp_;
  const Eigen::VectorXi zero_exponents_;
  Mat A_, Q_, Bm_, F_, T_, Rm_, Pt_, PF_, AtP_, PGP_, Res_, Ac_, M_, W_, Xc_, L_, rhs_;
  Mat Z_, Zi_, Zlu_, Lhs_, Rhs_;
  Mat Pwarm_, Pprev_, K_;  // the last two certified solutions, newest first
  mutable Mat xs_;         // ApplyGain's scratch
  mutable Scalars gain_acc_{1};
  Scalars s_;
  std::vector<Index> piv_;
  bool p_definite_ = false;         // the last certificate's P > 0 test
  bool q_definite_ = false;         // this solve's Q > 0 (Certified() then needs no X)
  bool lyapunov_factored_ = false;  // L_ holds the factors for the current Ac_
  bool have_warm_ = false;
  bool have_previous_warm_ = false;
  bool have_start_scale_ = false;  // SetStartScaling's, for the next Solve only
  Eigen::VectorXd start_scale_;
  Eigen::MatrixXd P_d_, K_d_;
  MultiprecisionCareSummary summary_;

  friend class nfoc::MultiprecisionCareSolver;
};

MultiprecisionCareSolver::MultiprecisionCareSolver(Eigen::Index n, Eigen::Index m) {
  if (n < 1) throw InputError("n", fmt::format("must be at least 1, got {}", n));
  if (m < 1) throw InputError("m", fmt::format("must be at least 1, got {}", m));
  impl_ = std::make_unique<Impl>(n, m);
}

MultiprecisionCareSolver::~MultiprecisionCareSolver() = default;

const MultiprecisionCareSummary& MultiprecisionCareSolver::Solve(
    const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
    const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
    const MultiprecisionCareOptions& options) {
  return Solve(A, B, Q, R, options, impl_->zero_exponents_);
}

const MultiprecisionCareSummary& MultiprecisionCareSolver::Solve(
    const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
    const Eigen::Ref<const Eigen::MatrixXd>& Q, const Eigen::Ref<const Eigen::MatrixXd>& R,
    const MultiprecisionCareOptions& options,
    const Eigen::Ref<const Eigen::VectorXi>& q_exponents) {
  options.Validate();
  const Index n = impl_->n_, m = impl_->m_;
  internal::RequireSize("A", A, n, n);
  internal::RequireSize("B", B, n, m);
  internal::RequireSize("Q", Q, n, n);
  internal::RequireSize("R", R, m, m);
  if (q_exponents.size() != n)
    throw InputError("q_exponents",
                     fmt::format("has {} entries for {} states", q_exponents.size(), n));
  constexpr int kMaxExponent = 1 << 24;
  for (Index i = 0; i < n; ++i)
    if (std::abs(q_exponents(i)) > kMaxExponent)
      throw InputError("q_exponents",
                       fmt::format("entry {} is {}, outside [-2^24, 2^24]", i, q_exponents(i)));
  return impl_->Solve(A, B, Q, R, options, q_exponents);
}

void MultiprecisionCareSolver::SetWarmStart(const Eigen::Ref<const Eigen::MatrixXd>& P) {
  impl_->SetWarmStart(P);
}
void MultiprecisionCareSolver::SetStartScaling(const Eigen::Ref<const Eigen::VectorXd>& d) {
  impl_->SetStartScaling(d);
}
void MultiprecisionCareSolver::Reset() {
  impl_->Reset();
}
bool MultiprecisionCareSolver::has_warm_start() const {
  return impl_->has_warm_start();
}
const Eigen::MatrixXd& MultiprecisionCareSolver::P() const {
  return impl_->P();
}
const Eigen::MatrixXd& MultiprecisionCareSolver::K() const {
  return impl_->K();
}
const MultiprecisionCareSummary& MultiprecisionCareSolver::last_summary() const {
  return impl_->summary();
}

void MultiprecisionCareSolver::ApplyGain(const Eigen::Ref<const Eigen::VectorXd>& x,
                                         Eigen::Ref<Eigen::VectorXd> u) const {
  internal::RequireSize("x", x, impl_->n_, 1);
  internal::RequireSize("u", u, impl_->m_, 1);
  if (impl_->K().size() == 0) throw InputError("gain", "no certified solution to apply yet");
  impl_->ApplyGain(x, u);
}

}  // namespace nfoc
