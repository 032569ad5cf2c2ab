#include "nfoc/twr/parameters.hpp"

#include <fmt/format.h>

#include "nfoc/error.hpp"

namespace nfoc {

RobotParameters RobotSpec::Resolve() const {
  using internal::RequireNonNegative;
  using internal::RequirePositive;
  RequirePositive("robot.g", g);
  RequirePositive("robot.m", m);
  RequirePositive("robot.R", R);
  RequirePositive("robot.M", M);
  RequirePositive("robot.H", H);
  RequirePositive("robot.Jm", Jm);
  RequirePositive("robot.Rm", Rm);
  // Kt = 0 is physical (a dead motor) and must reach the Riccati solver, which reports it.
  RequireNonNegative("robot.Kt", Kt);
  RequireNonNegative("robot.Kb", Kb);
  RequirePositive("robot.n", n);
  RequireNonNegative("robot.fm", fm);
  RequireNonNegative("robot.fw", fw);

  RobotParameters p;
  p.g = g;
  p.m = m;
  p.R = R;
  p.M = M;
  p.H = H;
  p.L = L.value_or(H / 2.0);
  p.Jw = Jw.value_or(m * R * R / 2.0);
  p.Jpsi = Jpsi.value_or(M * p.L * p.L / 3.0);
  RequirePositive("robot.L", p.L);
  RequirePositive("robot.Jw", p.Jw);
  RequirePositive("robot.Jpsi", p.Jpsi);
  p.Jm = Jm;
  p.Rm = Rm;
  p.Kb = Kb;
  p.Kt = Kt;
  p.n = n;
  p.fm = fm;
  p.fw = fw;
  return p;
}

RobotSpec Ev3Spec() {
  return RobotSpec{};
}

RobotSpec NxtwayGsSpec() {
  RobotSpec s;
  s.m = 0.03;
  s.R = 0.04;
  s.M = 0.6;
  s.H = 0.144;
  return s;
}

RobotSpec UncertainSpec(const RobotSpec& nominal) {
  RobotSpec s = nominal;
  s.M += 0.12;
  s.H += 0.05;
  // L and Jpsi follow the perturbed body unless the nominal set pinned them.
  return s;
}

std::vector<std::string> PresetNames() {
  return {"ev3", "nxtway-gs"};
}

RobotSpec PresetSpec(std::string_view name) {
  if (name == "ev3") return Ev3Spec();
  if (name == "nxtway-gs") return NxtwayGsSpec();
  throw InputError("params",
                   fmt::format("unknown parameter set '{}', expected ev3 or nxtway-gs", name));
}

}  // namespace nfoc
