// The whole CAREX collection (Abels and Benner, SLICOT Working Note 1999-14; Benner, Laub and
// Mehrmann 1995) as SLICOT's BB01AD generates it: every example, and a few values of each
// parameter of the parameter-dependent and scalable ones, solved by our Hamiltonian-Schur
// SolveCare and by SLICOT's SB02OD in the same run.
//
// Forward errors are measured against BB01AD's exact X where it has one, else against a reference
// computed here: Newton's method in long double (64-bit significand) from the better of the two
// double solutions, with each Lyapunov equation solved through a complex Schur form in long
// double. Its error is that of a backward-stable solve with 11 more bits, about 2^-11 of the
// double solvers' own on the same problem, so it resolves their errors.
//
// The claim: on every problem where SB02OD forms a solution, ours is a solution too, and its
// forward error is at most kVsSlicot = 10 times SB02OD's (or below the floor kErrorFloor). Both
// methods are backward stable, so both errors obey eps * cond(CARE) bounds with O(n) constants
// of their own; a factor 10 covers the constants, and a method that loses digits to scaling or
// to a badly separated spectrum is off by orders of magnitude, not by a factor. Where no
// stabilising solution exists (2.5 at eps = 0), both must refuse with a status.

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "nfoc/riccati/care.hpp"

extern "C" {
// SLICOT BB01AD (CAREX generator). LOGICAL is a 4-byte int in gfortran; the two trailing
// arguments are the hidden lengths of DEF and CHPAR.
void bb01ad_(const char* def, int* nr, double* dpar, int* ipar, int* bpar, char* chpar, int* vec,
             int* n, int* m, int* p, double* a, const int* lda, double* b, const int* ldb,
             double* c, const int* ldc, double* g, const int* ldg, double* q, const int* ldq,
             double* x, const int* ldx, double* dwork, const int* ldwork, int* info,
             std::size_t def_len, std::size_t chpar_len);
}

namespace nfoc {
namespace {

using Eigen::MatrixXd;
using MatrixLd = Eigen::Matrix<long double, Eigen::Dynamic, Eigen::Dynamic>;
using MatrixCld = Eigen::Matrix<std::complex<long double>, Eigen::Dynamic, Eigen::Dynamic>;

struct Carex {
  std::string name;
  MatrixXd A, B, Q, R;
  MatrixXd X;            // BB01AD's exact solution, when it has one (else empty)
  bool on_axis = false;  // no stabilising solution: Hamiltonian eigenvalues on the axis
};

// Leading dimension for every array: the largest example in the suite is n = 64, and 4.4 at its
// only size (Debian's SLICOT 5.0 refuses a user data file for it: INFO = 1) is n = 421.
constexpr int kLd = 421;

// One example from BB01AD: group.number with, when a size or parameters are given, DEF = 'N' and
// the defaults (from a first call with DEF = 'D') overridden by them. B and R come
// unfactored (BPAR(1) false), Q as a full matrix.
struct Request {
  int group = 1, number = 1;
  int size = 0;                   // IPAR(1) when nonzero (DEF = 'N')
  std::vector<double> dpar = {};  // DPAR(1..) when non-empty (DEF = 'N')
  std::string label = {};
};

Carex Generate(const Request& req) {
  // BB01AD opens its data files by relative name.
  const std::filesystem::path cwd = std::filesystem::current_path();
  std::filesystem::current_path(std::filesystem::path(NFOC_SOURCE_DIR) / "tests/data/carex");
  int nr[2] = {req.group, req.number};
  double dpar[7] = {};
  int ipar[4] = {};
  int bpar[6] = {0, 1, 1, 1, 1, 1};
  int vec[9] = {};
  char chpar[255];
  int n = 0, m = 0, p = 0, info = 0;
  std::vector<double> a(kLd * kLd), b(kLd * kLd), c(kLd * kLd), g(kLd * kLd), q(kLd * kLd),
      x(kLd * kLd), dwork(kLd * kLd);
  const int ld = kLd, ldwork = kLd * kLd;
  auto call = [&](char def) {
    std::fill(chpar, chpar + sizeof chpar, ' ');
    bb01ad_(&def, nr, dpar, ipar, bpar, chpar, vec, &n, &m, &p, a.data(), &ld, b.data(), &ld,
            c.data(), &ld, g.data(), &ld, q.data(), &ld, x.data(), &ld, dwork.data(), &ldwork,
            &info, 1, sizeof chpar);
  };
  // Debian's SLICOT 5.0 checks LDWORK against the output N before setting it: n = 0 passes.
  const bool custom = req.size != 0 || !req.dpar.empty();
  if (custom) call('D');  // the defaults, to override some of them
  if (custom) {
    for (std::size_t i = 0; i < req.dpar.size(); ++i) dpar[i] = req.dpar[i];
    if (req.size != 0) ipar[0] = req.size;
  }
  if (req.group == 2 && req.number == 9) ipar[0] = req.size == 0 ? 1 : req.size;
  call(custom ? 'N' : 'D');
  std::filesystem::current_path(cwd);
  if (info != 0) throw std::runtime_error("BB01AD info " + std::to_string(info));

  Carex e;
  e.name = std::to_string(req.group) + "." + std::to_string(req.number) +
           (req.label.empty() ? "" : " " + req.label);
  auto view = [&](const std::vector<double>& v, int rows, int cols) {
    return MatrixXd(Eigen::Map<const MatrixXd, 0, Eigen::OuterStride<>>(v.data(), rows, cols,
                                                                        Eigen::OuterStride<>(kLd)));
  };
  e.A = view(a, n, n);
  e.B = view(b, n, m);
  e.R = view(g, m, m);
  e.Q = view(q, n, n);
  if (vec[8]) e.X = view(x, n, n);
  e.on_axis = req.group == 2 && req.number == 5 && dpar[0] == 0.0;
  return e;
}

// --- The long-double reference -----------------------------------------------------------------

// X with Ac'X + X Ac = C: Ac = U T U* (complex Schur), T*Y + Y T = U* C U by substitution.
MatrixLd Lyapunov(const MatrixLd& Ac, const MatrixLd& C) {
  const Eigen::Index n = Ac.rows();
  Eigen::ComplexSchur<MatrixLd> schur(Ac);
  const MatrixCld& U = schur.matrixU();
  const MatrixCld& T = schur.matrixT();
  MatrixCld Y = U.adjoint() * C.cast<std::complex<long double>>() * U;
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < n; ++i) {
      std::complex<long double> s = Y(i, j);
      for (Eigen::Index k = 0; k < i; ++k) s -= std::conj(T(k, i)) * Y(k, j);
      for (Eigen::Index k = 0; k < j; ++k) s -= Y(i, k) * T(k, j);
      Y(i, j) = s / (std::conj(T(i, i)) + T(j, j));
    }
  return (U * Y * U.adjoint()).real();
}

struct LdResidual {
  MatrixLd res, K;
  long double relative;
};

LdResidual Residual(const Carex& e, const MatrixLd& P) {
  const MatrixLd A = e.A.cast<long double>(), B = e.B.cast<long double>(),
                 Q = e.Q.cast<long double>(), R = e.R.cast<long double>();
  LdResidual r;
  const MatrixLd BtP = B.transpose() * P;
  // One step of iterative refinement: R is nearly singular in 2.2 (cond 4e8 at eps = 1e-8).
  const Eigen::LLT<MatrixLd> llt(R);
  r.K = llt.solve(BtP);
  r.K += llt.solve(BtP - R * r.K);
  const MatrixLd AtP = A.transpose() * P, PGP = BtP.transpose() * r.K;
  r.res = AtP + AtP.transpose() - PGP + Q;
  r.relative = r.res.norm() / (2 * AtP.norm() + PGP.norm() + Q.norm());
  return r;
}

// Newton's method from @p start, in long double, until its corrections stop shrinking (at most
// 12 steps). accuracy: the smallest correction relative to ||P||, which bounds the reference's
// error at the stagnation level (where eps_ld * cond takes over); P empty when Newton diverged or
// A - BK is not Hurwitz.
struct Ref {
  MatrixLd P;
  double accuracy = 1.0;
};

Ref Reference(const Carex& e, const MatrixXd& start) {
  Ref out;
  MatrixLd P = start.cast<long double>();
  const MatrixLd A = e.A.cast<long double>(), B = e.B.cast<long double>();
  MatrixLd best;
  long double best_step = INFINITY;
  for (int step = 0; step < 12; ++step) {
    const LdResidual r = Residual(e, P);
    const MatrixLd E = Lyapunov(A - B * r.K, -r.res);
    if (!E.allFinite()) break;
    const MatrixLd next = P + 0.5L * (E + E.transpose());
    const long double size = E.norm() / next.norm();
    if (!(size < best_step)) break;
    best_step = size;
    P = best = next;
    if (size < 1e-19L) break;
  }
  if (best.size() == 0) return out;
  Eigen::EigenSolver<MatrixXd> es((A - B * Residual(e, best).K).cast<double>(), false);
  if (!(es.eigenvalues().real().maxCoeff() < 0.0)) return out;
  out.P = best;
  out.accuracy = static_cast<double>(best_step);
  return out;
}

// --- The comparison ----------------------------------------------------------------------------

struct Outcome {
  CareSummary summary;
  MatrixXd P;
  bool formed() const {
    return summary.status == CareStatus::kSuccess || summary.status == CareStatus::kInaccurate;
  }
};

Outcome Solve(const Carex& e, CareMethod method,
              double imaginary_axis_tolerance = CareOptions{}.imaginary_axis_tolerance) {
  CareOptions options;
  options.method = method;
  options.imaginary_axis_tolerance = imaginary_axis_tolerance;
  // SB02OD's answer as it comes: no Newton steps of ours on it.
  if (method == CareMethod::kSlicotSb02od) options.max_adaptive_refinement_steps = 0;
  CareWorkspace ws(e.A.rows(), e.B.cols());
  Outcome o;
  o.summary = SolveCare(e.A, e.B, e.Q, e.R, options, ws);
  o.P = ws.P;
  return o;
}

std::string Short(double x) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "%.0e", x);
  return buf;
}

constexpr double kVsSlicot = 10.0;
// Errors below this (450 eps, relative, Frobenius) are rounding in the data's own formation and
// in the last digit of a norm: their ratio says nothing about the method.
constexpr double kErrorFloor = 1e-13;

std::vector<Request> Collection() {
  std::vector<Request> r;
  for (int k = 1; k <= 6; ++k) r.push_back({1, k});
  const std::vector<std::vector<double>> eps = {{1, 1e-3, 1e-6}, {1, 1e-4, 1e-8},    {1, 1e3, 1e7},
                                                {1, 1e-3, 1e-7}, {1, 1e-3, 1e-6, 0}, {1, 1e3, 1e7},
                                                {1, 1e-3, 1e-6}, {1, 1e-3, 1e-6}};
  for (int k = 1; k <= 8; ++k)
    for (double v : eps[k - 1]) {
      char label[32];
      std::snprintf(label, sizeof label, "eps=%g", v);
      r.push_back({2, k, 0, {v}, label});
    }
  r.push_back({2, 9, 1, {}, "lqr"});
  r.push_back({2, 9, 2, {}, "kalman"});
  r.push_back({3, 1, 5, {}, "l=5"});
  r.push_back({3, 1, 20, {}, "l=20"});
  r.push_back({3, 2, 8, {}, "n=8"});
  r.push_back({3, 2, 64, {}, "n=64"});
  r.push_back({4, 1, 5, {}, "n=5"});
  r.push_back({4, 1, 21, {}, "n=21"});
  r.push_back({4, 1, 21, {1e2, 1e-2}, "n=21 q=100 r=0.01"});
  r.push_back({4, 2, 10, {}, "n=10"});
  r.push_back({4, 2, 50, {}, "n=50"});
  r.push_back({4, 3, 5, {}, "l=5"});
  r.push_back({4, 3, 30, {}, "l=30"});
  return r;
}

void PrintHeader() {
  std::printf("[ measured ] %-22s %4s %-18s %-18s %9s %9s %s\n", "example", "n", "ours", "sb02od",
              "err ours", "err sb02", "reference");
}

// Solves @p e both ways, prints its row of the table and checks the claim.
void Compare(const Carex& e) {
  Outcome ours = Solve(e, CareMethod::kHamiltonianSchur);
  Outcome slicot = Solve(e, CareMethod::kSlicotSb02od);
  // Refused by default as too near the axis to certify (2.8 at eps = 1e-6: |Re| = 5e-13, below
  // imaginary_axis_tolerance * ||H||, by both). Asked for answers anyway, ours must be as good as
  // SB02OD's.
  const bool near_axis = ours.summary.status == CareStatus::kImaginaryAxisEigenvalues && !e.on_axis;
  if (near_axis) {
    EXPECT_NE(slicot.summary.status, CareStatus::kSuccess) << e.name;
    ours = Solve(e, CareMethod::kHamiltonianSchur, 0.0);
    slicot = Solve(e, CareMethod::kSlicotSb02od, 0.0);
  }
  Ref ref;
  if (e.X.size() != 0) {
    ref.P = e.X.cast<long double>();
    ref.accuracy = 0.0;
  } else if (ours.formed() || slicot.formed()) {
    const bool ours_better =
        ours.formed() &&
        (!slicot.formed() || Residual(e, ours.P.cast<long double>()).relative <=
                                 Residual(e, slicot.P.cast<long double>()).relative);
    ref = Reference(e, ours_better ? ours.P : slicot.P);
  }
  auto err = [&](const Outcome& o) {
    return o.formed() && ref.P.size() != 0
               ? static_cast<double>((o.P.cast<long double>() - ref.P).norm() / ref.P.norm())
               : NAN;
  };
  // An error within 10 times the reference's own is not resolved by it.
  const double floor = std::max(kErrorFloor, 10 * ref.accuracy);
  std::printf("[ measured ] %-22s %4d %-18s %-18s %9.2e %9.2e %s\n",
              (e.name + (near_axis ? " (tol 0)" : "")).c_str(), static_cast<int>(e.A.rows()),
              ToString(ours.summary.status), ToString(slicot.summary.status), err(ours),
              err(slicot),
              ref.P.size() == 0 ? "no reference"
              : e.X.size() != 0 ? "exact X"
                                : ("long double, " + Short(ref.accuracy)).c_str());
  const std::string where =
      e.name + ": ours " + ours.summary.BriefReport() + "; sb02od " + slicot.summary.BriefReport();
  // SB02OD's answer counts whenever it formed one, also when our wrapper marked it inaccurate.
  if (slicot.formed()) {
    ASSERT_NE(ref.P.size(), 0) << where << ": no reference";
    EXPECT_TRUE(ours.summary.IsUsable()) << where;
    EXPECT_LE(err(ours), std::max(kVsSlicot * err(slicot), floor)) << where;
  }
  // The residual reported is the returned P's, recomputed here in long double: within a factor 2,
  // or both at rounding level (below 1e-15, where the last bits of a norm differ).
  if (ours.summary.IsUsable()) {
    const double recomputed = static_cast<double>(Residual(e, ours.P.cast<long double>()).relative);
    EXPECT_TRUE(std::max(recomputed, ours.summary.relative_residual) <= 1e-15 ||
                (ours.summary.relative_residual <= 2 * recomputed &&
                 recomputed <= 2 * ours.summary.relative_residual))
        << where << ": recomputed " << recomputed;
  }
  // 2.5 at eps = 0 has Hamiltonian eigenvalues +-i, double, on the axis: no stabilising
  // solution. Rounding splits each Jordan block by about sqrt(eps) ||H||, so by default both
  // methods return a P whose closed loop is "stable" by that much; with the tolerance at the
  // sqrt(eps) level both refuse.
  if (e.on_axis) {
    EXPECT_GT(ours.summary.spectral_abscissa, -1e-7) << where;
    for (CareMethod method : {CareMethod::kHamiltonianSchur, CareMethod::kSlicotSb02od}) {
      const Outcome strict = Solve(e, method, 1e-7);
      EXPECT_EQ(strict.summary.status, CareStatus::kImaginaryAxisEigenvalues)
          << e.name << " " << strict.summary.BriefReport();
    }
  }
  if (!ours.summary.IsUsable() && !slicot.summary.IsUsable()) {
    EXPECT_NE(ours.summary.status, CareStatus::kNotSolved) << where;
    EXPECT_NE(slicot.summary.status, CareStatus::kNotSolved) << where;
  }
}

TEST(Carex, EveryExampleAtLeastAsAccurateAsSb02od) {
  PrintHeader();
  for (const Request& req : Collection()) Compare(Generate(req));
}

// 4.4 (Lang/Penzl 1994, a rotating axle) exists at one size only here, n = 421: an 842 x 842
// Hamiltonian, too large for the suite. NFOC_CAREX_LARGE=1 runs it.
TEST(Carex, RotatingAxleAtDefaultSize) {
  if (std::getenv("NFOC_CAREX_LARGE") == nullptr) GTEST_SKIP() << "set NFOC_CAREX_LARGE=1";
  PrintHeader();
  Compare(Generate({4, 4}));
}

}  // namespace
}  // namespace nfoc
