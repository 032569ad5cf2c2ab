#pragma once
// The JSON building blocks every result's JSON is made of (io/care_json.hpp, twr/sweep_json.hpp,
// the robot's reports): numbers that may be absent, and Eigen matrices as arrays of rows.
#include <optional>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace nfoc {

/// Returns @p v as a JSON number, or null when absent or not finite: never a NaN printed as if it
/// were a result.
nlohmann::json NumberOrNull(std::optional<double> v);

/// Returns @p M as an array of rows, each an array of numbers: [[m00, m01, ...], ...]; an empty
/// array for a matrix with no rows. Entries are written as they are (nlohmann-json prints a
/// non-finite double as null).
nlohmann::json MatrixJson(const Eigen::MatrixXd& M);

/// Returns @p v as an array of numbers: [v0, v1, ...].
nlohmann::json VectorJson(const Eigen::VectorXd& v);

}  // namespace nfoc
