#pragma once
// Forward-mode automatic differentiation: a value with its derivatives along N directions.
// Enough arithmetic for rigid-body dynamics (+, -, *, /, sin, cos), so a model written once
// as a template on its scalar gives f in double, its exact Jacobian in Dual<N> and, nested
// (Dual<N, Dual<N>>: forward over forward), its exact Hessian. Chosen over Ceres' Jet to keep
// the solver's dependencies to IPOPT alone; tested against finite differences.
#include <array>
#include <cmath>

namespace nfoc {

template <int N, class S = double>
struct Dual {
  S v = S(0.0);          ///< the value
  std::array<S, N> d{};  ///< d v / d (direction i)

  Dual() = default;
  Dual(double value) : v(value) {}  // NOLINT: constants mix with duals as in formulas
  /// The independent variable number @p i (0 <= i < N) at @p value.
  static Dual Variable(const S& value, int i) {
    Dual r;
    r.v = value;
    r.d[i] = S(1.0);
    return r;
  }

  Dual& operator+=(const Dual& b) {
    v += b.v;
    for (int i = 0; i < N; ++i) d[i] += b.d[i];
    return *this;
  }
  Dual& operator-=(const Dual& b) {
    v -= b.v;
    for (int i = 0; i < N; ++i) d[i] -= b.d[i];
    return *this;
  }
  Dual& operator*=(const Dual& b) {
    for (int i = 0; i < N; ++i) d[i] = d[i] * b.v + v * b.d[i];
    v *= b.v;
    return *this;
  }
  Dual& operator/=(const Dual& b) {
    const S q = v / b.v;
    for (int i = 0; i < N; ++i) d[i] = (d[i] - q * b.d[i]) / b.v;
    v = q;
    return *this;
  }
  friend Dual operator+(Dual a, const Dual& b) { return a += b; }
  friend Dual operator-(Dual a, const Dual& b) { return a -= b; }
  friend Dual operator*(Dual a, const Dual& b) { return a *= b; }
  friend Dual operator/(Dual a, const Dual& b) { return a /= b; }
  friend Dual operator-(Dual a) {
    a.v = -a.v;
    for (int i = 0; i < N; ++i) a.d[i] = -a.d[i];
    return a;
  }
};

template <int N, class S>
Dual<N, S> sin(const Dual<N, S>& a) {
  using std::cos;
  using std::sin;
  Dual<N, S> r;
  r.v = sin(a.v);
  const S c = cos(a.v);
  for (int i = 0; i < N; ++i) r.d[i] = c * a.d[i];
  return r;
}

template <int N, class S>
Dual<N, S> cos(const Dual<N, S>& a) {
  using std::cos;
  using std::sin;
  Dual<N, S> r;
  r.v = cos(a.v);
  const S s = -sin(a.v);
  for (int i = 0; i < N; ++i) r.d[i] = s * a.d[i];
  return r;
}

/// The value of a double or a dual, for code templated on its scalar.
inline double ValueOf(double a) {
  return a;
}
template <int N, class S>
double ValueOf(const Dual<N, S>& a) {
  return ValueOf(a.v);
}

}  // namespace nfoc
