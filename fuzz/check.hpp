#pragma once
// What every fuzz target asserts about a CARE result besides "no crash": a status of kSuccess is
// a claim, and a claim with a non-finite or non-stabilising solution is a bug (a NaN reported as
// success), reported like a crash so libFuzzer saves the input.
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <Eigen/Core>

#include "nfoc/riccati/care.hpp"

namespace nfoc::fuzz {

[[noreturn]] inline void Fail(const char* what, const CareSummary& s) {
  std::fprintf(stderr, "contract violated: %s (%s)\n", what, s.BriefReport().c_str());
  std::abort();
}

/// The postconditions SolveCare documents for a usable summary, on P and K of size n x n, m x n.
inline void CheckUsable(const CareSummary& s, const Eigen::MatrixXd& P, const Eigen::MatrixXd& K,
                        double residual_tolerance) {
  if (!s.IsUsable()) {
    if (s.message.empty()) Fail("a failed solve without a message", s);
    return;
  }
  // NfocController's extended-precision fallback reports success with a message saying so.
  const bool fallback = s.message.find("fallback") != std::string::npos;
  if (!s.message.empty() && !fallback) Fail("success with a message", s);
  if (!P.allFinite() || !K.allFinite()) Fail("success with non-finite P or K", s);
  if (!(s.relative_residual >= 0.0 && s.relative_residual <= residual_tolerance))
    Fail("success with a residual outside [0, tolerance]", s);
  // The two SolveCare methods, and the extended-precision fallback, compute the closed-loop
  // eigenvalues; a warm controller update certifies the closed loop by a Lyapunov function
  // instead and leaves them NaN, so only those are held to them.
  const bool reference =
      s.method == CareMethod::kHamiltonianSchur || s.method == CareMethod::kSlicotSb02od;
  if (reference && !(s.spectral_abscissa < 0.0)) Fail("success without a Hurwitz closed loop", s);
  if (reference && !s.closed_loop_eigenvalues.allFinite())
    Fail("success with non-finite eigenvalues", s);
  // Both backends symmetrise P explicitly: exactly symmetric up to the rounding of the average.
  if (!((P - P.transpose()).norm() <= 1e-12 * P.norm())) Fail("success with asymmetric P", s);
}

}  // namespace nfoc::fuzz
