#include "nfoc/io/matrix_format.hpp"

#include <fmt/format.h>

namespace nfoc {

std::string FormatMatrix(const Eigen::MatrixXd& M, int decimals, const std::string& indent) {
  std::string out;
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    out += indent + "[";
    for (Eigen::Index j = 0; j < M.cols(); ++j)
      out += fmt::format("{}{:.{}f}", j ? ", " : "", M(i, j), decimals);
    out += "]\n";
  }
  return out;
}

std::string FormatMatrixExact(const Eigen::MatrixXd& M, const std::string& indent) {
  std::string out;
  for (Eigen::Index i = 0; i < M.rows(); ++i) {
    out += indent + "[";
    for (Eigen::Index j = 0; j < M.cols(); ++j) out += fmt::format("{}{}", j ? ", " : "", M(i, j));
    out += "]\n";
  }
  return out;
}

}  // namespace nfoc
