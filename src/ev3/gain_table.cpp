#include "nfoc/ev3/gain_table.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "nfoc/error.hpp"

namespace nfoc::ev3 {

bool GainTableOptions::IsValid(std::string* why) const {
  const auto check = [&]() -> FieldError {
    if (FieldError e = internal::CheckPositive("table_pitch", pitch_max_rad)) return e;
    if (FieldError e = internal::CheckPositive("table_rate", rate_max_rad_s)) return e;
    if (pitch_nodes < 2 || rate_nodes < 2 || pitch_nodes > 1000 || rate_nodes > 1000)
      return FieldError{"table_nodes", fmt::format("need 2..1000 nodes each way, got {} x {}",
                                                   pitch_nodes, rate_nodes)};
    return {};
  };
  return internal::ReportValid(check(), why);
}

void GainTableOptions::Validate() const {
  internal::ThrowIfInvalid(internal::FirstError(*this));
}

std::unique_ptr<GainTableController> GainTableController::Build(Controller& nfoc,
                                                                const GainTableOptions& o,
                                                                std::string* why) {
  o.Validate();
  if (nfoc.state_dim() != 5 || nfoc.input_dim() != 2)
    throw InputError("controller", "a gain table needs the five-state, two-voltage robot");
  std::unique_ptr<GainTableController> t(new GainTableController(o));
  t->K_.resize(static_cast<std::size_t>(o.pitch_nodes) * o.rate_nodes);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(5), u(2);
  nfoc.Reset();
  for (int i = 0; i < o.pitch_nodes; ++i) {
    for (int jj = 0; jj < o.rate_nodes; ++jj) {
      const int j = i % 2 == 0 ? jj : o.rate_nodes - 1 - jj;  // serpentine: neighbours in turn
      x(2) = -o.pitch_max_rad + 2 * o.pitch_max_rad * i / (o.pitch_nodes - 1);
      x(3) = -o.rate_max_rad_s + 2 * o.rate_max_rad_s * j / (o.rate_nodes - 1);
      if (!nfoc.Compute(x, u) || !nfoc.gain().allFinite()) {
        if (why)
          *why = fmt::format("no gain at pitch {:.2f} deg, pitch rate {:.1f} deg/s: {}",
                             x(2) * 57.29577951308232, x(3) * 57.29577951308232,
                             nfoc.last_summary().BriefReport());
        return nullptr;
      }
      t->K_[static_cast<std::size_t>(i) * o.rate_nodes + j] = nfoc.gain();
    }
  }
  t->summary_ = nfoc.last_summary();
  nfoc.Reset();
  return t;
}

bool GainTableController::Compute(const ConstVecRef& x, VecRef u) {
  // A NaN passes std::clamp and its cast to int is undefined: refused before either.
  if (!std::isfinite(x(2)) || !std::isfinite(x(3))) return false;
  // Cell and fractions, the state clamped to the grid.
  auto locate = [](double v, double max, int nodes, int* cell) {
    const double s = (std::clamp(v, -max, max) + max) / (2 * max) * (nodes - 1);
    *cell = std::min(static_cast<int>(s), nodes - 2);
    return s - *cell;
  };
  int i = 0, j = 0;
  const double a = locate(x(2), o_.pitch_max_rad, o_.pitch_nodes, &i);
  const double b = locate(x(3), o_.rate_max_rad_s, o_.rate_nodes, &j);
  const std::size_t n = static_cast<std::size_t>(o_.rate_nodes);
  const std::size_t k = static_cast<std::size_t>(i) * n + j;
  K_now_ =
      (1 - a) * ((1 - b) * K_[k] + b * K_[k + 1]) + a * ((1 - b) * K_[k + n] + b * K_[k + n + 1]);
  u = -K_now_ * x;
  K_dynamic_ = K_now_;
  return true;
}

}  // namespace nfoc::ev3
