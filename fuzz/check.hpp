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

/// The postconditions SolveCare documents for a usable summary, on P and K of size n x n, m x n,
/// or on K alone when the caller holds no P (`P == nullptr`: a controller design). A gain can be
/// finite while P is not (R^-1 B' P scales it down), so without P only "inside double's range
/// implies finite" can be checked, not its converse.
inline void CheckUsableParts(const CareSummary& s, const Eigen::MatrixXd* P,
                             const Eigen::MatrixXd& K, double residual_tolerance) {
  if (!s.IsUsable()) {
    if (s.message.empty()) Fail("a failed solve without a message", s);
    return;
  }
  if (!s.message.empty()) Fail("success with a message", s);
  // Entries beyond double's range are +-inf in the double views, and only a multiprecision
  // solution that says so may have them; a NaN is never a solution.
  if ((P && P->hasNaN()) || K.hasNaN()) Fail("success with NaN in P or K", s);
  const bool finite = (!P || P->allFinite()) && K.allFinite();
  if (s.within_double_range && !finite) Fail("non-finite P or K inside double's range", s);
  if (P && finite && !s.within_double_range) Fail("within_double_range disagrees with P and K", s);
  if (!finite && s.origin != CareOrigin::kMultiprecision)
    Fail("success with non-finite P or K outside the multiprecision path", s);
  if (!(s.relative_residual >= 0.0 && s.relative_residual <= residual_tolerance))
    Fail("success with a residual outside [0, tolerance]", s);
  // The two SolveCare methods compute the closed-loop eigenvalues; a warm or multiprecision
  // controller update certifies the closed loop by a Lyapunov function instead and leaves them
  // NaN, so only those are held to them.
  const bool reference =
      s.origin == CareOrigin::kHamiltonianSchur || s.origin == CareOrigin::kSlicotSb02od;
  if (reference && !(s.spectral_abscissa < 0.0)) Fail("success without a Hurwitz closed loop", s);
  if (reference && !s.closed_loop_eigenvalues.allFinite())
    Fail("success with non-finite eigenvalues", s);
  if (!P) return;
  // Both backends symmetrise P explicitly: exactly symmetric up to the rounding of the average.
  if (finite && !((*P - P->transpose()).norm() <= 1e-12 * P->norm()))
    Fail("success with asymmetric P", s);
  if (!finite && *P != P->transpose()) Fail("success with asymmetric P", s);
}

inline void CheckUsable(const CareSummary& s, const Eigen::MatrixXd& P, const Eigen::MatrixXd& K,
                        double residual_tolerance) {
  CheckUsableParts(s, &P, K, residual_tolerance);
}

/// A controller design's summary and gain, without its P.
inline void CheckUsableGain(const CareSummary& s, const Eigen::MatrixXd& K,
                            double residual_tolerance) {
  CheckUsableParts(s, nullptr, K, residual_tolerance);
}

}  // namespace nfoc::fuzz
