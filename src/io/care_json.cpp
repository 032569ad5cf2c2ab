#include "nfoc/io/care_json.hpp"

#include <optional>

#include "nfoc/io/json.hpp"
#include "nfoc/io/matrix_format.hpp"

namespace nfoc {

nlohmann::json CareSummaryJson(const CareSummary& s) {
  nlohmann::json j;
  j["status"] = ToString(s.status);
  j["method"] = ToString(s.origin);
  j["message"] = s.message;
  // Negative is the summary's "not computed".
  j["residual"] =
      NumberOrNull(s.relative_residual >= 0 ? std::optional(s.relative_residual) : std::nullopt);
  j["rcond"] = NumberOrNull(s.rcond >= 0 ? std::optional(s.rcond) : std::nullopt);
  nlohmann::json eig = s.IsUsable() ? nlohmann::json::array() : nlohmann::json(nullptr);
  if (s.IsUsable() && s.closed_loop_eigenvalues.allFinite())
    for (Eigen::Index i = 0; i < s.closed_loop_eigenvalues.size(); ++i)
      eig.push_back({s.closed_loop_eigenvalues(i).real(), s.closed_loop_eigenvalues(i).imag()});
  j["closed_loop_eigenvalues"] = eig;
  return j;
}

nlohmann::json CareSolutionJson(const CareSummary& s, const Eigen::MatrixXd& P,
                                const Eigen::MatrixXd& K) {
  nlohmann::json j = CareSummaryJson(s);
  j["P"] = s.IsUsable() ? MatrixJson(P) : nlohmann::json(nullptr);
  j["K"] = s.IsUsable() ? MatrixJson(K) : nlohmann::json(nullptr);
  return j;
}

std::string CareSolutionReport(const CareSummary& s, const Eigen::MatrixXd& P,
                               const Eigen::MatrixXd& K) {
  if (!s.IsUsable()) return "";
  return "P =\n" + FormatMatrixExact(P) + "K =\n" + FormatMatrixExact(K) + s.BriefReport() + "\n";
}

}  // namespace nfoc
