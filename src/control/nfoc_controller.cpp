#include "nfoc/control/nfoc_controller.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <utility>

#include <fmt/format.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include "../riccati/care_internal.hpp"
#include "../riccati/lapack.hpp"
#include "nfoc/error.hpp"
#include "nfoc/model/scaled_value.hpp"
#include "nfoc/riccati/care_fixed.hpp"

namespace nfoc {

bool PrecisionOptions::IsValid(std::string* why) const {
  auto fail = [&](std::string text) {
    if (why) *why = std::move(text);
    return false;
  };
  constexpr int lo = MultiprecisionCareOptions::kMinBits, hi = MultiprecisionCareOptions::kMaxBits;
  auto in_range = [&](int b) { return b >= lo && b <= hi; };
  if (mode == PrecisionMode::kFixed && !in_range(bits))
    return fail(fmt::format("bits must be in [{}, {}], got {}", lo, hi, bits));
  if (mode == PrecisionMode::kAuto) {
    if (!in_range(start_bits))
      return fail(fmt::format("start_bits must be in [{}, {}], got {}", lo, hi, start_bits));
    if (!in_range(max_bits))
      return fail(fmt::format("max_bits must be in [{}, {}], got {}", lo, hi, max_bits));
    if (start_bits > max_bits)
      return fail(fmt::format("start_bits ({}) exceeds max_bits ({})", start_bits, max_bits));
  }
  if (residual_tolerance && !(*residual_tolerance > 0.0 && *residual_tolerance < 1.0))
    return fail(fmt::format("residual_tolerance must be in (0, 1), got {}", *residual_tolerance));
  return true;
}

void PrecisionOptions::Validate() const {
  if (std::string why; !IsValid(&why)) throw InputError("precision", why);
}

std::string PrecisionOptions::ToString() const {
  switch (mode) {
    case PrecisionMode::kAuto:
      return "auto";
    case PrecisionMode::kDouble:
      return "double";
    case PrecisionMode::kFixed:
      return std::to_string(bits);
  }
  return "unknown";
}

PrecisionOptions ParsePrecision(std::string_view text, std::string_view field) {
  PrecisionOptions o;
  if (text == "auto") return o;
  if (text == "double") {
    o.mode = PrecisionMode::kDouble;
    return o;
  }
  int bits = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), bits);
  o.mode = PrecisionMode::kFixed;
  o.bits = bits;
  if (ec != std::errc() || end != text.data() + text.size() || !o.IsValid(nullptr))
    throw InputError(
        field, fmt::format("expected auto, double or a whole number of bits in [{}, {}], "
                           "got '{}'",
                           MultiprecisionCareOptions::kMinBits, MultiprecisionCareOptions::kMaxBits,
                           text));
  return o;
}

long PrecisionCounts::multiprecision_updates() const {
  long total = 0;
  for (const auto& [bits, count] : multiprecision) total += count;
  return total;
}

void PrecisionCounts::Add(const PrecisionCounts& other) {
  double_updates += other.double_updates;
  for (const auto& [bits, count] : other.multiprecision) {
    auto it = std::find_if(multiprecision.begin(), multiprecision.end(),
                           [bits = bits](const auto& e) { return e.first >= bits; });
    if (it == multiprecision.end() || it->first != bits) it = multiprecision.insert(it, {bits, 0});
    it->second += count;
  }
  max_bits = std::max(max_bits, other.max_bits);
}

namespace internal {

// Dynamic-size front of FixedCareSolver<N>: the solver works on fixed-size views of the
// controller's A, Q and P (no copies), and this forms G's factor F and K = R^-1 B' P = T (PF)'
// (PF comes from the solver's last residual, so K costs no product by P). T is kept while R stays
// the same (it is constant unless a weight schedule changes it).
class FastCarePath {
 public:
  virtual ~FastCarePath() = default;
  /// On kConverged P and K hold the solution; otherwise K is unspecified, and P untouched or
  /// (when only K failed) the accepted P. A, Q, P must be n x n and K m x n.
  virtual FixedCareStop Solve(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B,
                              const Eigen::MatrixXd& Q, const Eigen::MatrixXd& R,
                              Eigen::MatrixXd& P, Eigen::MatrixXd& K,
                              const FixedCareOptions& options, FixedCareSummary& summary) = 0;
  virtual void Invalidate() = 0;
  virtual void Reset() = 0;
};

namespace {

constexpr int kMaxFastInputs = 8;

// x == y entry by entry (-0 == 0, NaN != NaN): Eigen's == on these runtime sizes is a
// vectorised reduction with more set-up than the handful of entries it compares.
bool SameEntries(const double* x, const double* y, Eigen::Index n) {
  for (Eigen::Index i = 0; i < n; ++i)
    if (!(x[i] == y[i])) return false;
  return true;
}

template <int N>
class FastCarePathN final : public FastCarePath {
 public:
  FixedCareStop Solve(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, const Eigen::MatrixXd& Q,
                      const Eigen::MatrixXd& R, Eigen::MatrixXd& P, Eigen::MatrixXd& K,
                      const FixedCareOptions& options, FixedCareSummary& summary) override {
    if (R.rows() != Rkept_.rows() || !SameEntries(R.data(), Rkept_.data(), R.size())) {
      Rkept_ = R;
      Eigen::LLT<InputMatrix> llt(Rkept_);
      if (llt.info() != Eigen::Success) {
        Rkept_.resize(0, 0);  // not kept: the next update tries again
        return summary.stop = FixedCareStop::kNotFinite;
      }
      // G = B R^-1 B' = F F' with F = B T, T = L^-T (R = L L'). When every column of B is the
      // same b (inputs acting through one direction), F = sqrt(1'R^-1 1) b, a rank-one factor,
      // and T = R^-1 1 / sqrt(1'R^-1 1). Either way K = T (PF)'.
      Linv_t_ = llt.matrixU().solve(InputMatrix::Identity(R.rows(), R.rows()));
      if (R.rows() == 1) {
        // One input (the saturated model's w): F = b T and K = T (PF)' with T = 1 / sqrt(R), the
        // same products as the general path's, by the entry-wise code below.
        shared_scale_ = Linv_t_(0, 0) > 0.0 ? Linv_t_(0, 0) : 0.0;
        shared_T_ = Linv_t_;
      } else {
        const InputMatrix Rinv = llt.solve(InputMatrix::Identity(R.rows(), R.rows()));
        const double one_r_one = Rinv.sum();
        shared_scale_ = one_r_one > 0.0 ? std::sqrt(one_r_one) : 0.0;
        if (shared_scale_ > 0.0) shared_T_ = Rinv.rowwise().sum() / shared_scale_;
      }
    }
    const Eigen::Index m = B.cols();
    bool shared = shared_scale_ > 0.0;
    for (Eigen::Index c = 1; c < m && shared; ++c)
      shared = SameEntries(B.col(c).data(), B.col(0).data(), N);
    if (shared) {
      F_.resize(N, 1);
#pragma GCC unroll 8
      for (int i = 0; i < N; ++i) F_(i, 0) = shared_scale_ * B(i, 0);
    } else {
      B_ = B;
      F_.resize(N, m);
      F_.noalias() = B_ * Linv_t_;
    }
    // The controller sized A, Q, P (n x n) and K (m x n); the views rely on it.
    using ConstMap = typename FixedCareSolver<N>::ConstMap;
    // P is written only on acceptance, and K below; a K that overflows leaves a good P with
    // kNotFinite, and the reference solve that follows overwrites both.
    const FixedCareStop stop =
        solver_.Solve(ConstMap(A.data()), F_, ConstMap(Q.data()),
                      typename FixedCareSolver<N>::Map(P.data()), options, summary);
    if (stop != FixedCareStop::kConverged) return stop;
    const auto& PF = solver_.SolutionTimesFactor();
    Eigen::Map<GainMatrix> gain(K.data(), m, N);
    // T can be huge (R = 5e-324 gives 4.5e161), so a finite P can still give a K that overflows;
    // that update falls back. Formed as R^-1 B'P, the fuzz_care_solver case R = 5e-324, B = 0
    // was inf * 0. x * 0 is NaN exactly when x is not finite (as AllFinite).
    bool finite;
    if (shared) {  // an outer product, entry by entry: Eigen's for a runtime m is a loop of axpys
      double zero = 0.0;
#pragma GCC unroll 8
      for (int c = 0; c < N; ++c)
        for (Eigen::Index r = 0; r < m; ++r) zero += (gain(r, c) = shared_T_(r) * PF(c, 0)) * 0.0;
      finite = zero == 0.0;
    } else {
      gain.noalias() = Linv_t_ * PF.transpose();
      finite = AllFinite(gain);
    }
    if (!finite) return summary.stop = FixedCareStop::kNotFinite;
    return stop;
  }
  void Invalidate() override {
    solver_.Invalidate();
  }
  void Reset() override {
    solver_.Reset();
  }

 private:
  using InputMatrix =
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxFastInputs, kMaxFastInputs>;
  using GainMatrix = Eigen::Matrix<double, Eigen::Dynamic, N, 0, kMaxFastInputs, N>;
  FixedCareSolver<N> solver_;
  typename FixedCareSolver<N>::Factor F_;
  // A one-row matrix must be row-major in Eigen.
  Eigen::Matrix<double, N, Eigen::Dynamic, N == 1 ? Eigen::RowMajor : Eigen::ColMajor, N,
                kMaxFastInputs>
      B_;
  InputMatrix Rkept_, Linv_t_;
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxFastInputs, 1> shared_T_;
  double shared_scale_ = 0.0;  // sqrt(1'R^-1 1) (one input: 1 / sqrt(R)); 0 when not positive
};

std::unique_ptr<FastCarePath> MakeFastCarePath(Eigen::Index n, Eigen::Index m) {
  if (m > kMaxFastInputs) return nullptr;
  switch (n) {
    case 1:
      return std::make_unique<FastCarePathN<1>>();
    case 2:
      return std::make_unique<FastCarePathN<2>>();
    case 3:
      return std::make_unique<FastCarePathN<3>>();
    case 4:
      return std::make_unique<FastCarePathN<4>>();
    case 5:
      return std::make_unique<FastCarePathN<5>>();
    case 6:
      return std::make_unique<FastCarePathN<6>>();
    case 7:
      return std::make_unique<FastCarePathN<7>>();
    case 8:
      return std::make_unique<FastCarePathN<8>>();
    default:
      return nullptr;
  }
}

}  // namespace
}  // namespace internal

NfocController::NfocController(const SdcPlant& plant, const Eigen::MatrixXd& Q,
                               const Eigen::MatrixXd& R, CareOptions options,
                               WeightSchedule schedule)
    : plant_(plant),
      Q_(Q),
      R_(R),
      A_(plant.state_dim(), plant.state_dim()),
      B_(plant.state_dim(), plant.input_dim()),
      options_(options),
      schedule_(std::move(schedule)),
      ws_(plant.state_dim(), plant.input_dim()),
      fast_(internal::MakeFastCarePath(plant.state_dim(), plant.input_dim())) {
  internal::RequireSize("Q", Q_, plant.state_dim(), plant.state_dim());
  internal::RequireSize("R", R_, plant.input_dim(), plant.input_dim());
  options_.Validate();
  weights_symmetric_ = internal::IsSymmetric(Q_) && internal::IsSymmetric(R_);
}

NfocController::~NfocController() = default;

// What a warm solve reports: the residual it reached and that the closed loop is Hurwitz, shown
// by a Lyapunov certificate rather than eigenvalues (so those are marked not computed).
void NfocController::CertifiedSummary(double residual, int steps) {
  summary_.relative_residual = residual;
  summary_.refinement_steps_done = steps;
  if (summary_certified_) return;  // the rest is what the last warm solve wrote
  summary_certified_ = true;
  summary_.status = CareStatus::kSuccess;
  summary_.origin = CareOrigin::kWarmNewton;
  summary_.message.clear();
  summary_.rcond = -1.0;  // no U11 in this path
  summary_.closed_loop_eigenvalues.setConstant(
      std::complex<double>(std::numeric_limits<double>::quiet_NaN(), 0.0));
  summary_.spectral_abscissa = std::numeric_limits<double>::quiet_NaN();
  summary_.precision_bits = 53;
  summary_.within_double_range = true;
}

// FixedCareSolver from the previous P; on false ws_.K is unspecified and ws_.P untouched, or the
// accepted P when only K overflowed (the reference solve that follows overwrites both).
bool NfocController::TryFixedSizeUpdate() {
  // Non-finite A, B or R reach the solver as a non-finite A or factor of G, and stop it there.
  if (!weights_symmetric_) return false;
  const FixedCareOptions options{.residual_tolerance = warm_.residual_tolerance,
                                 .max_steps = warm_.max_iterations};
  FixedCareSummary s;
  const FixedCareStop stop = fast_->Solve(A_, B_, Q_, R_, ws_.P, ws_.K, options, s);
  warm_steps_ += s.steps;
  warm_factorisations_ += s.factorisations;
  if (stop != FixedCareStop::kConverged) return false;
  CertifiedSummary(s.relative_residual, s.steps);
  return true;
}

bool WarmStartOptions::IsValid(std::string* why) const {
  std::string bad;
  if (!(residual_tolerance > 0.0 && residual_tolerance < 1.0))
    bad = fmt::format("residual_tolerance must be in (0, 1), got {}", residual_tolerance);
  else if (max_iterations < 1 || max_iterations > 20)
    bad = fmt::format("max_iterations must be in [1, 20], got {}", max_iterations);
  if (bad.empty()) return true;
  if (why) *why = std::move(bad);
  return false;
}

void WarmStartOptions::Validate() const {
  if (std::string why; !IsValid(&why)) throw InputError("WarmStartOptions", why);
}

void NfocController::set_warm_start(const WarmStartOptions& options) {
  options.Validate();
  warm_ = options;
}

// Newton-Kleinman from the previous P (in ws_.P) on the new A_, B_, Q_, R_, on workspace buffers
// only. Each step is Kleinman's Ac'X + X Ac = -(Q + K'RK) written in correction form (the
// reference solver's internal::NewtonKleinmanStep), which fails unless Ac = A - BK is Hurwitz.
// On false ws_.P is scratch and the reference solve overwrites it; summary_ is untouched.
bool NfocController::TryWarmUpdate() {
  // Invalid input goes to the reference solve, which reports it with the right status.
  if (!A_.allFinite() || !B_.allFinite() || !Q_.allFinite() || !R_.allFinite()) return false;
  if (!internal::IsSymmetric(Q_) || !internal::IsSymmetric(R_)) return false;
  Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(ws_.Rchol = R_);
  if (llt.info() != Eigen::Success || !(ws_.Rchol.diagonal().minCoeff() > 0.0)) return false;
  ws_.Rinv_Bt = B_.transpose();
  llt.solveInPlace(ws_.Rinv_Bt);

  ws_.K.noalias() = ws_.Rinv_Bt * ws_.P;
  double residual = internal::CareResidualInto(A_, B_, Q_, ws_);  // CareRelativeResidual
  // At least one step, even when the old P already meets the tolerance on the new A, B: near
  // the upright state a residual of 1e-11 can still be a 3e-10 error in P (seen on the 60 deg run),
  // and one quadratically convergent step removes it.
  int steps = 0;
  while (steps == 0 || !(residual <= warm_.residual_tolerance)) {
    if (steps == warm_.max_iterations) return false;
    if (!internal::NewtonKleinmanStep(A_, B_, ws_)) return false;
    ++steps;
    ws_.K.noalias() = ws_.Rinv_Bt * ws_.P;
    residual = internal::CareResidualInto(A_, B_, Q_, ws_);
  }

  // The stabilising solution is the only one with A - BK Hurwitz; check it for the final K, which
  // also gives the summary its closed-loop eigenvalues (a 5 x 5 eigenvalue-only dgees).
  const int n = static_cast<int>(A_.rows());
  ws_.nn1 = A_;
  ws_.nn1.noalias() -= B_ * ws_.K;
  int sdim = 0, info = 0;
  const int lwork = static_cast<int>(ws_.work.size());
  dgees_("N", "N", nullptr, &n, ws_.nn1.data(), &n, &sdim, ws_.wr.data(), ws_.wi.data(),
         ws_.nn2.data(), &n, ws_.work.data(), &lwork, ws_.bwork.data(), &info, 1, 1);
  if (info != 0) return false;
  const double abscissa = ws_.wr.head(n).maxCoeff();
  if (!(abscissa < 0.0)) return false;

  summary_certified_ = false;
  summary_.status = CareStatus::kSuccess;
  summary_.origin = CareOrigin::kWarmNewton;
  summary_.message.clear();
  summary_.relative_residual = residual;
  summary_.rcond = -1.0;  // no U11 in this path
  summary_.closed_loop_eigenvalues.resize(n);
  for (int i = 0; i < n; ++i) summary_.closed_loop_eigenvalues(i) = {ws_.wr(i), ws_.wi(i)};
  summary_.spectral_abscissa = abscissa;
  summary_.refinement_steps_done = steps;
  summary_.precision_bits = 53;
  summary_.within_double_range = true;
  return true;
}

const CareSummary& NfocController::UpdateGain(const ConstVecRef& x) {
  plant_.Factorise(x, A_, B_);
  if (schedule_) {
    schedule_(x, Q_, R_);
    weights_symmetric_ = (internal::IsExactlySymmetric(Q_) || internal::IsSymmetric(Q_)) &&
                         (internal::IsExactlySymmetric(R_) || internal::IsSymmetric(R_));
  }
  // The last usable P is the multiprecision path's best start should double fail below. The
  // fixed-size warm path leaves ws_.P as it was when it fails; the n > 8 one uses it as scratch.
  const bool keep = precision_.mode != PrecisionMode::kDouble && have_previous_P_;
  if (warm_.enabled && have_previous_P_) {
    if (keep && !fast_) P_before_ = ws_.P;
    if (fast_ ? TryFixedSizeUpdate() : TryWarmUpdate()) {
      ++warm_solves_;
      ++double_updates_;
      mp_active_ = false;
      NoteExtendedState(x, 0);
      return summary_;
    }
    ++warm_fallbacks_;
  }
  if (keep && (fast_ || !warm_.enabled)) P_before_ = ws_.P;
  summary_certified_ = false;
  SolveCare(A_, B_, Q_, R_, options_, ws_, summary_);  // the overload that reuses summary_
  summary_.precision_bits = 53;
  summary_.within_double_range = true;
  const CareStatus st = summary_.status;
  if (summary_.IsUsable()) {
    ++double_updates_;
    mp_active_ = false;
  } else if (precision_.mode != PrecisionMode::kDouble &&
             // kNotStabilisable too: its PBH rank test is at double's tolerance, and a certified
             // solution in higher precision proves the pair stabilisable.
             (st == CareStatus::kNotStabilisable || st == CareStatus::kImaginaryAxisEigenvalues ||
              st == CareStatus::kSingularSolutionBasis || st == CareStatus::kInaccurate ||
              st == CareStatus::kBackendFailure)) {
    MultiprecisionUpdate(x, keep);
  }
  have_previous_P_ = summary_.IsUsable() && internal::AllFinite(ws_.P);
  if (fast_) fast_->Invalidate();  // P came from elsewhere: the factorised operator is stale
  if (summary_.IsUsable()) NoteExtendedState(x, 0);
  return summary_;
}

void NfocController::NoteExtendedState(const ConstVecRef& x, int exponent) {
  if (const Eigen::Index ext = plant_.extended_state(); ext >= 0) {
    last_ext_ = x(ext);
    last_ext_exponent_ = exponent;
  }
}

namespace {
int RoundUpTo64(int bits) {
  return (bits + 63) / 64 * 64;
}
constexpr int kTryLowerAfter = 16;  // certified updates in a row before a lower precision is tried
// A try that fails doubles the wait before the next, up to this: where the need stays put, the
// failed tries (each a solve at 4/5 of the bits) would otherwise come at every update.
constexpr int kTryLowerAfterAtMost = 256;
}  // namespace

// Double failed with summary_ saying why. Solves at the working precision the options choose,
// raising it (kAuto) until the certificate holds or the cap is reached; after a run of updates
// at one precision the next one tries a lower one first, since the windup's needs fall again
// (less often after each try that fails).
void NfocController::MultiprecisionUpdate(const ConstVecRef& x, bool have_double_start,
                                          int exponent) {
  const std::string double_failure = summary_.BriefReport();
  if (!mp_) mp_ = std::make_unique<MultiprecisionCareSolver>(A_.rows(), B_.cols());
  // Coming from double, its last P is the nearest start; after a multiprecision update the
  // solver's own unrounded P is.
  if (!mp_active_ && have_double_start) mp_->SetWarmStart(P_before_);
  const bool fixed = precision_.mode == PrecisionMode::kFixed;
  MultiprecisionCareOptions mo;
  mo.residual_tolerance = precision_.residual_tolerance.value_or(warm_.residual_tolerance);
  const int held = fixed ? precision_.bits : (mp_bits_ > 0 ? mp_bits_ : precision_.start_bits);
  mo.bits = held;
  const int wait = std::min(kTryLowerAfterAtMost, kTryLowerAfter << std::min(mp_failed_lower_, 8));
  const bool try_lower = !fixed && mp_streak_ >= wait && held > precision_.start_bits;
  if (try_lower) mo.bits = std::max(precision_.start_bits, RoundUpTo64(held * 4 / 5));
  const Eigen::Index ext = plant_.extended_state();
  q_exp_.setZero(A_.rows());
  if (exponent != 0)
    for (Eigen::Index i = 0; i < q_exp_.size(); ++i) q_exp_(i) = i == ext ? 0 : -exponent;
  // Past the limit P_pp ~ x6^2 and P_p6 ~ |x6| (model/saturation.hpp: A's x6 column goes as
  // sat(x6) / x6 = lambda / |x6|, even in x6, so a sign change of x6 alone leaves P as it was;
  // the starts scale by |ratio|). Where x6 moved by more than 7 % since the warm start the
  // start scaled by the ratio is tried first: the unwinding shrinks x6 by decades per step,
  // faster and faster, and where the held step overshoots, x6 changes sign at every step;
  // neither is a trend the extrapolation follows.
  double ratio = 0.0;
  if (ext >= 0 && last_ext_ != 0.0 && std::abs(exponent - last_ext_exponent_) < 1000)
    ratio = std::ldexp(std::abs(x(ext) / last_ext_), exponent - last_ext_exponent_);
  const bool scale_start = std::isfinite(ratio) && ratio != 0.0 && std::abs(std::log2(ratio)) > 0.1;
  if (scale_start) {
    start_scale_.setConstant(A_.rows(), ratio);
    start_scale_(ext) = 1.0;
  }
  auto solve = [&]() -> const MultiprecisionCareSummary* {
    if (scale_start && mp_->has_warm_start()) mp_->SetStartScaling(start_scale_);
    // Short of precision the raising below is the cure. A warm start can also be "short" where
    // it converged to a solution that is not the stabilising one, which no precision mends:
    // past twice the held precision (or at the cap) the full solve runs too.
    mo.full_solve_when_precision_short =
        fixed || mo.bits >= precision_.max_bits || mo.bits >= 2 * held;
    const MultiprecisionCareSummary* r = &mp_->Solve(A_, B_, Q_, R_, mo, q_exp_);
    ++multiprecision_solves_;
    if (r->sign_iterations > 0) ++full_solves_;
    return r;
  };
  const MultiprecisionCareSummary* s = solve();
  // An eigenvalue on the imaginary axis at two precisions in a row is the problem's, not the
  // arithmetic's (B = 0, an unstabilisable mode): raising further would only cost time. Unless
  // a warm start came within the tolerance: the sign function then miscounted eigenvalues
  // close to the axis (its iteration barely moves those near |lambda| = 1), and the windup's
  // slow poles are such.
  // A sign iteration that never converges says the same: its rate depends on how near the axis
  // the eigenvalues lie, not on the precision (a pathological config took 400 iterations at each
  // of 17 precisions up to the cap).
  auto axis_verdict = [](const MultiprecisionCareSummary& m) {
    return !m.precision_short &&
           (m.status == CareStatus::kImaginaryAxisEigenvalues || m.sign_iteration_exhausted);
  };
  int on_axis = axis_verdict(*s) ? 1 : 0;
  while (!s->IsUsable() && !fixed && mo.bits < precision_.max_bits && on_axis < 2) {
    mo.bits = mo.bits < held ? held
                             : std::min(precision_.max_bits,
                                        RoundUpTo64(std::max(mo.bits + 64, mo.bits * 5 / 4)));
    s = solve();
    on_axis = axis_verdict(*s) ? on_axis + 1 : 0;
  }
  if (!s->IsUsable() && on_axis >= 2) {  // double's verdict stands, with what was tried
    summary_.message +=
        fmt::format("; multiprecision up to {} bits agrees: {}", mo.bits, s->message);
    mp_active_ = false;
    return;
  }
  if (!s->IsUsable()) {
    std::string state;
    for (Eigen::Index i = 0; i < x.size(); ++i)
      state += fmt::format("{}{} = {}", i ? ", " : "", plant_.StateName(i),
                           i == ext && exponent != 0 ? ScaledValue{x(i), exponent}.Format(5)
                                                     : fmt::format("{:.6g}", x(i)));
    summary_.status = CareStatus::kPrecisionExhausted;
    summary_.message =
        fmt::format("at {}: no certified solution in double ({}) nor at {} bits ({}): {}", state,
                    double_failure, mo.bits, fixed ? "the fixed precision" : "the cap", s->message);
    summary_.precision_bits = mo.bits;
    summary_.within_double_range = true;
    mp_active_ = false;
    return;
  }
  if (try_lower) {
    mp_failed_lower_ = mo.bits < held ? 0 : mp_failed_lower_ + 1;
    mp_streak_ = 0;
  } else {
    mp_streak_ = mo.bits == mp_bits_ ? mp_streak_ + 1 : 0;
  }
  mp_bits_ = mo.bits;
  auto it = std::find_if(mp_counts_.begin(), mp_counts_.end(),
                         [&](const auto& e) { return e.first >= mo.bits; });
  if (it == mp_counts_.end() || it->first != mo.bits) it = mp_counts_.insert(it, {mo.bits, 0});
  ++it->second;
  ws_.P = mp_->P();
  ws_.K = mp_->K();
  NoteExtendedState(x, exponent);
  summary_.status = CareStatus::kSuccess;
  summary_.origin = CareOrigin::kMultiprecision;
  summary_.message.clear();
  summary_.relative_residual = s->relative_residual;
  summary_.rcond = -1.0;
  summary_.closed_loop_eigenvalues.setConstant(
      std::complex<double>(std::numeric_limits<double>::quiet_NaN(), 0.0));
  summary_.spectral_abscissa = std::numeric_limits<double>::quiet_NaN();
  summary_.refinement_steps_done = s->newton_steps;
  summary_.precision_bits = mo.bits;
  summary_.within_double_range = ws_.P.allFinite() && ws_.K.allFinite();
  mp_active_ = true;
}

void NfocController::set_precision(const PrecisionOptions& options) {
  options.Validate();
  precision_ = options;
}

NfocStats NfocController::stats() const {
  return {.warm_solves = warm_solves_,
          .warm_fallbacks = warm_fallbacks_,
          .warm_steps = warm_steps_,
          .warm_factorisations = warm_factorisations_,
          .multiprecision_solves = multiprecision_solves_,
          .full_solves = full_solves_,
          .precision = precision_counts()};
}

PrecisionCounts NfocController::precision_counts() const {
  PrecisionCounts c;
  c.double_updates = double_updates_;
  c.multiprecision = mp_counts_;
  c.max_bits = mp_counts_.empty() ? (double_updates_ > 0 ? 53 : 0) : mp_counts_.back().first;
  return c;
}

void NfocController::Reset() {
  last_ext_ = 0.0;
  last_ext_exponent_ = 0;
  have_previous_P_ = false;
  if (fast_) fast_->Reset();
  mp_active_ = false;
  if (mp_) mp_->Reset();
  mp_bits_ = 0;
  mp_streak_ = 0;
  mp_failed_lower_ = 0;
  double_updates_ = 0;
  mp_counts_.clear();
}

bool NfocController::follows_scaled_state() const {
  return plant_.extended_state() >= 0 && precision_.mode != PrecisionMode::kDouble;
}

bool NfocController::ComputeScaled(const ConstVecRef& s, int exponent, VecRef u) {
  if (exponent == 0) return Compute(s, u);
  const Eigen::Index ext = plant_.extended_state();
  if (!follows_scaled_state())
    throw InputError("exponent", "this controller does not follow a scaled state");
  plant_.FactoriseScaled(s, exponent, A_, B_);
  if (schedule_) {
    x_schedule_ = s;
    x_schedule_(ext) = std::copysign(std::numeric_limits<double>::max(), s(ext));
    schedule_(x_schedule_, Q_, R_);
    weights_symmetric_ = internal::IsSymmetric(Q_) && internal::IsSymmetric(R_);
  }
  summary_certified_ = false;
  if (!(Q_(ext, ext) > 0.0)) {
    summary_.status = CareStatus::kInaccurate;
    summary_.message = fmt::format(
        "{} = {} is past double's range, where the weight schedule gives it no weight (Q_c's "
        "energy reading): its scaled Riccati equation cannot be formed",
        plant_.StateName(ext), ScaledValue{s(ext), exponent}.Format(5));
    summary_.precision_bits = 0;
    summary_.within_double_range = false;
    mp_active_ = false;
    have_previous_P_ = false;
    return false;
  }
  // The double-precision path cannot hold D_q Q D_q: straight to MPFR, whose own last solution
  // is the warm start (every update past double's range comes after one in MPFR).
  summary_ = CareSummary{};
  summary_.status = CareStatus::kInaccurate;
  summary_.message = "double cannot hold the scaled weights D_q Q D_q";
  MultiprecisionUpdate(s, false, exponent);
  summary_.within_double_range = false;
  // ws_.P is in the scaled coordinates now: no double-precision warm start from it.
  have_previous_P_ = false;
  if (!summary_.IsUsable()) return false;
  mp_->ApplyGain(s, u);
  return true;
}

bool NfocController::Compute(const ConstVecRef& x, VecRef u) {
  if (!UpdateGain(x).IsUsable()) return false;
  if (mp_active_) {  // K's entries may be 1e70 against x6's: the sum in the working precision
    mp_->ApplyGain(x, u);
    return true;
  }
  // Coefficient-wise (m dot products of length n): the general product for these runtime sizes
  // is a gemv call with a memset, a visible share of a warm update.
  u.noalias() = -ws_.K.lazyProduct(x);
  return true;
}

}  // namespace nfoc
