#include "nfoc/riccati/care_extended.hpp"

#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/QR>
#include <boost/multiprecision/eigen.hpp>
#include <boost/multiprecision/float128.hpp>

namespace nfoc {

const char* ToString(ExtendedPrecision precision) {
  return precision == ExtendedPrecision::kLongDouble ? "long-double" : "quad";
}

namespace {

using std::abs;
using std::exp;
using std::log;
using std::sqrt;

template <typename T>
ExtendedCareResult Solve(const Eigen::Ref<const Eigen::MatrixXd>& A0,
                         const Eigen::Ref<const Eigen::MatrixXd>& B0,
                         const Eigen::Ref<const Eigen::MatrixXd>& Q0,
                         const Eigen::Ref<const Eigen::MatrixXd>& R0, int max_iterations) {
  using Mat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
  const Eigen::Index n = A0.rows();
  ExtendedCareResult out;

  // Symplectic diagonal scaling x = D x~ chosen so that each state's row and column of H have
  // comparable size (powers of two, so exact). Badly scaled states (x6 ~ 1e9) need it most.
  Eigen::VectorXd d = Eigen::VectorXd::Ones(n);
  {
    const Eigen::MatrixXd G0 = B0 * R0.llt().solve(B0.transpose());
    for (int sweep = 0; sweep < 8; ++sweep) {
      for (Eigen::Index i = 0; i < n; ++i) {
        // Under x_i -> d_i x_i: G_ii ~ 1/d_i^2, Q_ii ~ d_i^2. Balance the two blocks' rows.
        double g = 0, q = 0;
        for (Eigen::Index j = 0; j < n; ++j) {
          g += std::abs(G0(i, j)) / (d(i) * d(j));
          q += std::abs(Q0(i, j)) * d(i) * d(j);
        }
        if (g > 0 && q > 0) d(i) *= std::exp2(std::round(0.25 * std::log2(g / q)));
      }
    }
  }
  const Mat D = d.cast<T>().asDiagonal();
  const Mat Dinv = d.cwiseInverse().cast<T>().asDiagonal();
  const Mat A = Dinv * A0.cast<T>() * D;
  const Mat B = Dinv * B0.cast<T>();
  const Mat Q = D * Q0.cast<T>() * D;
  const Mat R = R0.cast<T>();
  const Mat G = B * R.llt().solve(B.transpose());
  Mat Z(2 * n, 2 * n);
  Z << A, -G, -Q, -A.transpose();
  const T eps = Eigen::NumTraits<T>::epsilon();
  const T tol = T(100) * eps * T(static_cast<double>(2 * n));
  bool scale = true;
  T last_change = T(1e300);
  Eigen::PartialPivLU<Mat> lu(2 * n);
  for (out.iterations = 1; out.iterations <= max_iterations; ++out.iterations) {
    lu.compute(Z);
    const Mat Zi = lu.inverse();
    T c = T(1);
    if (scale) {
      // Norm scaling c = sqrt(||Z^-1|| / ||Z||) (Higham): it pulls eigenvalues of very different
      // magnitude (here 1e-8 next to 1e4) towards 1 together, where determinant scaling only
      // fixes their geometric mean.
      const T nz = Z.cwiseAbs().colwise().sum().maxCoeff();
      const T ni = Zi.cwiseAbs().colwise().sum().maxCoeff();
      c = sqrt(ni / nz);
    }
    const Mat Zn = (c * Z + Zi / c) / T(2);
    const T change = (Zn - Z).cwiseAbs().colwise().sum().maxCoeff();
    const T size = Zn.cwiseAbs().colwise().sum().maxCoeff();
    Z = Zn;
    if (!(change == change)) break;              // NaN
    if (change < T(1e-3) * size) scale = false;  // scaling only slows the final quadratic phase
    if (change <= tol * size) break;
    // Ill-conditioned problems stagnate at cond * eps, far above tol: once unscaled, stop when
    // the change no longer falls quadratically, provided it has become small.
    if (!scale && change < sqrt(eps) * size && change > T(0.5) * last_change) break;
    last_change = change;
  }
  if (out.iterations > max_iterations || !Z.allFinite()) {
    out.message = fmt::format("sign iteration did not converge in {} iterations", max_iterations);
    return out;
  }
  // Stable eigenvalues count: trace(sign(H)) = (#unstable - #stable).
  const T tr = Z.trace();
  out.stable_count = static_cast<int>(
      std::lround(static_cast<double>((T(static_cast<double>(2 * n)) - tr) / T(2))));
  if (out.stable_count != n) {
    out.message =
        fmt::format("the Hamiltonian has {} stable eigenvalues in {}-bit arithmetic (need {})",
                    out.stable_count, std::numeric_limits<T>::digits, n);
    return out;
  }
  const Mat I = Mat::Identity(n, n);
  Mat lhs(2 * n, n), rhs(2 * n, n);
  lhs << Z.topRightCorner(n, n), Z.bottomRightCorner(n, n) + I;
  rhs << -(Z.topLeftCorner(n, n) + I), -Z.bottomLeftCorner(n, n);
  Mat Ps = lhs.colPivHouseholderQr().solve(rhs);
  Ps = ((Ps + Ps.transpose()) / T(2)).eval();  // eval: Ps on both sides of a transpose aliases
  // Residual in T, on the unscaled problem: P = D^-1 Ps D^-1.
  const Mat P = Dinv * Ps * Dinv;
  const Mat A1 = A0.cast<T>(), B1 = B0.cast<T>(), Q1 = Q0.cast<T>();
  const Mat BtP = B1.transpose() * P;
  const Mat PGP = BtP.transpose() * R.llt().solve(BtP);
  const Mat AtP = A1.transpose() * P;
  const Mat res = AtP + AtP.transpose() - PGP + Q1;
  const T denom = T(2) * AtP.norm() + PGP.norm() + Q1.norm();
  out.relative_residual = static_cast<double>(denom > T(0) ? T(res.norm() / denom) : T(res.norm()));
  out.P = P.unaryExpr([](const T& v) { return static_cast<double>(v); });
  if (!out.P.allFinite()) {
    out.message = "P has non-finite entries";
    return out;
  }
  out.ok = true;
  return out;
}

}  // namespace

ExtendedCareResult SolveCareExtended(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                     const Eigen::Ref<const Eigen::MatrixXd>& B,
                                     const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                     const Eigen::Ref<const Eigen::MatrixXd>& R,
                                     ExtendedPrecision precision, int max_iterations) {
  if (precision == ExtendedPrecision::kLongDouble)
    return Solve<long double>(A, B, Q, R, max_iterations);
  return Solve<boost::multiprecision::float128>(A, B, Q, R, max_iterations);
}

}  // namespace nfoc
