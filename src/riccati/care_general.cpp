#include "nfoc/riccati/care_general.hpp"

#include <cmath>
#include <utility>

#include <fmt/format.h>
#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "care_internal.hpp"
#include "nfoc/error.hpp"

namespace nfoc {

namespace {

using LongMat = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;

struct GeneralResidual {
  Eigen::MatrixXd residual;  // E'XA + A'XE - (E'XB + S) G + Q, rounded once to double
  Eigen::MatrixXd G;         // R^-1 (B'XE + S'), rounded once
  double relative = 0.0;     // ||residual|| / (2 ||E'XA|| + ||(E'XB + S) G|| + ||Q||)
};

// In long double (64-bit significand on x86, 11 bits more than double): the products' rounding
// stays below the residual of a refined X, so the number reported is the X's, not the
// arithmetic's. S or E empty: zero or the identity.
GeneralResidual GeneralCareResidual(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                    const Eigen::Ref<const Eigen::MatrixXd>& B,
                                    const Eigen::Ref<const Eigen::MatrixXd>& Q,
                                    const Eigen::Ref<const Eigen::MatrixXd>& R,
                                    const Eigen::Ref<const Eigen::MatrixXd>& S,
                                    const Eigen::Ref<const Eigen::MatrixXd>& E,
                                    const Eigen::MatrixXd& X) {
  const LongMat Al = A.cast<long double>(), Bl = B.cast<long double>(), Xl = X.cast<long double>(),
                Ql = Q.cast<long double>();
  const LongMat XE = E.size() != 0 ? LongMat(Xl * E.cast<long double>()) : Xl;
  const LongMat EXA = XE.transpose() * Al;
  LongMat EXBS = XE.transpose() * Bl;
  if (S.size() != 0) EXBS += S.cast<long double>();
  const LongMat G = R.cast<long double>().llt().solve(EXBS.transpose());
  const LongMat cross = EXBS * G;
  const LongMat res = EXA + EXA.transpose() - cross + Ql;
  const long double scale = 2.0L * EXA.norm() + cross.norm() + Ql.norm();
  GeneralResidual out;
  out.residual = res.cast<double>();
  out.G = G.cast<double>();
  out.relative = static_cast<double>(scale > 0.0L ? res.norm() / scale : res.norm());
  return out;
}

}  // namespace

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

  if (!has_S && !has_E) {  // the caller's problem is SolveCare's: its P, K and residual
    result.X = ws.P;
    result.G = ws.K;
    return result;
  }
  // X = E^-T P E^-1, through E^-1 (formed once: n is small, and E was checked well conditioned
  // above).
  const Eigen::MatrixXd Einv = has_E ? Eigen::MatrixXd(lu.inverse()) : Eigen::MatrixXd();
  auto to_general = [&](const Eigen::MatrixXd& P) -> Eigen::MatrixXd {
    Eigen::MatrixXd X = has_E ? Eigen::MatrixXd(Einv.transpose() * P * Einv) : P;
    return 0.5 * (X + X.transpose());
  };
  result.X = to_general(ws.P);

  // The reduced problem's rounding (kappa(E) eps in A_r, S R^-1 S' against Q) is not the
  // caller's: refine X on the caller's own equation, Newton steps whose residual is summed in
  // long double from A, B, Q, R, S, E, and report that residual.
  GeneralResidual res = GeneralCareResidual(A, B, Q, R, S, E, result.X);
  const int max_steps = options.max_adaptive_refinement_steps;  // 0: the residual only
  for (int step = 0; step < max_steps && res.relative > options.adaptive_refinement_threshold;
       ++step) {
    // The linearisation at X in direction D is E'D Ac + Ac'D E, Ac = A - BG; with
    // Delta = E'DE it is F'Delta + Delta F, F = E^-1 Ac: a standard Lyapunov equation, solved by
    // NewtonKleinmanStep with F as its "A" and K = 0 (its B then unused).
    Eigen::MatrixXd F = A - B * res.G;
    if (has_E) F = lu.solve(F);
    ws.K.setZero();
    ws.P.setZero();  // the step adds Delta to P: ws.P is Delta after it
    ws.nn3 = res.residual;
    if (!internal::NewtonKleinmanStep(F, Br, ws)) break;
    const Eigen::MatrixXd trial = result.X + to_general(ws.P);
    GeneralResidual next = GeneralCareResidual(A, B, Q, R, S, E, trial);
    if (!(next.relative < res.relative)) break;  // at the rounding floor: keep the better X
    result.X = trial;
    res = std::move(next);
    ++summary.refinement_steps_done;
  }
  result.G = res.G;
  summary.relative_residual = res.relative;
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
