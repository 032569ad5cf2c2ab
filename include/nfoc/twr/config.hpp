#pragma once
// A user's robot and weights from a TOML file. Any key left out keeps the base set's value.
//   [robot]    g m R M H L Jw Jpsi Jm Rm Kb Kt n fm fw   (SI, as in ../shared/spec/parameters.md)
//   [weights]  Q = [5 numbers], R = [2 numbers]          (diagonals)
//   [sensors]  gyro_range_deg_s gyro_resolution_deg_s gyro_bias_deg_s
//              gyro_bias_walk_deg_s_sqrt_s gyro_noise_deg_s encoder_counts_per_turn
//              battery_V duty_resolution_percent dead_band_percent   (Ev3SensorParams)
#include <string>

#include "nfoc/twr/controllers.hpp"
#include "nfoc/twr/ev3_sensors.hpp"
#include "nfoc/twr/parameters.hpp"

namespace nfoc {

struct TwrConfig {
  RobotSpec robot = Ev3Spec();
  TwrWeights weights;
  Ev3SensorParams sensors;  ///< used by --sensors ev3 only
};

/// Reads @p path on top of @p base. @throws InputError with a one-line message naming the file
/// and the field (unreadable file, TOML syntax error, unknown table or key, wrong type, wrong
/// length, non-finite or unphysical value).
TwrConfig LoadTwrConfig(const std::string& path, const TwrConfig& base);

/// The same from TOML text (@p origin names it in messages).
TwrConfig ParseTwrConfig(const std::string& text, const std::string& origin, const TwrConfig& base);

}  // namespace nfoc
