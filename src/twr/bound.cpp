#include "nfoc/twr/bound.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numbers>

#include <fmt/format.h>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "nfoc/control/lqr.hpp"
#include "nfoc/error.hpp"
#include "nfoc/io/csv.hpp"
#include "nfoc/io/gnuplot.hpp"
#include "nfoc/model/linear_plant.hpp"
#include "nfoc/sim/simulate.hpp"

namespace nfoc {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr int kZ[3] = {1, 2, 3};  // z = (x2, x3, x4) in Eq. (3)'s state

void ReducedLinearised(const TwrModel& model, Eigen::MatrixXd& A, Eigen::VectorXd& b) {
  Eigen::MatrixXd Af, Bf;
  model.Linearised(Af, Bf);
  A.resize(3, 3);
  b.resize(3);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) A(i, j) = Af(kZ[i], kZ[j]);
    b(i) = Bf(kZ[i], 0) + Bf(kZ[i], 1);
  }
}

// Both motors at v_k on the k-th interval: the open-loop history as a Controller for Simulate.
class HeldHistory final : public Controller {
 public:
  HeldHistory(const Eigen::VectorXd& v, int substeps) : v_(v), substeps_(substeps) {}
  Eigen::Index state_dim() const override { return TwrModel::kStates; }
  Eigen::Index input_dim() const override { return TwrModel::kInputs; }
  std::string name() const override { return "recovery"; }
  void Reset() override { calls_ = 0; }
  bool Compute(const ConstVecRef&, VecRef u) override {
    const Eigen::Index k = std::min<Eigen::Index>(calls_++ / substeps_, v_.size() - 1);
    u.setConstant(v_(k));
    return true;
  }
  const Eigen::MatrixXd& gain() const override { return K_; }
  const CareSummary& last_summary() const override { return summary_; }

 private:
  const Eigen::VectorXd& v_;
  int substeps_;
  Eigen::Index calls_ = 0;
  Eigen::MatrixXd K_;
  CareSummary summary_;
};

}  // namespace

LinearRecoveryDynamics TwrLinearRecoveryDynamics(const TwrModel& model) {
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
  ReducedLinearised(model, A, b);
  return LinearRecoveryDynamics(A, b);
}

bool TwrRecoveryBox::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    const double w[3] = {wheel_rate_deg_s, pitch_deg, pitch_rate_deg_s};
    const char* names[3] = {"wheel rate", "pitch", "pitch rate"};
    for (int i = 0; i < 3; ++i)
      if (!(w[i] > 0.0) || !std::isfinite(w[i]))
        return FieldError{"box", fmt::format("the {} half-width must be positive and finite, is {}",
                                             names[i], w[i])};
    return {};
  };
  return internal::ReportValid(check(), why);
}

void TwrRecoveryBox::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

Eigen::VectorXd TwrRecoveryBox::Radians() const {
  return Eigen::Vector3d(wheel_rate_deg_s, pitch_deg, pitch_rate_deg_s) * kDeg;
}

bool TwrBoundOptions::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    if (saturation_V && !(*saturation_V > 0.0 && std::isfinite(*saturation_V)))
      return FieldError{"saturation",
                        fmt::format("must be a positive voltage, is {}", *saturation_V)};
    if (FieldError e = internal::FirstError(box)) return e;
    if (FieldError e = internal::CheckNonNegative("lo", lo_deg)) return e;
    if (!(hi_deg > lo_deg && hi_deg < 180.0)) return FieldError{"hi", "must lie in (lo, 180) deg"};
    if (FieldError e = internal::CheckPositive("resolution", resolution_deg)) return e;
    if (FieldError e = internal::CheckPositive("horizon", horizon_s)) return e;
    if (intervals < 2 || intervals > 100000)
      return FieldError{"intervals", "must lie in [2, 100000]"};
    if (substeps < 1 || substeps > 1000) return FieldError{"substeps", "must lie in [1, 1000]"};
    if (replay_refinement < 1 || replay_refinement > 100)
      return FieldError{"replay_refinement", "must lie in [1, 100]"};
    return {};
  };
  return internal::ReportValid(check(), why);
}

void TwrBoundOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

TwrBoxCertificate CertifyTwrBox(const TwrModel& model, const TwrWeights& weights,
                                const TwrRecoveryBox& box, std::optional<double> saturation_V) {
  box.Validate();
  TwrBoxCertificate c;
  if (!saturation_V) {
    c.certified = true;  // unsaturated LQR: the linearised closed loop is globally stable
    return c;
  }
  Eigen::MatrixXd A, B;
  model.Linearised(A, B);
  const LqrResult lqr =
      Lqr(A, B, weights.Q.asDiagonal().toDenseMatrix(), weights.R.asDiagonal().toDenseMatrix());
  if (!lqr.summary.IsUsable()) {
    c.level_ratio = std::numeric_limits<double>::infinity();
    return c;
  }
  const Eigen::MatrixXd Pinv = lqr.P.inverse();
  double kPk = 0.0;
  for (Eigen::Index r = 0; r < lqr.K.rows(); ++r)
    kPk = std::max(kPk, (lqr.K.row(r) * Pinv * lqr.K.row(r).transpose())(0, 0));
  const double level = *saturation_V * *saturation_V / kPk;
  // x' P x is convex: its maximum over the box is at a vertex.
  const Eigen::VectorXd w = box.Radians();
  double worst = 0.0;
  for (int s = 0; s < 8; ++s) {
    Eigen::VectorXd x = Eigen::VectorXd::Zero(TwrModel::kStates);
    for (int i = 0; i < 3; ++i) x(kZ[i]) = (s >> i & 1 ? 1.0 : -1.0) * w(i);
    worst = std::max(worst, x.dot(lqr.P * x));
  }
  c.level_ratio = worst / level;
  c.certified = c.level_ratio <= 1.0;
  return c;
}

double TwrSlabBoundDeg(const TwrModel& model, double saturation_V) {
  internal::RequirePositive("saturation", saturation_V);
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
  ReducedLinearised(model, A, b);
  // Left eigenvectors of A are the right ones of A'.
  Eigen::EigenSolver<Eigen::MatrixXd> es(A.transpose());
  int unstable = -1, count = 0;
  for (int i = 0; i < 3; ++i)
    if (es.eigenvalues()(i).real() > 0.0) unstable = i, ++count;
  if (count != 1 || std::abs(es.eigenvalues()(unstable).imag()) > 0.0)
    throw InputError("params", "the linearised robot needs exactly one real unstable pole");
  const double p = es.eigenvalues()(unstable).real();
  const Eigen::VectorXd w = es.eigenvectors().col(unstable).real();
  return std::abs(w.dot(b)) * saturation_V / (p * std::abs(w(1))) / kDeg;
}

TwrReplay ReplayTwrRecovery(const TwrModel& model, bool linearised, double pitch_deg,
                            const RecoverySolution& s, const TwrRecoveryBox& box, int substeps) {
  Eigen::MatrixXd A, B;
  model.Linearised(A, B);
  const LinearPlant linear(A, B);
  const SdcPlant& plant = linearised ? static_cast<const SdcPlant&>(linear) : model;
  HeldHistory history(s.v, substeps);
  SimulationOptions o;
  const Eigen::Index steps = s.v.size() * substeps;
  o.dt = s.time / static_cast<double>(steps);
  o.duration = s.time;
  o.record = Record::kSummary;
  Eigen::VectorXd x0 = Eigen::VectorXd::Zero(TwrModel::kStates);
  x0(2) = pitch_deg * kDeg;
  const SimulationResult r = Simulate(plant, history, x0, o);
  TwrReplay out;
  out.substeps = substeps;
  out.end_z.resize(3);
  const Eigen::VectorXd w = box.Radians();
  for (int i = 0; i < 3; ++i) {
    out.end_z(i) = r.summary.last_x(kZ[i]);
    out.end_ratio = std::max(out.end_ratio, std::abs(out.end_z(i)) / w(i));
  }
  if (r.status != RunStatus::kCompleted) out.end_ratio = std::numeric_limits<double>::infinity();
  return out;
}

TwrBoundResult ComputeTwrBound(const RobotParameters& params, const TwrWeights& weights,
                               const TwrBoundOptions& options) {
  options.Validate();
  weights.Validate();
  const TwrModel model(params);
  const TwrRecoveryDynamics nonlinear(model);
  const LinearRecoveryDynamics linear = TwrLinearRecoveryDynamics(model);
  const RecoveryDynamics& f =
      options.linearised ? static_cast<const RecoveryDynamics&>(linear) : nonlinear;
  RecoveryBoundOptions search;
  search.lo = options.lo_deg;
  search.hi = options.hi_deg;
  search.resolution = options.resolution_deg;
  search.recovery.input_limit =
      options.saturation_V ? *options.saturation_V : std::numeric_limits<double>::infinity();
  search.recovery.box = options.box.Radians();
  search.recovery.horizon = options.horizon_s;
  search.recovery.intervals = options.intervals;
  search.recovery.substeps = options.substeps;
  TwrBoundResult r;
  r.certificate = CertifyTwrBox(model, weights, options.box, options.saturation_V);
  if (options.saturation_V) r.slab_deg = TwrSlabBoundDeg(model, *options.saturation_V);
  r.search = FindRecoveryBound(
      f, [](double pitch_deg) { return Eigen::Vector3d(0.0, pitch_deg * kDeg, 0.0).eval(); },
      search);
  r.bound_deg = r.search.last_recoverable;
  r.first_unrecoverable_deg = r.search.first_unrecoverable;
  if (r.ok() && r.search.minimum_time &&
      r.search.minimum_time->status == RecoveryStatus::kRecoverable) {
    r.replay = ReplayTwrRecovery(model, options.linearised, *r.bound_deg, *r.search.minimum_time,
                                 options.box, options.substeps);
    r.replay_fine =
        ReplayTwrRecovery(model, options.linearised, *r.bound_deg, *r.search.minimum_time,
                          options.box, options.substeps * options.replay_refinement);
  }
  return r;
}

const RecoverySolution* TwrBoundHistory(const TwrBoundResult& r) {
  for (const std::optional<RecoverySolution>* s : {&r.search.minimum_time, &r.search.at_limit})
    if (*s && (*s)->status == RecoveryStatus::kRecoverable && (*s)->z.size() > 0) return &**s;
  return nullptr;
}

std::string TwrRecoveryCsv(const RecoverySolution& s) {
  std::string csv = "t,v,theta_dot,psi,psi_dot\n";
  const Eigen::Index N = s.v.size();
  for (Eigen::Index k = 0; k <= N; ++k)
    csv += fmt::format("{:.9g},{:.9g},{:.12g},{:.12g},{:.12g}\n", s.t(k), s.v(std::min(k, N - 1)),
                       s.z(0, k), s.z(1, k), s.z(2, k));
  return csv;
}

std::string WriteTwrBound(const TwrBoundResult& r, const TwrBoundOptions& options,
                          const std::string& dir) {
  namespace fs = std::filesystem;
  const RecoverySolution* s = TwrBoundHistory(r);
  if (s == nullptr) return "no recovery history to draw";
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError("out", fmt::format("cannot create '{}': {}", dir, ec.message()));
  WriteFileAtomically((fs::path(dir) / "bound.csv").string(), TwrRecoveryCsv(*s), "out");
  const bool fastest = s == &*r.search.minimum_time;
  const std::string title = fmt::format(
      "{} from the bound, {:.2f} deg, {}: {:.3f} s",
      fastest ? "fastest recovery" : "a recovery (not the fastest)", *r.bound_deg,
      options.saturation_V ? fmt::format("|v| <= {:g} V", *options.saturation_V) : "unlimited",
      s->time);
  const std::string body = fmt::format(
      "set multiplot layout 2,1 title {} noenhanced\n"
      "set datafile separator ','\nset grid\n"
      "set ylabel 'motor voltage v1 = v2 [V]'\n"
      "plot 'bound.csv' using 1:2 with steps lw 2 notitle\n"
      "set xlabel 't [s]'\nset ylabel 'deg, deg/s'\n"
      "plot 'bound.csv' using 1:($4*180/pi) with lines lw 2 title 'pitch x3', "
      "'' using 1:($5*180/pi) with lines title 'pitch rate x4', "
      "'' using 1:($3*180/pi) with lines title 'wheel rate x2'\n"
      "unset multiplot\n",
      GnuplotQuote(title));
  const GnuplotResult g = RenderGnuplot(body, (fs::path(dir) / "bound").string());
  return g.ok() ? std::string() : g.message;
}

}  // namespace nfoc
