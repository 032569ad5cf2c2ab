#include "nfoc/analysis/controllability.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "nfoc/error.hpp"

namespace nfoc {

bool ControllabilityOptions::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    if (FieldError e = internal::CheckFinite("relative_tolerance", relative_tolerance)) return e;
    if (!(relative_tolerance > 0.0 && relative_tolerance < 1.0))
      return FieldError{"relative_tolerance",
                        fmt::format("must be in (0, 1), got {:g}", relative_tolerance)};
    return {};
  };
  return internal::ReportValid(check(), why);
}

void ControllabilityOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

double MatlabEps(double x) {
  x = std::abs(x);
  if (!std::isfinite(x)) return std::numeric_limits<double>::quiet_NaN();
  if (x < std::numeric_limits<double>::min()) return std::numeric_limits<double>::denorm_min();
  int e = 0;
  std::frexp(x, &e);  // x = f 2^e with f in [1/2, 1): floor(log2 x) = e - 1
  return std::ldexp(1.0, e - 1 - 52);
}

Eigen::MatrixXd KalmanMatrix(const ConstMatRef& A, const ConstMatRef& B) {
  const Eigen::Index n = A.rows(), m = B.cols();
  internal::RequireSize("A", A, n, n);
  internal::RequireSize("B", B, n, m);
  Eigen::MatrixXd C(n, n * m);
  if (m == 0) return C;
  C.leftCols(m) = B;
  for (Eigen::Index k = 1; k < n; ++k)
    C.middleCols(k * m, m).noalias() = A * C.middleCols((k - 1) * m, m);
  return C;
}

namespace {

// Number of singular values (descending) strictly above tol.
int CountAbove(const Eigen::VectorXd& s, double tol) {
  int r = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i) r += s(i) > tol ? 1 : 0;
  return r;
}

// Ruiz equilibration: each sweep divides every row and then every column by the square root of
// its largest |entry|; the factors converge to a matrix whose non-zero rows and columns all have
// largest |entry| 1. Stops when every factor is within kRuizTol of 1 (usually a few tens of
// sweeps); the sweep cap only guards pathological input. Zero rows and columns are left alone.
constexpr double kRuizTol = 1e-9;

void Equilibrate(Eigen::MatrixXd& M, Eigen::VectorXd& row, Eigen::VectorXd& col) {
  row = Eigen::VectorXd::Ones(M.rows());
  col = Eigen::VectorXd::Ones(M.cols());
  auto factor = [](double norm) { return norm > 0.0 ? 1.0 / std::sqrt(norm) : 1.0; };
  for (int sweep = 0; sweep < 1000; ++sweep) {
    double worst = 0.0;
    for (Eigen::Index i = 0; i < M.rows(); ++i) {
      const double f = factor(M.row(i).cwiseAbs().maxCoeff());
      M.row(i) *= f;
      row(i) *= f;
      worst = std::max(worst, std::abs(f - 1.0));
    }
    for (Eigen::Index j = 0; j < M.cols(); ++j) {
      const double f = factor(M.col(j).cwiseAbs().maxCoeff());
      M.col(j) *= f;
      col(j) *= f;
      worst = std::max(worst, std::abs(f - 1.0));
    }
    if (worst < kRuizTol) return;
  }
}

}  // namespace

ControllabilityResult AnalyseControllability(const ConstMatRef& A, const ConstMatRef& B,
                                             const ControllabilityOptions& options) {
  options.Validate();
  const Eigen::Index n = A.rows(), m = B.cols();
  internal::RequireSize("A", A, n, n);
  internal::RequireSize("B", B, n, m);
  if (n == 0) throw InputError("A", "has no states");
  if (m == 0) throw InputError("B", "has no inputs");
  internal::RequireAllFinite("A", A);
  internal::RequireAllFinite("B", B);

  ControllabilityResult r;
  r.n = n;
  r.m = m;
  r.kalman = KalmanMatrix(A, B);
  if (!r.kalman.allFinite())
    throw InputError("A", "its powers overflow: the Kalman matrix is not finite");
  const double size = static_cast<double>(std::max(r.kalman.rows(), r.kalman.cols()));

  // Rules (a) and (b) on C as it stands.
  r.singular_values = Eigen::JacobiSVD<Eigen::MatrixXd>(r.kalman).singularValues();
  const double smax = r.singular_values(0);
  r.matlab_tolerance = size * MatlabEps(smax);
  r.rank_matlab = CountAbove(r.singular_values, r.matlab_tolerance);
  r.rank_rel = smax > 0.0 ? CountAbove(r.singular_values, options.relative_tolerance * smax) : 0;
  r.sigma_ratio = smax > 0.0 ? r.singular_values(n - 1) / smax : 0.0;
  r.matlab_tolerance_ratio = smax > 0.0 ? r.matlab_tolerance / smax : 0.0;

  // Measure (i): the same after equilibration.
  Eigen::MatrixXd E = r.kalman;
  Equilibrate(E, r.row_scale, r.col_scale);
  const Eigen::VectorXd se = Eigen::JacobiSVD<Eigen::MatrixXd>(E).singularValues();
  r.sigma_ratio_scaled = se(0) > 0.0 ? se(n - 1) / se(0) : 0.0;
  r.rank_scaled = CountAbove(se, size * MatlabEps(se(0)));

  // Measure (ii): PBH at each eigenvalue of A.
  Eigen::MatrixXd AB(n, n + m);
  AB << A, B;
  const double norm_AB = Eigen::JacobiSVD<Eigen::MatrixXd>(AB).singularValues()(0);
  if (!(norm_AB > 0.0)) {
    r.pbh_margin = 0.0;
    return r;
  }
  const Eigen::VectorXcd lambdas = Eigen::EigenSolver<Eigen::MatrixXd>(A, false).eigenvalues();
  Eigen::MatrixXcd M = AB.cast<std::complex<double>>();
  r.pbh_margin = std::numeric_limits<double>::infinity();
  for (Eigen::Index k = 0; k < lambdas.size(); ++k) {
    for (Eigen::Index i = 0; i < n; ++i) M(i, i) = A(i, i) - lambdas(k);
    const double smin = Eigen::JacobiSVD<Eigen::MatrixXcd>(M).singularValues()(n - 1) / norm_AB;
    if (smin < r.pbh_margin) {
      r.pbh_margin = smin;
      r.pbh_eigenvalue = lambdas(k);
    }
  }
  return r;
}

}  // namespace nfoc
