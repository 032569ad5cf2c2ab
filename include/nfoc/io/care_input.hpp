#pragma once
// A CARE problem as JSON: {"A": [[..]], "B": [[..]], "Q": [[..]], "R": [[..]]}, rows of numbers.
#include <string>

#include <Eigen/Core>

namespace nfoc {

struct CareProblem {
  Eigen::MatrixXd A, B, Q, R;
};

/// @throws InputError naming the key and entry for malformed JSON, a missing or repeated key,
/// ragged rows, a non-number, a number beyond double range (1e400), inconsistent sizes, Q not
/// symmetric (it may be indefinite), or an R that the solver cannot invert (RequireInvertibleR).
/// Non-finite values cannot be written in JSON; huge finite ones are passed through to the solver,
/// which reports them.
CareProblem ParseCareProblem(const std::string& text, const std::string& origin);
CareProblem LoadCareProblem(const std::string& path);

}  // namespace nfoc
