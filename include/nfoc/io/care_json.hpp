#pragma once
// A CARE's result as `nfoc care` prints it, with --json and without: the CLI prints these, and
// other commands nest CareSummaryJson under "care", so every command shows a solve the same way.
#include <string>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "nfoc/riccati/care.hpp"

namespace nfoc {

/// Returns {"status", "method" (ToString(s.origin)), "message", "residual" (null when not
/// computed), "rcond" (null when not computed), "closed_loop_eigenvalues"}. The eigenvalues are
/// [re, im] pairs when the solve succeeded; null when it did not (even a rejected P's eigenvalues,
/// kInaccurate, would describe a closed loop the output does not give, and a failed solve's
/// vector may never have been written); an empty array when they were not computed (the warm and
/// multiprecision paths leave them NaN).
nlohmann::json CareSummaryJson(const CareSummary& s);

/// Returns CareSummaryJson(@p s) with "P" and "K" (MatrixJson), both null unless s.IsUsable():
/// the object `nfoc care --json` prints.
nlohmann::json CareSolutionJson(const CareSummary& s, const Eigen::MatrixXd& P,
                                const Eigen::MatrixXd& K);

/// Returns "P =\n" FormatMatrixExact(P) "K =\n" FormatMatrixExact(K) s.BriefReport() "\n" when
/// s.IsUsable() (round-trip digits: the P printed is the P whose residual is reported), and ""
/// otherwise (a failed solve has only its BriefReport to say).
std::string CareSolutionReport(const CareSummary& s, const Eigen::MatrixXd& P,
                               const Eigen::MatrixXd& K);

}  // namespace nfoc
