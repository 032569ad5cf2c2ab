#include "nfoc/twr/fall_certificate.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include <fmt/format.h>
#include <boost/multiprecision/mpfi.hpp>

#include "nfoc/analysis/forward_dual.hpp"
#include "nfoc/error.hpp"
#include "nfoc/sim/simulate.hpp"
#include "nfoc/units.hpp"

namespace nfoc {
namespace {

namespace mp = boost::multiprecision;
// Past this many generators the flattest are boxed (Girard): the cost per step stays bounded.
constexpr std::size_t kMaxGenerators = 400;
// 30 digits (~100 bits): the boxes' widths, not rounding, limit what the enclosure proves.
using Interval = mp::number<mp::mpfi_float_backend<30>, mp::et_off>;
using Box = std::array<Interval, 3>;  // theta_dot, psi, p (Flow)

// Eq. (3) in the coordinates (theta_dot, psi, p), p = (M11 + M12) theta_dot + (M12 + M22) psi_dot
// the momentum the motors cannot change: their torques act between wheel and body, so the sum of
// the two Lagrange equations has no voltage in it and p' = sin(psi) (MgL - MLR psi_dot theta_dot)
// - 2 fw theta_dot. The voltage then drives theta_dot alone, and psi_dot, recovered from p, moves
// with it by the small factor (M11 + M12) / (M12 + M22); in (theta_dot, psi, psi_dot) the voltage
// drives both rates, and an enclosure's boxes lose that link. M12 + M22 = M L^2 + Jpsi + M L R
// cos(psi) > 0 wherever L > R; a robot where it can vanish gets an unbounded enclosure, so no
// proof. Exact arithmetic on the model's constants: det is M11 M22 - M12^2 as written, not the
// rounded product the simulator keeps.
template <class T>
void Flow(const TwrLagrangeConstants& q, const T& theta_dot, const T& psi, const T& p, const T& vs,
          T& theta_ddot, T& psi_dot, T& p_dot) {
  using std::cos;
  using std::sin;
  const T s = sin(psi), co = cos(psi);
  const T M11(q.M11), M22(q.M22);
  const T M12 = T(q.MLR) * co - T(q.two_n2Jm);
  psi_dot = (p - (M11 + M12) * theta_dot) / (M12 + M22);
  const T F_theta = T(q.c) * vs - T(q.two_d_fw) * theta_dot + T(q.two_d) * psi_dot;
  const T F_psi = -T(q.c) * vs + T(q.two_d) * (theta_dot - psi_dot);
  const T rhs1 = F_theta + T(q.MLR) * s * psi_dot * psi_dot;
  const T rhs2 = F_psi + T(q.MgL) * s;
  theta_ddot = (M22 * rhs1 - M12 * rhs2) / (M11 * M22 - M12 * M12);
  p_dot =
      s * (T(q.MgL) - T(q.MLR) * psi_dot * theta_dot) - (T(q.two_d_fw) - T(q.two_d)) * theta_dot;
}

Box Rate(const TwrLagrangeConstants& q, const Box& z, const Interval& vs) {
  Box d;
  Flow(q, z[0], z[1], z[2], vs, d[0], d[1], d[2]);
  return d;
}

// f = g(z) + b(z) vs is affine in the voltage sum vs: one evaluation in Dual<4> at (z, vs)
// gives f, its z-Jacobian J (columns 0-2) and b (column 3).
using Jet = Dual<4, Interval>;
struct Linear {
  Box f;
  std::array<std::array<Interval, 3>, 3> J;
  Box b;
};
Linear Linearise(const TwrLagrangeConstants& q, const Box& z, const Interval& vs) {
  std::array<Jet, 3> j;
  for (int i = 0; i < 3; ++i) j[i] = Jet::Variable(z[i], i);
  const Jet v = Jet::Variable(vs, 3);
  std::array<Jet, 3> d;
  Flow(q, j[0], j[1], j[2], v, d[0], d[1], d[2]);
  Linear out;
  for (int r = 0; r < 3; ++r) {
    out.f[r] = d[r].v;
    out.b[r] = d[r].d[3];
    for (int c = 0; c < 3; ++c) out.J[r][c] = d[r].d[c];
  }
  return out;
}

// The Hessians of g = f(z, 0) over the box z: H[i][j][k] encloses d2 g_i / d z_j d z_k there.
using Jet2 = Dual<3, Dual<3, Interval>>;
std::array<std::array<std::array<Interval, 3>, 3>, 3> Hessian(const TwrLagrangeConstants& q,
                                                              const Box& z) {
  std::array<Jet2, 3> j;
  for (int i = 0; i < 3; ++i) j[i] = Jet2::Variable(Dual<3, Interval>::Variable(z[i], i), i);
  const Jet2 v(0.0);
  std::array<Jet2, 3> d;
  Flow(q, j[0], j[1], j[2], v, d[0], d[1], d[2]);
  std::array<std::array<std::array<Interval, 3>, 3>, 3> out;
  for (int r = 0; r < 3; ++r)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) out[r][a][b] = d[r].d[a].d[b];
  return out;
}

// Third derivatives of g over the box z: T[i][a][b][c].
using Jet3 = Dual<3, Dual<3, Dual<3, Interval>>>;
std::array<std::array<std::array<std::array<Interval, 3>, 3>, 3>, 3> ThirdDerivatives(
    const TwrLagrangeConstants& q, const Box& z) {
  std::array<Jet3, 3> j;
  for (int i = 0; i < 3; ++i)
    j[i] = Jet3::Variable(
        Dual<3, Dual<3, Interval>>::Variable(Dual<3, Interval>::Variable(z[i], i), i), i);
  const Jet3 v(0.0);
  std::array<Jet3, 3> d;
  Flow(q, j[0], j[1], j[2], v, d[0], d[1], d[2]);
  std::array<std::array<std::array<std::array<Interval, 3>, 3>, 3>, 3> out;
  for (int r = 0; r < 3; ++r)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b)
        for (int c = 0; c < 3; ++c) out[r][a][b][c] = d[r].d[a].d[b].d[c];
  return out;
}

// x = mid + [-rad, rad] with mid and rad doubles, rad rounded up.
void Split(const Interval& x, double& mid, double& rad) {
  mid = mp::median(x).convert_to<double>();
  const Interval m(mid);
  const double r = std::max(upper(x - m), upper(m - x)).convert_to<double>();
  rad = std::nextafter(r, std::numeric_limits<double>::infinity());
}

// The set c + sum_j G_j xi_j + [-r, r], xi in [-1, 1]^p: linear images keep the correlation
// a box loses (the wheel rate and the pitch rate move together under one voltage).
struct Zonotope {
  std::array<double, 3> c{};
  std::vector<std::array<double, 3>> G;
  std::array<double, 3> r{};

  Box Hull() const {
    Box out;
    for (int i = 0; i < 3; ++i) {
      Interval rad(r[i]);
      for (const auto& g : G) rad += Interval(std::abs(g[i]));
      out[i] = Interval(c[i]) + Interval(lower(-rad), upper(rad));
    }
    return out;
  }
  // Adds the interval x to coordinate i: its midpoint moves c, its radius goes to r.
  void AddInterval(int i, const Interval& x) {
    double mid, rad;
    Split(Interval(c[i]) + x, mid, rad);
    c[i] = mid;
    r[i] = std::nextafter(r[i] + rad, std::numeric_limits<double>::infinity());
  }
  // Girard's reduction: the generators that are most nearly boxes go into r.
  void Reduce(std::size_t max_generators) {
    if (G.size() <= max_generators) return;
    const auto score = [](const std::array<double, 3>& g) {
      const double l1 = std::abs(g[0]) + std::abs(g[1]) + std::abs(g[2]);
      return l1 - std::max({std::abs(g[0]), std::abs(g[1]), std::abs(g[2])});
    };
    std::sort(G.begin(), G.end(),
              [&](const auto& a, const auto& b) { return score(a) > score(b); });
    for (std::size_t j = max_generators / 2; j < G.size(); ++j)
      for (int i = 0; i < 3; ++i)
        r[i] = std::nextafter(r[i] + std::abs(G[j][i]), std::numeric_limits<double>::infinity());
    G.resize(max_generators / 2);
  }
};

// z + [0, h] f(b) for every entry.
Box Sweep(const Box& z, const Box& f, const Interval& h) {
  Box out;
  for (int i = 0; i < 3; ++i) out[i] = z[i] + h * f[i];
  return out;
}

bool Finite(const Box& b) {
  for (const Interval& x : b)
    if (!mp::isfinite(lower(x)) || !mp::isfinite(upper(x))) return false;
  return true;
}

// a inside b's interior, entry by entry.
bool Inside(const Box& a, const Box& b) {
  for (int i = 0; i < 3; ++i)
    if (!(lower(a[i]) > lower(b[i]) && upper(a[i]) < upper(b[i]))) return false;
  return true;
}

// b widened on both sides by a tenth of its width plus a margin, so a box grown from a point
// has room to hold its own sweep.
Box Inflate(const Box& b) {
  Box out;
  for (int i = 0; i < 3; ++i) {
    const Interval pad = Interval(0.1) * mp::width(b[i]) + Interval(1e-9);
    out[i] = Interval(lower(b[i] - pad), upper(b[i] + pad));
  }
  return out;
}

// The a-priori box over one step from z: every solution stays in it. Empty when none is found.
bool APrioriBox(const TwrLagrangeConstants& q, const Box& z, const Interval& vs,
                const Interval& span, Box& out) {
  Box b = Inflate(Sweep(z, Rate(q, z, vs), span));
  for (int attempt = 0; attempt < 12; ++attempt) {
    if (!Finite(b)) return false;
    const Box swept = Sweep(z, Rate(q, b, vs), span);
    if (!Finite(swept)) return false;
    if (Inside(swept, b)) {
      out = b;
      return true;
    }
    for (int i = 0; i < 3; ++i) b[i] = mp::hull(b[i], swept[i]);
    b = Inflate(b);
  }
  return false;
}

// A constant voltage on both motors from z0 over the horizon, the simulator's RK4 at a fifth of
// the step: true when it keeps |psi| <= limit throughout. Then no fall can be proved within the
// horizon, and the enclosure need not be tried.
bool ConstantHolds(const TwrModel& model, const Eigen::Vector3d& z0, double volts, double limit,
                   const FallCertificateOptions& o) {
  const double h = o.step_s / 5.0;
  const long n = std::lround(std::ceil(o.horizon_s / h));
  // Rk4Step's scratch, sized once.
  Eigen::VectorXd x = Eigen::VectorXd::Zero(TwrModel::kStates), k1 = x, k2 = x, k3 = x, k4 = x,
                  xs = x;
  x.segment<3>(1) = z0;  // theta and its integral do not enter Eq. (3)
  const Eigen::VectorXd u = Eigen::VectorXd::Constant(TwrModel::kInputs, volts);
  for (long k = 0; k < n; ++k) {
    Rk4Step(model, u, h, x, k1, k2, k3, k4, xs);
    if (!(std::abs(x(2)) <= limit)) return false;
  }
  return true;
}

double Lo(const Interval& x) {
  return lower(x).convert_to<double>();
}
double Hi(const Interval& x) {
  return upper(x).convert_to<double>();
}

FallCertificate Certify(const TwrModel& model, double lambda_V, const Eigen::Vector3d& z0,
                        const FallCertificateOptions& options) {
  const TwrLagrangeConstants& q = model.lagrange_constants();
  const double limit = options.max_pitch_deg * kDegToRad;  // the criterion's double
  FallCertificate c;
  for (const double volts : {lambda_V, 0.0, -lambda_V}) {
    if (ConstantHolds(model, z0, volts, limit, options)) {
      c.by_s = options.horizon_s;
      c.why = fmt::format("a constant {:g} V keeps |psi| <= {:g} deg over the horizon of {:g} s",
                          volts, options.max_pitch_deg, options.horizon_s);
      return c;
    }
  }

  const Interval vs(-2.0 * lambda_V, 2.0 * lambda_V);
  const Interval h(options.step_s);
  const Interval span(0.0, options.step_s);
  Zonotope z;
  {
    const Interval psi(z0(1)), M12 = Interval(q.MLR) * cos(psi) - Interval(q.two_n2Jm);
    const Interval p0 =
        (Interval(q.M11) + M12) * Interval(z0(0)) + (M12 + Interval(q.M22)) * Interval(z0(2));
    z.c = {z0(0), z0(1), 0.0};
    z.AddInterval(2, p0);
  }
  const long steps = std::lround(std::ceil(options.horizon_s / options.step_s));
  for (long k = 0; k < steps; ++k) {
    const Box hull = z.Hull();
    Box b;
    if (!APrioriBox(q, hull, vs, span, b)) {
      c.why = fmt::format(
          "no a-priori box at t = {:.4g} s (the enclosure of psi is [{:.4g}, {:.4g}] deg)", c.by_s,
          Lo(hull[1]) * kRadToDeg, Hi(hull[1]) * kRadToDeg);
      return c;
    }
    // z(t_k + h) = z_k + h g(z_k) + h b(z_k) vbar + the integral of f(z(s), v) - f(z_k, v),
    // vbar the mean voltage sum over the step (f is affine in it). Around the centre c, with
    // dz = z_k - c in the hull and Taylor's third-order form for g:
    //   z_k + h g(z_k) = c + h g(c) + (I + h Jg(c)) dz + h (dz' Hg(c) dz / 2 + Tg(xi)[dz]^3 / 6),
    //   h b(z_k) vbar = h b(c) vbar + h (b(z_k) - b(c)) vbar,
    // and the integral lies in h J(B) [0, h] F(B), B the a-priori box. The linear part maps the
    // generators (h b(c) vbar is the step's new one); the rest is an interval remainder.
    Box centre;
    for (int i = 0; i < 3; ++i) centre[i] = Interval(z.c[i]);
    const Linear at_c = Linearise(q, centre, Interval(0.0));
    const Linear over_hull = Linearise(q, hull, vs);
    const auto hess = Hessian(q, centre);
    const auto third = ThirdDerivatives(q, hull);
    const Linear over_b = Linearise(q, b, vs);
    const Box& fb = over_b.f;

    const Interval half(0.5), sixth = Interval(1.0) / Interval(6.0);
    Box remainder;
    for (int i = 0; i < 3; ++i) {
      Interval rem(0.0);
      for (int j = 0; j < 3; ++j) {
        const Interval dz = hull[j] - centre[j];
        for (int l = 0; l < 3; ++l) {
          const Interval dl = hull[l] - centre[l];
          if (l == j) {
            const Interval mag = abs(dz);
            rem += half * hess[i][j][j] * Interval(0.0, upper(mag * mag));
          } else {
            rem += half * hess[i][j][l] * dz * dl;
          }
          for (int m = 0; m < 3; ++m)
            rem += sixth * third[i][j][l][m] * dz * dl * (hull[m] - centre[m]);
        }
        rem += over_b.J[i][j] * (span * fb[j]);
      }
      rem += (over_hull.b[i] - at_c.b[i]) * vs;
      remainder[i] = h * rem;
    }

    // The box part and the generators through I + h Jg(c); the step's input is a new generator.
    for (int i = 0; i < 3; ++i) {
      if (z.r[i] > 0.0) {
        std::array<double, 3> g{};
        g[i] = z.r[i];
        z.G.push_back(g);
      }
    }
    z.r = {0.0, 0.0, 0.0};
    std::array<double, 3> spill{};
    for (auto& g : z.G) {
      std::array<double, 3> out{};
      for (int i = 0; i < 3; ++i) {
        Interval x = Interval(g[i]);
        for (int j = 0; j < 3; ++j) x += h * at_c.J[i][j] * Interval(g[j]);
        double rad;
        Split(x, out[i], rad);
        spill[i] = std::nextafter(spill[i] + rad, std::numeric_limits<double>::infinity());
      }
      g = out;
    }
    std::array<double, 3> input{};
    for (int i = 0; i < 3; ++i) {
      double rad;
      Split(h * at_c.b[i] * Interval(2.0 * lambda_V), input[i], rad);
      spill[i] = std::nextafter(spill[i] + rad, std::numeric_limits<double>::infinity());
    }
    z.G.push_back(input);
    z.r = spill;
    for (int i = 0; i < 3; ++i) z.AddInterval(i, h * at_c.f[i] + remainder[i]);
    z.Reduce(kMaxGenerators);

    const Box next = z.Hull();
    c.steps = static_cast<int>(k + 1);
    c.by_s = static_cast<double>(k + 1) * options.step_s;
    if (upper(next[1]) < -limit || lower(next[1]) > limit) {
      c.falls = true;
      return c;
    }
    if (!Finite(next)) {
      c.why = fmt::format("the enclosure overflowed at t = {:.4g} s", c.by_s);
      return c;
    }
  }
  const Box hull = z.Hull();
  c.why = fmt::format("at the horizon, {:.4g} s, the enclosure of psi is [{:.4g}, {:.4g}] deg",
                      c.by_s, Lo(hull[1]) * kRadToDeg, Hi(hull[1]) * kRadToDeg);
  return c;
}

}  // namespace

bool FallCertificateOptions::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    if (!(max_pitch_deg > 0.0 && max_pitch_deg <= 180.0))
      return FieldError{"max_pitch", fmt::format("must lie in (0, 180] deg, is {}", max_pitch_deg)};
    if (!(horizon_s > 0.0 && std::isfinite(horizon_s)))
      return FieldError{"horizon", fmt::format("must be a positive time, is {}", horizon_s)};
    if (!(step_s > 0.0 && step_s <= horizon_s))
      return FieldError{"step", fmt::format("must lie in (0, horizon], is {}", step_s)};
    if (horizon_s / step_s > 1e7)
      return FieldError{"step", "must be at least horizon / 1e7 (the enclosure's step count)"};
    return {};
  };
  return internal::ReportValid(check(), why);
}

void FallCertificateOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

std::string FallCertificate::Describe(double lambda_V, double max_pitch_deg) const {
  if (falls)
    return fmt::format(
        "no |v| <= {:g} V keeps |psi| <= {:g} deg: every voltage history passes it within {:.4g} "
        "s (validated enclosure)",
        lambda_V, max_pitch_deg, by_s);
  return fmt::format("fall not proved: {}", why);
}

FallCertificate CertifyFall(const TwrModel& model, double lambda_V, const Eigen::Vector3d& z0,
                            const FallCertificateOptions& options) {
  options.Validate();
  if (!(lambda_V > 0.0 && std::isfinite(lambda_V)))
    throw InputError("lambda", fmt::format("must be a positive voltage, is {}", lambda_V));
  if (!z0.allFinite()) throw InputError("z0", "must be finite (theta_dot, psi, psi_dot)");
  // MPFR keeps per-thread caches (the pi of sin and cos): freed here, or a worker thread that
  // certified a probe would leak them when it exits.
  struct FreeCaches {
    ~FreeCaches() { mpfr_free_cache2(MPFR_FREE_LOCAL_CACHE); }
  } free_caches;
  return Certify(model, lambda_V, z0, options);
}

}  // namespace nfoc
