// libFuzzer target: the CARE solver on arbitrary matrices decoded from the input bytes.
// Contract (include/nfoc/riccati/care.hpp): SolveCare returns a status for every input of
// consistent size (NaN, Inf, huge and tiny entries, zero B, unstabilisable pairs) except a
// finite R it cannot invert (indefinite, not symmetric, singular to working precision), which it
// refuses with InputError("R") exactly when RequireInvertibleR does; a kSuccess is a finite,
// symmetric, stabilising P within the residual tolerance; a workspace reused after another problem
// gives the same answer as a fresh one. The same for NfocController's warm-started updates and for
// MultiprecisionCareSolver, where cheap.
//
// Input layout: n (0..8), m (0..3), a shape byte, an options byte, then the entries of A, B, Q
// (or its factor C), R (or its factor D), each as a kind byte and its payload (see Entry()).
// Running out of bytes gives zeros, so every input decodes.
#include <fuzzer/FuzzedDataProvider.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <limits>

#include "check.hpp"
#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/error.hpp"
#include "nfoc/model/plant.hpp"
#include "nfoc/riccati/care.hpp"
#include "nfoc/riccati/care_multiprecision.hpp"

namespace {

using Eigen::MatrixXd;

// One entry: the kinds a fuzzer would take long to reach from raw bits alone.
double Entry(FuzzedDataProvider& fdp) {
  switch (fdp.ConsumeIntegral<uint8_t>() % 8) {
    case 0:
      return 0.0;
    case 1:
      return fdp.ConsumeIntegralInRange<int>(-8, 8);
    case 2:
      return fdp.ConsumeFloatingPointInRange<double>(-10.0, 10.0);
    case 3:  // a power of two anywhere in double's range, subnormals included
      return (fdp.ConsumeBool() ? -1.0 : 1.0) *
             std::ldexp(1.0, fdp.ConsumeIntegralInRange(-1074, 1023));
    case 4: {  // raw bits: NaN payloads, infinities, subnormals
      const uint64_t bits = fdp.ConsumeIntegral<uint64_t>();
      double v;
      std::memcpy(&v, &bits, sizeof v);
      return v;
    }
    case 5:
      return std::numeric_limits<double>::quiet_NaN();
    case 6:
      return fdp.ConsumeBool() ? std::numeric_limits<double>::infinity()
                               : -std::numeric_limits<double>::infinity();
    default:  // a decimal order of magnitude, huge or tiny
      return fdp.ConsumeFloatingPointInRange<double>(-1.0, 1.0) *
             std::pow(10.0, fdp.ConsumeIntegralInRange(-300, 300));
  }
}

MatrixXd Matrix(FuzzedDataProvider& fdp, Eigen::Index rows, Eigen::Index cols) {
  MatrixXd M(rows, cols);
  for (Eigen::Index j = 0; j < cols; ++j)
    for (Eigen::Index i = 0; i < rows; ++i) M(i, j) = Entry(fdp);
  return M;
}

// mode 0: as decoded; 1: symmetric part; 2: F'F (PSD, singular when F is); 3: diagonal |F_ii|.
MatrixXd Weight(FuzzedDataProvider& fdp, Eigen::Index k, int mode) {
  const MatrixXd F = Matrix(fdp, k, k);
  switch (mode) {
    case 0:
      return F;
    case 1:
      return 0.5 * (F + F.transpose());
    case 2:
      return F.transpose() * F;
    default:
      return MatrixXd(F.diagonal().cwiseAbs().asDiagonal());
  }
}

// A(x) = A + x1 E, B(x) = B: nearby frozen problems along a path, for the warm start.
class FuzzPlant final : public nfoc::SdcPlant {
 public:
  FuzzPlant(MatrixXd A, MatrixXd B, MatrixXd E) : A_(std::move(A)), B_(std::move(B)), E_(E) {}
  Eigen::Index state_dim() const override { return A_.rows(); }
  Eigen::Index input_dim() const override { return B_.cols(); }
  void Factorise(const nfoc::ConstVecRef& x, nfoc::MatRef A, nfoc::MatRef B) const override {
    A = A_ + x(0) * E_;
    B = B_;
  }
  void Dynamics(const nfoc::ConstVecRef& x, const nfoc::ConstVecRef& u,
                nfoc::VecRef xdot) const override {
    xdot = A_ * x + B_ * u;
  }

 private:
  MatrixXd A_, B_, E_;
};

bool SameBits(const MatrixXd& X, const MatrixXd& Y) {
  return X.rows() == Y.rows() && X.cols() == Y.cols() &&
         std::memcmp(X.data(), Y.data(), sizeof(double) * static_cast<size_t>(X.size())) == 0;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider fdp(data, size);
  const Eigen::Index n = fdp.ConsumeIntegralInRange<int>(0, 8);
  const Eigen::Index m = fdp.ConsumeIntegralInRange<int>(0, 3);
  const uint8_t shape = fdp.ConsumeIntegral<uint8_t>();
  const uint8_t opts = fdp.ConsumeIntegral<uint8_t>();

  MatrixXd A = Matrix(fdp, n, n);
  MatrixXd B = (shape & 0x10) ? MatrixXd::Zero(n, m) : Matrix(fdp, n, m);
  const MatrixXd Q = Weight(fdp, n, shape & 3);
  const MatrixXd R = Weight(fdp, m, (shape >> 2) & 3);
  if ((shape & 0x20) && n >= 2 && m >= 1) {
    // The last k states uncontrollable: block upper-triangular A, no input into them. Stable or
    // not as A22's eigenvalues fall.
    const Eigen::Index k = 1 + (shape >> 6) % (n - 1);
    A.bottomLeftCorner(k, n - k).setZero();
    B.bottomRows(k).setZero();
  }

  nfoc::CareOptions options;
  options.method =
      (opts & 1) ? nfoc::CareMethod::kSlicotSb02od : nfoc::CareMethod::kHamiltonianSchur;
  options.balance = !(opts & 2);
  options.verify_closed_loop = (opts & 4) != 0;
  options.refinement_steps = (opts >> 3) & 3;

  nfoc::CareWorkspace ws(n, m);
  if (n == 0 || m == 0) {
    // An empty problem is a programming error: InputError, the one exception SolveCare throws.
    try {
      nfoc::SolveCare(A, B, Q, R, options, ws);
    } catch (const nfoc::InputError&) {
      return 0;
    }
    nfoc::fuzz::Fail("an empty problem was accepted", nfoc::CareSummary{});
  }
  nfoc::CareSummary s;
  try {
    s = nfoc::SolveCare(A, B, Q, R, options, ws);
  } catch (const nfoc::InputError& e) {
    // The one check of R: SolveCare refuses what RequireInvertibleR refuses, whatever A, B, Q.
    if (e.field() != "R") throw;
    try {
      nfoc::RequireInvertibleR(R);
    } catch (const nfoc::InputError&) {
      return 0;
    }
    nfoc::fuzz::Fail("SolveCare refused an R that RequireInvertibleR accepts", nfoc::CareSummary{});
  }
  if (R.allFinite()) {
    // And the other way round: an R the check refuses never reaches a status.
    bool refused = false;
    try {
      nfoc::RequireInvertibleR(R);
    } catch (const nfoc::InputError&) {
      refused = true;
    }
    if (refused) nfoc::fuzz::Fail("SolveCare solved with an R that RequireInvertibleR refuses", s);
  }
  if (std::getenv("NFOC_FUZZ_PRINT")) {  // for triage: what an input decodes to
    const Eigen::IOFormat fmt(Eigen::FullPrecision, 0, ", ", "; ", "", "", "[", "]");
    std::fprintf(stderr, "n=%d m=%d shape=%#x opts=%#x\n", static_cast<int>(n), static_cast<int>(m),
                 shape, opts);
    std::cerr << "A=" << A.format(fmt) << "\nB=" << B.format(fmt) << "\nQ=" << Q.format(fmt)
              << "\nR=" << R.format(fmt) << "\n"
              << s.BriefReport() << "\nP=" << ws.P.format(fmt) << "\nK=" << ws.K.format(fmt)
              << "\n";
  }
  nfoc::fuzz::CheckUsable(s, ws.P, ws.K, options.residual_tolerance);

  if (opts & 0x20) {
    // Workspace and summary reused after a different problem (Q doubled): scratch left over from
    // it must not change the answer.
    const MatrixXd P = ws.P;
    nfoc::CareSummary reused;
    nfoc::SolveCare(A, B, 2.0 * Q, R, options, ws, reused);
    nfoc::SolveCare(A, B, Q, R, options, ws, reused);
    if (reused.status != s.status) nfoc::fuzz::Fail("reused workspace changed the status", reused);
    if (s.IsUsable() && !SameBits(ws.P, P)) nfoc::fuzz::Fail("reused workspace changed P", reused);
  }

  if ((opts & 0x40) && n >= 1 && m >= 1) {
    // The controller path: the warm start tries Newton-Kleinman from the previous P first.
    const MatrixXd E = Matrix(fdp, n, n);
    const double step = Entry(fdp);
    FuzzPlant plant(A, B, E);
    nfoc::NfocController c(plant, Q, R, options);
    c.set_warm_start(nfoc::WarmStartOptions{.enabled = true});
    // Multiprecision only on request, and capped low: raising the precision on a hopeless
    // problem would cost the fuzzer seconds an input.
    nfoc::PrecisionOptions precision;
    precision.mode = (opts & 0x80) ? nfoc::PrecisionMode::kAuto : nfoc::PrecisionMode::kDouble;
    precision.max_bits = 256;
    c.set_precision(precision);
    Eigen::VectorXd x = Eigen::VectorXd::Zero(n);
    for (int k = 0; k < 4; ++k) {
      x(0) = k * step;
      const nfoc::CareSummary& cs = c.UpdateGain(x);
      if (std::getenv("NFOC_FUZZ_PRINT")) {
        const Eigen::IOFormat fmt(Eigen::FullPrecision, 0, ", ", "; ", "", "", "[", "]");
        std::cerr << "update " << k << ": A=" << c.frozen_A().format(fmt) << "\n"
                  << cs.BriefReport() << "\nP=" << c.riccati_solution().format(fmt) << "\n";
      }
      nfoc::fuzz::CheckUsable(cs, c.riccati_solution(), c.gain(), options.residual_tolerance);
    }
  } else if ((opts & 0x80) && n >= 1 && n <= 4 && m >= 1) {
    // Multiprecision: software arithmetic, so only small problems.
    nfoc::MultiprecisionCareSolver mp(n, m);
    nfoc::MultiprecisionCareOptions mo;
    mo.bits = (shape & 0x40) ? 192 : 96;
    const nfoc::MultiprecisionCareSummary& ms = mp.Solve(A, B, Q, R, mo);
    if (ms.IsUsable() && (mp.P().rows() != n || !(ms.relative_residual >= 0.0) ||
                          ms.relative_residual > mo.residual_tolerance))
      nfoc::fuzz::Fail("multiprecision solve certified with a bad P or residual", s);
  }
  return 0;
}
