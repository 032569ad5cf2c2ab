#pragma once
// The inverted pendulum on a cart of cart_pendulum.cpp, as an nfoc::SdcPlant of our own. A header
// so that the Python tests (python/tests/test_plant.py, through nfoc._testing) run this very
// plant against their Python twin step for step.
#include <cmath>

#include <nfoc/model/plant.hpp>

// x = [cart position (m), cart speed (m/s), pole angle from upright (rad), its rate (rad/s)],
// u = the force on the cart (N). A point mass m on a massless rod of length l, cart mass M.
class CartPendulum final : public nfoc::SdcPlant {
 public:
  Eigen::Index state_dim() const override { return 4; }
  Eigen::Index input_dim() const override { return 1; }
  // x' = A(x) x + B(x) u with sin(th) = (sin(th) / th) th: the pole's angle enters A linearly.
  void Factorise(const nfoc::ConstVecRef& x, nfoc::MatRef A, nfoc::MatRef B) const override {
    const double s = std::sin(x(2)), c = std::cos(x(2)), d = M + m * s * s;
    const double sinc = x(2) == 0.0 ? 1.0 : s / x(2);
    A.setZero();
    A(0, 1) = A(2, 3) = 1.0;
    A(1, 2) = -m * g * c * sinc / d, A(1, 3) = m * l * x(3) * s / d;
    A(3, 2) = (M + m) * g * sinc / (l * d), A(3, 3) = -m * x(3) * s * c / d;
    B << 0.0, 1.0 / d, 0.0, -c / (l * d);
  }
  void Dynamics(const nfoc::ConstVecRef& x, const nfoc::ConstVecRef& u,
                nfoc::VecRef xdot) const override {
    const double s = std::sin(x(2)), c = std::cos(x(2)), d = M + m * s * s, w2 = x(3) * x(3);
    xdot << x(1), (u(0) + m * s * (l * w2 - g * c)) / d, x(3),
        (-u(0) * c - m * l * w2 * s * c + (M + m) * g * s) / (l * d);
  }
  double M = 1.0, m = 0.3, l = 0.5, g = 9.81;
};
