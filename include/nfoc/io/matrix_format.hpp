#pragma once
// Matrices as the reports print them: one bracketed row a line.
#include <string>

#include <Eigen/Core>

namespace nfoc {

/// Returns one line per row of @p M, "<indent>[m00, m01, ...]\n", each entry fixed-point with
/// @p decimals decimals; "" for a matrix with no rows.
std::string FormatMatrix(const Eigen::MatrixXd& M, int decimals, const std::string& indent = "  ");

/// The same with each entry in the shortest form that reads back as the same double, so the
/// matrix printed is the one whose residual a report gives.
std::string FormatMatrixExact(const Eigen::MatrixXd& M, const std::string& indent = "  ");

}  // namespace nfoc
