#include "nfoc/riccati/care_general.hpp"

#include <cmath>

#include <fmt/format.h>
#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "care_internal.hpp"
#include "nfoc/error.hpp"

namespace nfoc {

GeneralCareResult SolveGeneralCare(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                   const Eigen::Ref<const Eigen::MatrixXd>& B,
                                   const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                   const Eigen::Ref<const Eigen::MatrixXd>& R,
                                   const Eigen::Ref<const Eigen::MatrixXd>& S,
                                   const Eigen::Ref<const Eigen::MatrixXd>& E,
                                   const CareOptions& options) {
  const Eigen::Index n = A.rows(), m = B.cols();
  internal::RequireSize("A", A, n, n);
  internal::RequireSize("B", B, n, m);
  internal::RequireSize("Q", Q, n, n);
  internal::RequireSize("R", R, m, m);
  const bool has_S = S.size() != 0, has_E = E.size() != 0;
  if (has_S) internal::RequireSize("S", S, n, m);
  if (has_E) internal::RequireSize("E", E, n, n);

  GeneralCareResult result;
  CareSummary& summary = result.summary;
  if ((has_S && !S.allFinite()) || (has_E && !E.allFinite())) {
    summary.status = CareStatus::kNonFiniteInput;
    summary.message = has_S && !S.allFinite() ? "S contains NaN or Inf" : "E contains NaN or Inf";
    return result;
  }
  // Q's symmetry is a property of the caller's Q: test it before S R^-1 S' is subtracted.
  if (A.allFinite() && Q.allFinite() && !internal::IsSymmetric(Q)) {
    summary.status = CareStatus::kQNotSymmetric;
    summary.message = "Q is not symmetric";
    return result;
  }

  Eigen::MatrixXd Ar = A, Br = B, Qr = Q, RinvSt;  // RinvSt = R^-1 S'
  if (has_S) {
    Eigen::LLT<Eigen::MatrixXd> llt(R);
    // An R that cannot be inverted is left to SolveCare, whose one check of R refuses it.
    if (llt.info() == Eigen::Success && R.allFinite() && B.allFinite()) {
      RinvSt = llt.solve(S.transpose());
      Ar.noalias() -= B * RinvSt;
      const Eigen::MatrixXd SRS = S * RinvSt;
      Qr -= 0.5 * (SRS + SRS.transpose());  // symmetric by construction, exactly
    }
  }
  Eigen::PartialPivLU<Eigen::MatrixXd> lu;
  if (has_E) {
    lu.compute(E);
    const double rcond = lu.rcond();
    if (!(rcond >= 1e-14))
      throw InputError("E", fmt::format("is singular to working precision (reciprocal condition "
                                        "number {:.1e}); only an invertible E is supported",
                                        rcond));
    Ar = lu.solve(Ar);
    Br = lu.solve(B);
  }

  CareWorkspace ws(n, m);
  SolveCare(Ar, Br, Qr, R, options, ws, summary);
  if (!summary.IsUsable()) return result;

  result.G = ws.K;
  if (RinvSt.size() != 0) result.G += RinvSt;
  if (has_E) {
    // X = E^-T P E^-1, through E^-1 (formed once: n is small, and E was checked well
    // conditioned above).
    const Eigen::MatrixXd Einv = lu.inverse();
    result.X = Einv.transpose() * ws.P * Einv;
    result.X = 0.5 * (result.X + result.X.transpose());
  } else {
    result.X = ws.P;
  }

  // The residual of the equation the caller posed, not of the reduced one.
  const Eigen::MatrixXd XE = has_E ? Eigen::MatrixXd(result.X * E) : result.X;  // X E
  const Eigen::MatrixXd EXA = XE.transpose() * A;                               // E'XA
  Eigen::MatrixXd EXBS = XE.transpose() * B;                                    // E'XB + S
  if (has_S) EXBS += S;
  const Eigen::MatrixXd cross = EXBS * result.G;
  const Eigen::MatrixXd residual = EXA + EXA.transpose() - cross + Q;
  const double scale = 2.0 * EXA.norm() + cross.norm() + Q.norm();
  summary.relative_residual = scale > 0.0 ? residual.norm() / scale : residual.norm();
  if (!std::isfinite(summary.relative_residual) ||
      summary.relative_residual > options.residual_tolerance) {
    summary.status = CareStatus::kInaccurate;
    summary.message =
        fmt::format("relative residual {:.3e} of the general CARE exceeds the tolerance {:.1e}",
                    summary.relative_residual, options.residual_tolerance);
  }
  return result;
}

}  // namespace nfoc
