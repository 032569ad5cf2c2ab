// nfoc.care, nfoc.lqr, nfoc.ctrb with python-control's names, argument order and returns.
#include <memory>
#include <optional>
#include <string>

#include <fmt/format.h>
#include <pybind11/complex.h>
#include <pybind11/stl.h>

#include "common.hpp"
#include "nfoc/analysis/controllability.hpp"
#include "nfoc/riccati/care.hpp"
#include "nfoc/riccati/care_general.hpp"

namespace nfoc::python {
namespace {

CareOptions Options(const std::optional<std::string>& method) {
  CareOptions options;
  if (!method || *method == "schur") {
    options.method = CareMethod::kHamiltonianSchur;
  } else if (*method == "slicot") {
    options.method = CareMethod::kSlicotSb02od;
  } else {
    ThrowInput("method", fmt::format("'{}' is not one of 'schur', 'slicot'", *method));
  }
  return options;
}

struct CareResult {
  Eigen::MatrixXd X, G;
  Eigen::VectorXcd L;
};

// The shape and weight checks python-control makes, as nfoc.InputError naming the argument;
// a numerical failure (no stabilising solution, ...) raises nfoc.RiccatiError.
CareResult Care(py::handle A_in, py::handle B_in, py::handle Q_in, py::handle R_in, py::handle S_in,
                py::handle E_in, const std::optional<std::string>& method) {
  const Eigen::MatrixXd A = ToMatrix(A_in, "A");
  const Eigen::Index n = A.rows();
  if (A.cols() != n || n == 0)
    ThrowInput("A", fmt::format("must be square and non-empty, got {}", Shape(A.rows(), A.cols())));
  const Eigen::MatrixXd B = ToMatrix(B_in, "B");
  const Eigen::Index m = B.cols();
  if (B.rows() != n || m == 0)
    ThrowInput("B", fmt::format("must be {} x m with m >= 1 (A is {}), got {}", n, Shape(n, n),
                                Shape(B.rows(), m)));
  const Eigen::MatrixXd Q = ToMatrix(Q_in, "Q");
  if (Q.rows() != n || Q.cols() != n)
    ThrowInput("Q", fmt::format("must be {}, got {}", Shape(n, n), Shape(Q.rows(), Q.cols())));
  if ((Q - Q.transpose()).norm() > 1e-12 * std::max(1.0, Q.norm()))
    ThrowInput("Q", "is not symmetric");
  const Eigen::MatrixXd R = R_in.is_none() ? Eigen::MatrixXd::Identity(m, m) : ToMatrix(R_in, "R");
  if (R.rows() != m || R.cols() != m)
    ThrowInput("R", fmt::format("must be {}, got {}", Shape(m, m), Shape(R.rows(), R.cols())));
  RequireInvertibleR(R);  // the library's own check: symmetric, positive definite, invertible
  Eigen::MatrixXd S(0, 0), E(0, 0);
  if (!S_in.is_none()) {
    S = ToMatrix(S_in, "S");
    if (S.rows() != n || S.cols() != m)
      ThrowInput("S", fmt::format("must be {}, got {}", Shape(n, m), Shape(S.rows(), S.cols())));
  }
  if (!E_in.is_none()) {
    E = ToMatrix(E_in, "E");
    if (E.rows() != n || E.cols() != n)
      ThrowInput("E", fmt::format("must be {}, got {}", Shape(n, n), Shape(E.rows(), E.cols())));
  }
  const CareOptions options = Options(method);
  CareResult out;
  if (S.size() == 0 && E.size() == 0) {
    // The common case straight to SolveCare, on a workspace and summary kept per thread for the
    // last size solved, as a C++ caller would keep them (a fresh workspace is two dozen
    // allocations: small beside the solve, but free to avoid).
    thread_local std::unique_ptr<CareWorkspace> ws;
    thread_local CareSummary summary;
    if (!ws || ws->n() != n || ws->m() != m) ws = std::make_unique<CareWorkspace>(n, m);
    SolveCare(A, B, Q, R, options, *ws, summary);
    if (!summary.IsUsable()) ThrowRiccati(summary);
    out.X = ws->P;
    out.G = ws->K;
    out.L = summary.closed_loop_eigenvalues;
  } else {
    GeneralCareResult r = SolveGeneralCare(A, B, Q, R, S, E, options);
    if (!r.summary.IsUsable()) ThrowRiccati(r.summary);
    out.X = std::move(r.X);
    out.G = std::move(r.G);
    out.L = std::move(r.summary.closed_loop_eigenvalues);
  }
  return out;
}

}  // namespace

void BindCare(py::module_& m) {
  m.def(
      "care",
      [](py::handle A, py::handle B, py::handle Q, py::handle R, py::handle S, py::handle E,
         std::optional<std::string> method) {
        CareResult r = Care(A, B, Q, R, S, E, method);
        return py::make_tuple(py::cast(std::move(r.X)), py::cast(std::move(r.L)),
                              py::cast(std::move(r.G)));
      },
      py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R") = py::none(),
      py::arg("S") = py::none(), py::arg("E") = py::none(), py::kw_only(),
      py::arg("method") = py::none(),
      R"doc(X, L, G = care(A, B, Q, R=None, S=None, E=None, *, method=None)

Stabilising solution of E'XA + A'XE - (E'XB + S) R^-1 (B'XE + S') + Q = 0, as python-control's
care: X the solution, L the closed-loop eigenvalues (of (A - BG, E)), G = R^-1 (B'XE + S').
R defaults to the identity, S to zero, E to the identity. method: 'schur' (default, Laub's
Hamiltonian Schur method) or 'slicot' (SLICOT SB02OD).
Raises nfoc.InputError (a ValueError) naming the argument for bad shapes, non-finite entries,
a non-symmetric Q or an R that is not symmetric positive definite; nfoc.RiccatiError when no
stabilising solution is found.)doc");

  m.def(
      "lqr",
      [](py::handle A, py::handle B, py::handle Q, py::handle R, py::handle N,
         std::optional<std::string> method) {
        CareResult r = Care(A, B, Q, R, N, py::none(), method);
        return py::make_tuple(py::cast(std::move(r.G)), py::cast(std::move(r.X)),
                              py::cast(std::move(r.L)));
      },
      py::arg("A"), py::arg("B"), py::arg("Q"), py::arg("R") = py::none(),
      py::arg("N") = py::none(), py::kw_only(), py::arg("method") = py::none(),
      R"doc(K, S, E = lqr(A, B, Q, R=None, N=None, *, method=None)

Linear quadratic regulator u = -K x minimising the integral of x'Qx + u'Ru + 2x'Nu for
x' = Ax + Bu, as python-control's lqr: K the gain, S the Riccati solution, E the closed-loop
eigenvalues. Errors as care().)doc");

  m.def(
      "ctrb",
      [](py::handle A, py::handle B) {
        const Eigen::MatrixXd a = ToMatrix(A, "A"), b = ToMatrix(B, "B");
        return KalmanMatrix(a, b);
      },
      py::arg("A"), py::arg("B"),
      "Controllability (Kalman) matrix [B, AB, ..., A^(n-1) B], as python-control's ctrb.");
}

}  // namespace nfoc::python
