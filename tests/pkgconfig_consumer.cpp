// Built by tests/install_consumer.sh with nothing but `pkg-config --cflags --libs nfoc`: prints
// the installed headers' version, then solves a CARE with SLICOT's SB02OD, so the link needs
// libnfoc and the numeric libraries behind it (LAPACK, BLAS, SLICOT, Fortran runtime).
#include <cstdio>

#include <Eigen/Core>
#include <nfoc/riccati/care.hpp>
#include <nfoc/version.hpp>

int main() {
  std::printf("version %s\n", nfoc::kVersion);
  const Eigen::MatrixXd A = (Eigen::MatrixXd(2, 2) << 0, 1, 0, 0).finished();  // double integrator
  const Eigen::MatrixXd B = (Eigen::MatrixXd(2, 1) << 0, 1).finished();
  const Eigen::MatrixXd Q = Eigen::MatrixXd::Identity(2, 2), R = Eigen::MatrixXd::Identity(1, 1);
  nfoc::CareOptions options;
  options.method = nfoc::CareMethod::kSlicotSb02od;
  nfoc::CareWorkspace ws(2, 1);
  const nfoc::CareSummary s = nfoc::SolveCare(A, B, Q, R, options, ws);
  // Closed form: X = [sqrt 3, 1; 1, sqrt 3].
  std::printf("status %s, X(0,0) %.17g, X(0,1) %.17g\n", nfoc::ToString(s.status), ws.P(0, 0),
              ws.P(0, 1));
  return s.IsUsable() ? 0 : 1;
}
