#include "nfoc/twr/model.hpp"

#include <charconv>
#include <cmath>

#include <fmt/format.h>

#include "nfoc/error.hpp"

namespace nfoc {

bool TwrSdc::IsValid(std::string* why) const {
  if (std::isfinite(alpha) && alpha >= 0.0 && alpha <= 1.0) return true;
  if (why) *why = fmt::format("alpha: must be within [0, 1], got {}", alpha);
  return false;
}

std::string TwrSdc::ToString() const {
  if (alpha == 1.0) return "paper";
  if (alpha == 0.0) return "pitch";
  return fmt::format("alpha:{}", alpha);
}

TwrSdc ParseTwrSdc(std::string_view text, std::string_view field) {
  if (text == "paper") return {1.0};
  if (text == "pitch") return {0.0};
  constexpr std::string_view prefix = "alpha:";
  if (text.starts_with(prefix)) {
    const std::string_view number = text.substr(prefix.size());
    TwrSdc sdc{std::nan("")};
    const auto [end, ec] = std::from_chars(number.data(), number.data() + number.size(), sdc.alpha);
    if (ec != std::errc() || end != number.data() + number.size() || number.empty())
      throw InputError(std::string(field),
                       fmt::format("'{}' is not alpha:A with A a number in [0, 1]", text));
    if (!sdc.IsValid(nullptr))
      throw InputError(std::string(field),
                       fmt::format("alpha must be within [0, 1], got {}", sdc.alpha));
    return sdc;
  }
  throw InputError(
      std::string(field),
      fmt::format("unknown SDC '{}', expected paper, pitch or alpha:A (A in [0, 1])", text));
}

TwrCoefficients::TwrCoefficients(const RobotParameters& p) {
  const double n2Jm = p.n * p.n * p.Jm;
  const double mR2 = p.m * p.R * p.R;
  const double ML2 = p.M * p.L * p.L;
  const double MR2 = p.M * p.R * p.R;
  a = 2 * p.Jw * p.Jpsi + 2 * mR2 * ML2 + 4 * mR2 * n2Jm + 2 * MR2 * n2Jm + 2 * n2Jm * ML2 +
      2 * mR2 * p.Jpsi + MR2 * p.Jpsi + 2 * p.Jw * ML2 + 4 * p.Jw * n2Jm + 2 * n2Jm * p.Jpsi;
  f21 = ML2 + 2 * n2Jm + p.Jpsi;
  f42 = 2 * n2Jm + 2 * p.Jw + 2 * mR2 + MR2;
  two_n2_Jm = 2 * n2Jm;
  MRL = p.M * p.R * p.L;
  MgL = p.M * p.g * p.L;
  c = p.c();
  d = p.d();
  fw = p.fw;
}

TwrLagrangeConstants::TwrLagrangeConstants(const RobotParameters& p) {
  // Parenthesised as the per-call expressions in Accelerations() and VoltagesToForces() were
  // evaluated (left to right), so the values are the same bits.
  const double n2Jm = p.n * p.n * p.Jm;
  M11 = (2 * p.m + p.M) * p.R * p.R + 2 * p.Jw + 2 * n2Jm;
  M22 = p.M * p.L * p.L + p.Jpsi + 2 * n2Jm;
  M11M22 = M11 * M22;
  two_n2Jm = 2 * n2Jm;
  MLR = p.M * p.L * p.R;
  MgL = p.M * p.g * p.L;
  c = p.c();
  two_d_fw = 2 * (p.d() + p.fw);
  two_d = 2 * p.d();
}

Eigen::Vector2d VoltagesToForces(const RobotParameters& p, const ConstVecRef& x,
                                 const Eigen::Vector2d& v) {
  const double c = p.c(), d = p.d();
  const double vs = v(0) + v(1);
  return {c * vs - 2 * (d + p.fw) * x(1) + 2 * d * x(3), -c * vs + 2 * d * (x(1) - x(3))};
}

namespace {

struct StateTerms {
  double den;        // a + b(x3)
  double f22;        // = f41(x3)
  double e23_by_x3;  // e23(x3) / x3
  double e43_by_x3;
  double e24, e44;  // the centripetal terms' pitch-rate column (x4 sin(x3) M R L f21, ...)
  double c24_by_x3, c44_by_x3;  // the same terms' pitch column (x4^2 sinc(x3) M R L f21, ...)
};

StateTerms Terms(const TwrCoefficients& k, const RobotParameters& p, double x3, double x4) {
  // sinc from the same sin: Sinc(x3) would call libm's sin a second time.
  const double s = std::sin(x3), co = std::cos(x3);
  const double sc = std::abs(x3) < 1e-4 ? Sinc(x3) : s / x3;
  StateTerms t;
  const double MRL = k.MRL;
  t.den = k.a + MRL * MRL * s * s + 4 * MRL * co * k.two_n2_Jm / 2;
  t.f22 = k.two_n2_Jm - MRL * co;
  t.e23_by_x3 = sc * (k.two_n2_Jm * k.MgL - p.M * MRL * p.L * p.g * co);
  t.e43_by_x3 = sc * k.MgL * k.f42;
  t.e24 = x4 * s * MRL * k.f21;
  t.e44 = x4 * s * MRL * t.f22;
  t.c24_by_x3 = x4 * x4 * sc * MRL * k.f21;
  t.c44_by_x3 = x4 * x4 * sc * MRL * t.f22;
  return t;
}

}  // namespace

TwrForceModel::TwrForceModel(const RobotParameters& p) : p_(p), k_(p), q_(p) {}

void TwrForceModel::Factorise(const ConstVecRef& x, MatRef A, MatRef B) const {
  const StateTerms t = Terms(k_, p_, x(2), x(3));
  A.setZero();
  B.setZero();
  A(0, 1) = 1.0;
  A(1, 2) = t.e23_by_x3 / t.den;
  A(1, 3) = t.e24 / t.den;
  A(2, 3) = 1.0;
  A(3, 2) = t.e43_by_x3 / t.den;
  A(3, 3) = t.e44 / t.den;
  B(1, 0) = k_.f21 / t.den;
  B(1, 1) = t.f22 / t.den;
  B(3, 0) = t.f22 / t.den;
  B(3, 1) = k_.f42 / t.den;
}

void TwrForceModel::Dynamics(const ConstVecRef& x, const ConstVecRef& u, VecRef xdot) const {
  double theta_ddot, psi_ddot;
  TwrForcedAccelerations(q_, x(2), x(3), u(0), u(1), theta_ddot, psi_ddot);
  xdot << x(1), theta_ddot, x(3), psi_ddot;
}

std::string TwrForceModel::StateName(Eigen::Index i) const {
  static const char* names[] = {"theta", "theta_dot", "psi", "psi_dot"};
  return names[i];
}

TwrModel::TwrModel(const RobotParameters& p, const TwrSdc& sdc) : p_(p), k_(p), q_(p), sdc_(sdc) {
  if (std::string why; !sdc.IsValid(&why)) throw InputError("sdc", why);
}

void TwrModel::Factorise(const ConstVecRef& x, MatRef A, MatRef B) const {
  const StateTerms t = Terms(k_, p_, x(2), x(3));
  const double f41 = t.f22;
  // The paper's SDC (alpha = 1) takes exactly the expressions it always had: 1 * e and e + 0 are
  // the same bits.
  const double alpha = sdc_.alpha, beta = 1.0 - alpha;
  const double em23_by_x3 = t.e23_by_x3 + beta * t.c24_by_x3;
  const double em43_by_x3 = t.e43_by_x3 + beta * t.c44_by_x3;
  const double em22 = 2 * k_.d * t.f22 - 2 * (k_.d + k_.fw) * k_.f21;
  const double em24 = alpha * t.e24 + 2 * k_.d * (k_.f21 - t.f22);
  const double fm21 = k_.c * (k_.f21 - t.f22);
  const double em42 = 2 * k_.d * k_.f42 - 2 * (k_.d + k_.fw) * f41;
  const double em44 = alpha * t.e44 + 2 * k_.d * (f41 - k_.f42);
  const double fm41 = k_.c * (f41 - k_.f42);
  const double inv = 1.0 / t.den;
  // Through fixed-size maps: zeroing a runtime-size Ref is a memset call (an eighth of this).
  using Stride = Eigen::OuterStride<>;
  Eigen::Map<Eigen::Matrix<double, 5, 5>, 0, Stride>(A.data(), Stride(A.outerStride())).setZero();
  Eigen::Map<Eigen::Matrix<double, 5, 2>, 0, Stride>(B.data(), Stride(B.outerStride())).setZero();
  A(0, 1) = 1.0;
  A(1, 1) = em22 * inv;
  A(1, 2) = em23_by_x3 * inv;
  A(1, 3) = em24 * inv;
  A(2, 3) = 1.0;
  A(3, 1) = em42 * inv;
  A(3, 2) = em43_by_x3 * inv;
  A(3, 3) = em44 * inv;
  A(4, 0) = 1.0;
  B(1, 0) = B(1, 1) = fm21 * inv;
  B(3, 0) = B(3, 1) = fm41 * inv;
}

void TwrModel::Dynamics(const ConstVecRef& x, const ConstVecRef& u, VecRef xdot) const {
  // VoltagesToForces() with the gains hoisted (it divides twice per call for c and d).
  double theta_ddot, psi_ddot;
  TwrVoltageAccelerations(q_, x(1), x(2), x(3), u(0) + u(1), theta_ddot, psi_ddot);
  xdot << x(1), theta_ddot, x(3), psi_ddot, x(0);
}

std::string TwrModel::StateName(Eigen::Index i) const {
  static const char* names[] = {"theta", "theta_dot", "psi", "psi_dot", "theta_int"};
  return names[i];
}

void TwrModel::Linearised(Eigen::MatrixXd& A, Eigen::MatrixXd& B) const {
  // Eq. (4), with the paper's L-subscripted constants.
  const double bL = 4 * k_.MRL * k_.two_n2_Jm / 2;
  const double den = k_.a + bL;
  const double f22L = k_.two_n2_Jm - k_.MRL, f41L = f22L;
  const double em22L = 2 * k_.d * f22L - 2 * (k_.d + k_.fw) * k_.f21;
  const double e23L = k_.two_n2_Jm * p_.L * p_.M * p_.g - p_.M * k_.MRL * p_.L * p_.g;
  const double em24L = 2 * k_.d * (k_.f21 - f22L);
  const double em42L = 2 * k_.d * k_.f42 - 2 * (k_.d + k_.fw) * f41L;
  const double e43L = k_.MgL * k_.f42;
  const double em44L = 2 * k_.d * (f41L - k_.f42);
  const double fm21L = k_.c * (k_.f21 - f22L);
  const double fm41L = k_.c * (f41L - k_.f42);
  A = Eigen::MatrixXd::Zero(kStates, kStates);
  B = Eigen::MatrixXd::Zero(kStates, kInputs);
  A(0, 1) = 1.0;
  A(1, 1) = em22L / den;
  A(1, 2) = e23L / den;
  A(1, 3) = em24L / den;
  A(2, 3) = 1.0;
  A(3, 1) = em42L / den;
  A(3, 2) = e43L / den;
  A(3, 3) = em44L / den;
  A(4, 0) = 1.0;
  B(1, 0) = B(1, 1) = fm21L / den;
  B(3, 0) = B(3, 1) = fm41L / den;
}

}  // namespace nfoc
