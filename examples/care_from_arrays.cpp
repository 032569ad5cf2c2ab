// A continuous-time algebraic Riccati equation A'X + XA - XBR^-1B'X + Q = 0 from plain arrays:
// a mass on a spring with friction, pushed by a force, weighted on position, speed and force.
#include <cstdio>

#include <Eigen/Dense>  // R.inverse() needs Eigen's LU module
#include <nfoc/riccati/care.hpp>

int main() {
  // Row-major, as written: x = [position, speed], x' = A x + B u.
  const double a[] = {0.0, 1.0,     //
                      -2.0, -0.5};  // spring 2 N/m, friction 0.5 N s/m, mass 1 kg
  const double b[] = {0.0,          //
                      1.0};
  const double q[] = {10.0, 0.0,  //
                      0.0, 1.0};
  const double r[] = {0.1};
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const Eigen::MatrixXd A = Eigen::Map<const RowMajor>(a, 2, 2);
  const Eigen::MatrixXd B = Eigen::Map<const RowMajor>(b, 2, 1);
  const Eigen::MatrixXd Q = Eigen::Map<const RowMajor>(q, 2, 2);
  const Eigen::MatrixXd R = Eigen::Map<const RowMajor>(r, 1, 1);

  nfoc::CareWorkspace ws(2, 1);  // n = 2 states, m = 1 input
  const nfoc::CareSummary summary = nfoc::SolveCare(A, B, Q, R, nfoc::CareOptions{}, ws);
  std::printf("status: %s\n", nfoc::ToString(summary.status));
  if (!summary.IsUsable()) {
    std::printf("%s\n", summary.BriefReport().c_str());
    return 1;
  }
  std::printf("X = [%.15g %.15g; %.15g %.15g]\n", ws.P(0, 0), ws.P(0, 1), ws.P(1, 0), ws.P(1, 1));
  std::printf("K = [%.15g %.15g]\n", ws.K(0, 0), ws.K(0, 1));
  // The residual recomputed here from X, beside the solver's own relative one.
  const Eigen::MatrixXd& X = ws.P;
  const Eigen::MatrixXd res =
      A.transpose() * X + X * A - X * B * R.inverse() * B.transpose() * X + Q;
  std::printf("residual: relative %.3g (solver), ||A'X + XA - XBR^-1B'X + Q||_F = %.3g\n",
              summary.relative_residual, res.norm());
  std::printf("closed-loop eigenvalues: %.6g%+.6gi, %.6g%+.6gi\n",
              summary.closed_loop_eigenvalues(0).real(), summary.closed_loop_eigenvalues(0).imag(),
              summary.closed_loop_eigenvalues(1).real(), summary.closed_loop_eigenvalues(1).imag());
  return 0;
}
