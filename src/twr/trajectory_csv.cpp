#include <iterator>
#include <string>

#include <fmt/format.h>

#include "nfoc/twr/run.hpp"

namespace nfoc {

std::string TwrTrajectoryCsv(const TwrRunResult& run) {
  const Trajectory& tr = run.sim.trajectory;
  // A saturation-augmented run also has x6 and the artificial input w (the voltages v are
  // phi(x6)); x6 and w reach 1e70 and more, hence %g with 10 digits.
  const bool augmented = tr.x.rows() > 5;
  std::string out = augmented ? "t,theta,theta_dot,psi,psi_dot,theta_int,v1,v2,x6,w\n"
                              : "t,theta,theta_dot,psi,psi_dot,theta_int,v1,v2\n";
  out.reserve(out.size() + static_cast<size_t>(tr.size()) * (augmented ? 160 : 120));
  for (Eigen::Index k = 0; k < tr.size(); ++k) {
    fmt::format_to(std::back_inserter(out),
                   "{:.6f},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g},{:.10g}", tr.t(k),
                   tr.x(0, k) + run.reference_rad, tr.x(1, k), tr.x(2, k), tr.x(3, k), tr.x(4, k),
                   tr.v(0, k), tr.v(1, k));
    // Past 2^960 the run is in scaled coordinates (Trajectory::exponent): the exact value.
    if (augmented && (tr.exponent.size() == 0 || tr.exponent(k) == 0))
      fmt::format_to(std::back_inserter(out), ",{:.10g},{:.10g}", tr.x(5, k), tr.u(0, k));
    else if (augmented)
      fmt::format_to(std::back_inserter(out), ",{},{}", tr.StateAt(5, k).Format(9),
                     tr.InputAt(0, k).Format(9));
    out += '\n';
  }
  return out;
}

}  // namespace nfoc
