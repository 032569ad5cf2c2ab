// Property tests of the CARE solver and of NfocController's warm start on seeded random
// stabilisable systems (issue 5 item 3): for every system, both methods return the stabilising
// solution (small residual, P symmetric and positive semidefinite, A - BK Hurwitz), the two
// methods agree, and the warm-started controller agrees with the reference solve.
//
// The systems (std::mt19937, fixed seed, so every run checks the same ones): n = 1..8 states,
// m = 1..3 inputs, A shifted so that about half are open-loop unstable, and two kinds of pair:
//  - generic: random A, B, accepted only if an independent PBH test (here, not the library's)
//    finds every eigenvalue with Re >= 0 controllable with a clear margin;
//  - uncontrollable-but-stable: A = T [A11 A12; 0 A22] T', B = T [B1; 0] with T orthogonal and
//    A22 Hurwitz, so the pair is stabilisable but not controllable, and the eigenvalues of A22
//    must reappear unchanged in A - BK.
// Q = C'C with C of rank 1..n (often singular, so P may be singular too), R = D'D + 0.1 I.
//
// Tolerances are stated where they are used, each with the worst value seen on these seeds
// (recorded as test properties: --gtest_output=xml shows them). eps = 2.2e-16; the problems are
// kept moderately conditioned (entries O(1), orthogonal T, a PBH margin), so forward errors are a
// modest multiple of eps times the condition of the CARE.
#include <algorithm>
#include <cmath>
#include <complex>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gtest/gtest.h>
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <Eigen/SVD>

#include "nfoc/control/nfoc_controller.hpp"
#include "nfoc/model/plant.hpp"
#include "nfoc/riccati/care.hpp"

namespace nfoc {
namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;

constexpr double kEps = std::numeric_limits<double>::epsilon();

struct System {
  MatrixXd A, B, Q, R;
  Eigen::Index uncontrollable = 0;  // size of the uncontrollable stable block A22
  VectorXd uncontrollable_eigs;     // its eigenvalues (real, by construction)
  bool unobservable = false;        // A22 also decoupled from x1 and unweighted: P is 0 on it
  std::string name;
};

MatrixXd Gaussian(std::mt19937& rng, Eigen::Index rows, Eigen::Index cols) {
  std::normal_distribution<double> normal(0.0, 1.0);
  MatrixXd M(rows, cols);
  for (Eigen::Index j = 0; j < cols; ++j)
    for (Eigen::Index i = 0; i < rows; ++i) M(i, j) = normal(rng);
  return M;
}

// Smallest singular value of [A - lambda I, B] over the eigenvalues lambda of A with Re >= 0,
// relative to ||[A, B]||: 0 means unstabilisable, and a generic pair is far from 0.
double PbhMargin(const MatrixXd& A, const MatrixXd& B) {
  const Eigen::Index n = A.rows();
  const Eigen::VectorXcd lambda = Eigen::EigenSolver<MatrixXd>(A, false).eigenvalues();
  MatrixXd AB(n, n + B.cols());
  AB << A, B;
  double margin = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < n; ++i) {
    if (lambda(i).real() < 0.0) continue;
    Eigen::MatrixXcd M = AB.cast<std::complex<double>>();
    M.leftCols(n).diagonal().array() -= lambda(i);
    const double s = Eigen::JacobiSVD<Eigen::MatrixXcd>(M).singularValues()(n - 1);
    margin = std::min(margin, s / AB.norm());
  }
  return margin;
}

// A relative PBH margin of 3e-2 is far above rounding, so every pair is stabilisable beyond
// doubt, and it keeps the CARE moderately conditioned: with a margin of 1e-3, weakly controllable
// unstable modes made the two methods differ by 1e-10, against 3.5e-12 now.
constexpr double kPbhMargin = 3e-2;

System RandomSystem(std::mt19937& rng, int index) {
  std::uniform_int_distribution<int> n_dist(1, 8), m_dist(1, 3);
  std::uniform_real_distribution<double> shift_dist(-1.0, 1.0), unit(0.0, 1.0);
  const Eigen::Index n = n_dist(rng), m = m_dist(rng);
  System s;
  // Every third system with n >= 2 gets an uncontrollable stable block of 1..n-1 states.
  s.uncontrollable =
      (index % 3 == 2 && n >= 2) ? 1 + static_cast<Eigen::Index>(rng() % (n - 1)) : 0;
  const double shift = shift_dist(rng);  // moves A's spectrum: about half end up unstable
  if (s.uncontrollable == 0) {
    // Generic pair, resampled until the PBH margin is clear (kPbhMargin).
    do {
      s.A = Gaussian(rng, n, n) / std::sqrt(static_cast<double>(n)) +
            shift * MatrixXd::Identity(n, n);
      s.B = Gaussian(rng, n, m);
    } while (!(PbhMargin(s.A, s.B) > kPbhMargin));
    s.name = fmt::format("system {} (generic, n={}, m={})", index, n, m);
  } else {
    const Eigen::Index k = s.uncontrollable, c = n - k;
    MatrixXd Ablk = MatrixXd::Zero(n, n), Bblk = MatrixXd::Zero(n, m);
    s.uncontrollable_eigs.resize(k);
    for (Eigen::Index i = 0; i < k; ++i) s.uncontrollable_eigs(i) = -0.2 - 2.0 * unit(rng);
    // A22 upper triangular with those eigenvalues on the diagonal: stable, non-normal.
    MatrixXd A22 = Gaussian(rng, k, k).triangularView<Eigen::StrictlyUpper>();
    A22.diagonal() = s.uncontrollable_eigs;
    do {
      Ablk.topLeftCorner(c, c) = Gaussian(rng, c, c) / std::sqrt(static_cast<double>(c)) +
                                 shift * MatrixXd::Identity(c, c);
      Bblk.topRows(c) = Gaussian(rng, c, m);
    } while (!(PbhMargin(Ablk.topLeftCorner(c, c), Bblk.topRows(c)) > kPbhMargin));
    // Every other such system also hides A22 from the cost: x2 does not drive x1 and Q does not
    // weight it, so x2 is unobservable as well and P = T [P1 0; 0 0] T'.
    s.unobservable = index % 6 == 5;
    Ablk.topRightCorner(c, k) = s.unobservable ? MatrixXd::Zero(c, k) : Gaussian(rng, c, k);
    Ablk.bottomRightCorner(k, k) = A22;
    const MatrixXd T = Eigen::HouseholderQR<MatrixXd>(Gaussian(rng, n, n)).householderQ();
    s.A = T * Ablk * T.transpose();
    s.B = T * Bblk;
    s.name = fmt::format("system {} ({} uncontrollable stable{}, n={}, m={})", index, k,
                         s.unobservable ? " unobservable" : "", n, m);
    if (s.unobservable) {
      const MatrixXd C1 = Gaussian(rng, 1 + static_cast<Eigen::Index>(rng() % c), c);
      MatrixXd Qblk = MatrixXd::Zero(n, n);
      Qblk.topLeftCorner(c, c) = C1.transpose() * C1;
      s.Q = T * Qblk * T.transpose();
    }
  }
  if (!s.unobservable) {
    const Eigen::Index rank_q = 1 + static_cast<Eigen::Index>(rng() % n);
    const MatrixXd C = Gaussian(rng, rank_q, n);
    s.Q = C.transpose() * C;
  }
  const MatrixXd D = Gaussian(rng, m, m);
  s.R = D.transpose() * D + 0.1 * MatrixXd::Identity(m, m);
  return s;
}

// An observable detectability failure would leave no stabilising solution; C'C with random C of
// rank >= 1 has its unobservable modes (if any) off the imaginary axis with probability one.
std::vector<System> Systems(int count) {
  std::mt19937 rng(20240605);
  std::vector<System> out;
  for (int i = 0; i < count; ++i) out.push_back(RandomSystem(rng, i));
  return out;
}

struct Solved {
  CareSummary summary;
  MatrixXd P, K;
};

Solved Solve(const System& s, CareMethod method) {
  CareOptions options;
  options.method = method;
  CareWorkspace ws(s.A.rows(), s.B.cols());
  Solved out;
  out.summary = SolveCare(s.A, s.B, s.Q, s.R, options, ws);
  out.P = ws.P;
  out.K = ws.K;
  return out;
}

constexpr int kSystems = 120;

TEST(CareProperties, SystemsCoverWhatTheyClaim) {
  // Guards against a generator that quietly makes only easy systems: sizes 1 and 8, all three
  // input counts, open-loop unstable pairs, and uncontrollable blocks must all occur.
  int unstable = 0, uncontrollable = 0, unobservable = 0, n1 = 0, n8 = 0, m3 = 0, singular_q = 0;
  for (const System& s : Systems(kSystems)) {
    const Eigen::VectorXcd eig = Eigen::EigenSolver<MatrixXd>(s.A, false).eigenvalues();
    unstable += eig.real().maxCoeff() > 0.0;
    uncontrollable += s.uncontrollable > 0;
    unobservable += s.unobservable;
    n1 += s.A.rows() == 1;
    n8 += s.A.rows() == 8;
    m3 += s.B.cols() == 3;
    singular_q += Eigen::FullPivLU<MatrixXd>(s.Q).rank() < s.Q.rows();
  }
  EXPECT_GE(unstable, kSystems / 4);
  EXPECT_GE(uncontrollable, kSystems / 4);
  EXPECT_GE(unobservable, kSystems / 10);
  EXPECT_GT(n1, 0);
  EXPECT_GT(n8, 0);
  EXPECT_GT(m3, 0);
  EXPECT_GE(singular_q, kSystems / 4);
}

TEST(CareProperties, BothMethodsGiveTheStabilisingSolution) {
  double worst_residual = 0.0, worst_asym = 0.0, worst_negative = 0.0, worst_hidden = 0.0;
  for (const System& s : Systems(kSystems)) {
    for (const CareMethod method : {CareMethod::kHamiltonianSchur, CareMethod::kSlicotSb02od}) {
      const std::string where = s.name + " " + ToString(method);
      const Solved r = Solve(s, method);
      ASSERT_EQ(r.summary.status, CareStatus::kSuccess) << where << ": " << r.summary.BriefReport();
      ASSERT_TRUE(r.P.allFinite()) << where;
      // Residual recomputed here, not taken from the summary. The Schur method's raw residual
      // can be thousands of eps, and SolveCare refines (Newton) whenever it is above 1e-12
      // (CareOptions::adaptive_refinement_threshold): 1e-12 is the solver's own bound. Worst
      // seen 5.8e-13 (Schur, unrefined); SLICOT's are lower.
      const double residual = CareRelativeResidual(s.A, s.B, s.Q, s.R, r.P);
      EXPECT_LE(residual, 1e-12) << where;
      worst_residual = std::max(worst_residual, residual);
      // Symmetric to rounding: both backends symmetrise P (4 eps relative, as in test_care).
      const double asym = (r.P - r.P.transpose()).norm();
      EXPECT_LE(asym, 4 * kEps * r.P.norm()) << where;
      worst_asym = std::max(worst_asym, asym / r.P.norm());
      // Positive semidefinite: the exact stabilising P is PSD for Q PSD. With Q singular P can
      // be singular, and its zero eigenvalues come out at rounding level, +-cond * eps ||P||;
      // -1e-10 ||P|| allows that and rejects a genuinely indefinite P. Worst seen -1.8e-14.
      const MatrixXd Ps = 0.5 * (r.P + r.P.transpose());
      const double lambda_min = Eigen::SelfAdjointEigenSolver<MatrixXd>(Ps).eigenvalues()(0);
      EXPECT_GE(lambda_min, -1e-10 * r.P.norm()) << where;
      worst_negative = std::max(worst_negative, -lambda_min / r.P.norm());
      if (s.unobservable) {
        // P vanishes on the hidden block: its k smallest eigenvalues are zero up to the forward
        // error, below 1e-10 ||P|| (worst seen 2.3e-14); a P that weighted x2 would be O(1).
        const VectorXd ev = Eigen::SelfAdjointEigenSolver<MatrixXd>(Ps).eigenvalues();
        EXPECT_LE(ev(s.uncontrollable - 1), 1e-10 * r.P.norm()) << where;
        worst_hidden = std::max(worst_hidden, std::abs(ev(s.uncontrollable - 1)) / r.P.norm());
      }
      // A - BK Hurwitz, with K recomputed from P and the eigenvalues from an independent solve.
      // The margin is a fact of each system, not of rounding: every closed-loop eigenvalue must
      // be clearly left of the axis (below -1e-6), which only the stabilising solution gives.
      const MatrixXd K = s.R.llt().solve(s.B.transpose() * r.P);
      const Eigen::VectorXcd cl = Eigen::EigenSolver<MatrixXd>(s.A - s.B * K, false).eigenvalues();
      EXPECT_LT(cl.real().maxCoeff(), -1e-6) << where;
      EXPECT_LT(r.summary.spectral_abscissa, 0.0) << where;
      // An uncontrollable mode cannot be moved by feedback: each eigenvalue of A22 is one of the
      // closed loop's, to the eigenvalue's rounding (1e-8: eigenvalues of the non-normal A22 block
      // are sensitive, cond ~ 1e2 here, times eps ||A|| ~ 1e-15; a moved pole misses by O(0.1)).
      for (Eigen::Index i = 0; i < s.uncontrollable; ++i) {
        double nearest = std::numeric_limits<double>::infinity();
        for (Eigen::Index j = 0; j < cl.size(); ++j)
          nearest = std::min(nearest, std::abs(cl(j) - s.uncontrollable_eigs(i)));
        EXPECT_LE(nearest, 1e-8) << where << ": uncontrollable eigenvalue "
                                 << s.uncontrollable_eigs(i) << " moved";
      }
    }
  }
  RecordProperty("worst_residual", fmt::format("{:.2e}", worst_residual));
  RecordProperty("worst_asymmetry", fmt::format("{:.2e}", worst_asym));
  RecordProperty("worst_negative_eigenvalue", fmt::format("{:.2e}", worst_negative));
  RecordProperty("worst_hidden_block_eigenvalue", fmt::format("{:.2e}", worst_hidden));
}

TEST(CareProperties, SchurAndSlicotAgree) {
  // Two backward-stable methods agree to about cond(CARE) * eps. On these moderately conditioned
  // systems 1e-9 relative (Frobenius) leaves a margin of 300 over the worst seen (3.5e-12); a
  // wrong (non-stabilising) solution of the same equation differs by O(1).
  double worst = 0.0;
  for (const System& s : Systems(kSystems)) {
    const Solved schur = Solve(s, CareMethod::kHamiltonianSchur);
    const Solved slicot = Solve(s, CareMethod::kSlicotSb02od);
    ASSERT_TRUE(schur.summary.IsUsable() && slicot.summary.IsUsable()) << s.name;
    const double d = (schur.P - slicot.P).norm() / slicot.P.norm();
    EXPECT_LE(d, 1e-9) << s.name;
    EXPECT_LE((schur.K - slicot.K).norm(), 1e-9 * slicot.K.norm()) << s.name;
    worst = std::max(worst, d);
  }
  RecordProperty("worst_schur_vs_slicot", fmt::format("{:.2e}", worst));
}

// A(x) = A + x1 E, B(x) = B: consecutive states give nearby frozen problems, as in a simulation.
class DriftingPlant final : public SdcPlant {
 public:
  DriftingPlant(MatrixXd A, MatrixXd B, MatrixXd E)
      : A_(std::move(A)), B_(std::move(B)), E_(std::move(E)) {}
  Eigen::Index state_dim() const override { return A_.rows(); }
  Eigen::Index input_dim() const override { return B_.cols(); }
  void Factorise(const ConstVecRef& x, MatRef A, MatRef B) const override {
    A = A_ + x(0) * E_;
    B = B_;
  }
  // Overridden only because GCC 12 inlines the default ("x" + std::to_string) here and warns
  // falsely (-Wrestrict) about it, as test_cli.cpp notes.
  std::string StateName(Eigen::Index i) const override { return fmt::format("x{}", i + 1); }
  void Dynamics(const ConstVecRef& x, const ConstVecRef& u, VecRef xdot) const override {
    xdot.noalias() = A_ * x;
    xdot.noalias() += x(0) * (E_ * x) + B_ * u;
  }

 private:
  MatrixXd A_, B_, E_;
};

TEST(CareProperties, WarmStartAgreesWithReference) {
  // Along 25 nearby states (x1 = 0, 0.002, ..., ||E|| ~ 1, so A moves by ~2e-3 per update) the
  // warm-started controller's P must match the reference solve's to 1e-10 relative (Frobenius):
  // the warm path stops at a small relative residual (WarmStartOptions::residual_tolerance), and
  // the forward error is that times cond(CARE), modest here: worst seen 8.4e-12. A fallback is
  // the reference solve itself, so it agrees too; the test also asks that the warm path did the
  // work for most updates, or it would test nothing.
  std::mt19937 rng(7);
  long warm = 0, updates = 0;
  double worst = 0.0;
  const std::vector<System> systems = Systems(kSystems);
  for (std::size_t i = 0; i < systems.size(); i += 4) {
    const System& s = systems[i];
    const Eigen::Index n = s.A.rows();
    const MatrixXd E = Gaussian(rng, n, n) / std::sqrt(static_cast<double>(n));
    const DriftingPlant plant(s.A, s.B, E);
    NfocController fast(plant, s.Q, s.R), ref(plant, s.Q, s.R);
    fast.set_warm_start(WarmStartOptions{.enabled = true});
    ref.set_warm_start(WarmStartOptions{.enabled = false});
    VectorXd x = VectorXd::Zero(n);
    for (int k = 0; k < 25; ++k) {
      x(0) = 0.002 * k;
      const std::string where = fmt::format("{}, update {}", s.name, k);
      ASSERT_TRUE(ref.UpdateGain(x).IsUsable())
          << where << ": " << ref.last_summary().BriefReport();
      ASSERT_TRUE(fast.UpdateGain(x).IsUsable())
          << where << ": " << fast.last_summary().BriefReport();
      const double d =
          (fast.riccati_solution() - ref.riccati_solution()).norm() / ref.riccati_solution().norm();
      EXPECT_LE(d, 1e-10) << where;
      worst = std::max(worst, d);
      ++updates;
    }
    EXPECT_EQ(ref.stats().warm_solves, 0) << s.name;
    warm += fast.stats().warm_solves;
  }
  // Every update after the first has a previous P; on steps this small the warm path should take
  // (nearly) all of them. Half is a loose floor that still fails if it never engages.
  EXPECT_GE(warm, updates / 2);
  RecordProperty("warm_solves", std::to_string(warm));
  RecordProperty("updates", std::to_string(updates));
  RecordProperty("worst_warm_vs_reference", fmt::format("{:.2e}", worst));
}

}  // namespace
}  // namespace nfoc
