#pragma once
// NFOC's gain as a table over (pitch, pitch rate), interpolated on the brick (front-end layer).
// For the two-wheel robot A(x) and B(x) depend on x3 = psi and x4 = psi_dot alone
// (TwrModel::Factorise), so the frozen-Riccati gain is a function K(psi, psi_dot): a table of it
// at grid nodes is exact there, and bilinear interpolation between the nodes is the only
// approximation. On the EV3 a direct NFOC update costs 35-44 % of the 4 ms period (BENCHMARKS.md,
// "On the EV3"), the table's about 1 %. The accuracy lost is measured in BENCHMARKS.md and
// bounded in tests/test_ev3_gain_table.cpp.
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "nfoc/control/controller.hpp"

namespace nfoc::ev3 {

struct GainTableOptions {
  double pitch_max_rad = 0.7853981633974483;  ///< nodes over [-max, max] (45 deg)
  double rate_max_rad_s = 6.981317007977318;  ///< nodes over [-max, max] (400 deg/s)
  int pitch_nodes = 31;                       ///< >= 2 (3 deg apart by default)
  int rate_nodes = 41;                        ///< >= 2 (20 deg/s apart by default)
  /// False, and "field: what was expected" in *why (when given), for the first field out of
  /// range; Validate() throws that as InputError(field, what).
  bool IsValid(std::string* why) const;
  /// @throws InputError naming the field ("table_pitch", "table_nodes", ...).
  void Validate() const;
};

class GainTableController final : public Controller {
 public:
  /// Evaluates @p nfoc (five states, two inputs, a gain depending on x3 and x4 only) at every
  /// node, the other states 0, in a serpentine order so that its warm start follows the grid.
  /// Null with the failing node and the solver's report in @p why when a node has no solution.
  /// @throws InputError for invalid options or another controller.
  static std::unique_ptr<GainTableController> Build(Controller& nfoc,
                                                    const GainTableOptions& options,
                                                    std::string* why);

  Eigen::Index state_dim() const override { return 5; }
  Eigen::Index input_dim() const override { return 2; }
  std::string name() const override { return "nfoc-table"; }
  /// u = -K(x3, x4) x with K bilinear between the nodes, x3 and x4 clamped to the grid.
  bool Compute(const ConstVecRef& x, VecRef u) override;
  const Eigen::MatrixXd& gain() const override { return K_dynamic_; }
  const CareSummary& last_summary() const override { return summary_; }
  const GainTableOptions& options() const { return o_; }

 private:
  explicit GainTableController(const GainTableOptions& o) : o_(o) {}
  using Gain = Eigen::Matrix<double, 2, 5>;
  GainTableOptions o_;
  std::vector<Gain> K_;  // node (i, j) at i * rate_nodes + j
  Gain K_now_;
  Eigen::MatrixXd K_dynamic_ = Eigen::MatrixXd::Zero(2, 5);
  CareSummary summary_;
};

}  // namespace nfoc::ev3
