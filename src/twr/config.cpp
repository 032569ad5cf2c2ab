#include "nfoc/twr/config.hpp"

#include <sstream>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "../io/text_file.hpp"
#include "nfoc/error.hpp"

namespace nfoc {
namespace {

double NumberAt(const toml::node& node, const std::string& field) {
  if (auto v = node.value_exact<double>()) return *v;
  if (auto v = node.value_exact<int64_t>()) return static_cast<double>(*v);
  std::ostringstream type;
  type << node.type();
  throw InputError(field, fmt::format("expected a number, got {}", type.str()));
}

Eigen::VectorXd VectorAt(const toml::node& node, const std::string& field, Eigen::Index length) {
  const toml::array* arr = node.as_array();
  if (!arr) throw InputError(field, "expected an array of numbers");
  if (static_cast<Eigen::Index>(arr->size()) != length)
    throw InputError(field, fmt::format("expected {} entries, got {}", length, arr->size()));
  Eigen::VectorXd v(length);
  for (Eigen::Index i = 0; i < length; ++i)
    v(i) = NumberAt(*arr->get(static_cast<size_t>(i)), fmt::format("{}[{}]", field, i));
  return v;
}

// Keys carry their units; Ev3SensorParams holds SI.
void ReadSensorKey(const std::string& name, double x, Ev3SensorParams& s) {
  constexpr double kDeg = 0.017453292519943295;
  if (name == "gyro_range_deg_s")
    s.gyro.range_rad_s = x * kDeg;
  else if (name == "gyro_resolution_deg_s")
    s.gyro.resolution_rad_s = x * kDeg;
  else if (name == "gyro_bias_deg_s")
    s.gyro.bias_rad_s = x * kDeg;
  else if (name == "gyro_bias_walk_deg_s_sqrt_s")
    s.gyro.bias_walk_rad_s_sqrt_s = x * kDeg;
  else if (name == "gyro_noise_deg_s")
    s.gyro.noise_rad_s = x * kDeg;
  else if (name == "encoder_counts_per_turn")
    s.encoder.counts_per_turn = x;
  else if (name == "battery_V")
    s.drive.battery_V = x;
  else if (name == "duty_resolution_percent")
    s.drive.duty_resolution_percent = x;
  else if (name == "dead_band_percent")
    s.drive.dead_band_percent = x;
  else
    throw InputError("sensors." + name,
                     "unknown key, expected one of gyro_range_deg_s gyro_resolution_deg_s "
                     "gyro_bias_deg_s gyro_bias_walk_deg_s_sqrt_s gyro_noise_deg_s "
                     "encoder_counts_per_turn battery_V duty_resolution_percent "
                     "dead_band_percent");
}

}  // namespace

TwrConfig ParseTwrConfig(const std::string& text, const std::string& origin,
                         const TwrConfig& base) {
  toml::table root;
  try {
    root = toml::parse(text, origin);
  } catch (const toml::parse_error& e) {
    throw InputError(
        origin, fmt::format("TOML syntax error at line {}, column {}: {}", e.source().begin.line,
                            e.source().begin.column, e.description()));
  }
  TwrConfig cfg = base;
  for (const auto& [key, node] : root) {
    const std::string table(key.str());
    if (table != "robot" && table != "weights" && table != "sensors")
      throw InputError(table, "unknown table, expected [robot], [weights] or [sensors]");
    const toml::table* t = node.as_table();
    if (!t) throw InputError(table, "expected a table");
    for (const auto& [k, v] : *t) {
      const std::string name(k.str());
      const std::string field = table + "." + name;
      if (table == "weights") {
        if (name == "Q")
          cfg.weights.Q = VectorAt(v, field, 5);
        else if (name == "R")
          cfg.weights.R = VectorAt(v, field, 2);
        else
          throw InputError(field, "unknown key, expected Q or R");
        continue;
      }
      if (table == "sensors") {
        ReadSensorKey(name, NumberAt(v, field), cfg.sensors);
        continue;
      }
      RobotSpec& r = cfg.robot;
      const double x = NumberAt(v, field);
      if (name == "g")
        r.g = x;
      else if (name == "m")
        r.m = x;
      else if (name == "R")
        r.R = x;
      else if (name == "M")
        r.M = x;
      else if (name == "H")
        r.H = x;
      else if (name == "L")
        r.L = x;
      else if (name == "Jw")
        r.Jw = x;
      else if (name == "Jpsi")
        r.Jpsi = x;
      else if (name == "Jm")
        r.Jm = x;
      else if (name == "Rm")
        r.Rm = x;
      else if (name == "Kb")
        r.Kb = x;
      else if (name == "Kt")
        r.Kt = x;
      else if (name == "n")
        r.n = x;
      else if (name == "fm")
        r.fm = x;
      else if (name == "fw")
        r.fw = x;
      else
        throw InputError(field,
                         "unknown key, expected one of g m R M H L Jw Jpsi Jm Rm Kb Kt n fm fw");
    }
  }
  cfg.robot.Resolve();  // validates every field, names the first bad one
  cfg.weights.Validate();
  cfg.sensors.Validate();
  return cfg;
}

TwrConfig LoadTwrConfig(const std::string& path, const TwrConfig& base) {
  return ParseTwrConfig(internal::ReadTextFile(path, "config"), path, base);
}

}  // namespace nfoc
