#pragma once
// What the two-wheel robot *is*: physical parameters, immutable once resolved.
// Symbols as in the paper (Section 2) and ../shared/spec/parameters.md. SI units throughout.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace nfoc {

/// Every parameter the planar model needs, all resolved (no defaults left to apply).
struct RobotParameters {
  double g = 0.0;     ///< gravity [m/s^2]
  double m = 0.0;     ///< wheel mass [kg]
  double R = 0.0;     ///< wheel radius [m]
  double Jw = 0.0;    ///< wheel inertia [kg m^2]
  double M = 0.0;     ///< body mass [kg]
  double H = 0.0;     ///< body height [m]
  double L = 0.0;     ///< axle to body centre of mass [m]
  double Jpsi = 0.0;  ///< body pitch inertia [kg m^2]
  double Jm = 0.0;    ///< DC motor inertia [kg m^2]
  double Rm = 0.0;    ///< DC motor resistance [Ohm]
  double Kb = 0.0;    ///< back-EMF constant [V s/rad]
  double Kt = 0.0;    ///< torque constant [N m/A]
  double n = 0.0;     ///< gear ratio [-]
  double fm = 0.0;    ///< body-motor friction coefficient
  double fw = 0.0;    ///< wheel-floor friction coefficient

  /// c = n Kt / Rm (Section 2.3).
  double c() const { return n * Kt / Rm; }
  /// d = n Kt Kb / Rm + fm (Section 2.3).
  double d() const { return n * Kt * Kb / Rm + fm; }
};

/// A parameter set as a user writes it: L, Jw and Jpsi may be left to Yamamoto's rules
/// (L = H/2, Jw = m R^2 / 2, Jpsi = M L^2 / 3).
struct RobotSpec {
  double g = 9.81;
  double m = 0.05;
  double R = 0.027;
  double M = 0.64;
  double H = 0.21;
  std::optional<double> L;
  std::optional<double> Jw;
  std::optional<double> Jpsi;
  double Jm = 1e-5;
  double Rm = 6.69;
  double Kb = 0.468;
  double Kt = 0.317;
  double n = 1.0;
  double fm = 0.0022;
  double fw = 0.0;

  /// Applies the derivation rules and validates every field.
  /// @throws InputError naming the first field that is non-finite or unphysical.
  RobotParameters Resolve() const;
};

/// The paper's EV3 robot (parameters.md, set `ev3`): the default everywhere.
RobotSpec Ev3Spec();
/// Yamamoto's NXTway-GS (parameters.md, set `nxtway-gs`).
RobotSpec NxtwayGsSpec();
/// The robustness test of Section 4.3: M + 0.12 kg and H + 0.05 m on top of @p nominal, with L
/// and Jpsi re-derived from the new M and H.
RobotSpec UncertainSpec(const RobotSpec& nominal);

/// Names accepted by PresetSpec().
std::vector<std::string> PresetNames();
/// @throws InputError("params", ...) for an unknown name.
RobotSpec PresetSpec(std::string_view name);

}  // namespace nfoc
