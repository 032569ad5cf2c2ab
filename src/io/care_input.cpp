#include "nfoc/io/care_input.hpp"

#include <algorithm>
#include <set>
#include <string_view>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "nfoc/error.hpp"
#include "nfoc/riccati/care.hpp"
#include "text_file.hpp"

namespace nfoc {
namespace {

constexpr Eigen::Index kMaxDim = 200;  // beyond this the dense Schur method is the wrong tool

// Follows the parser so that an error thrown mid-parse (a number beyond double range, a syntax
// error) can name the entry it was in, e.g. "A[1][0]", and catches repeated top-level keys,
// which nlohmann-json would otherwise resolve silently to the last one.
class PathTracker {
 public:
  bool operator()(int /*depth*/, nlohmann::json::parse_event_t event, nlohmann::json& parsed) {
    using E = nlohmann::json::parse_event_t;
    switch (event) {
      case E::object_start:
        stack_.push_back({false, 0, {}});
        break;
      case E::array_start:
        stack_.push_back({true, 0, {}});
        break;
      case E::key:
        if (!stack_.empty()) stack_.back().key = parsed.get<std::string>();
        if (stack_.size() == 1 && !top_keys_.insert(stack_.back().key).second && duplicate_.empty())
          duplicate_ = stack_.back().key;
        break;
      case E::object_end:
      case E::array_end:
        if (!stack_.empty()) stack_.pop_back();
        ElementDone();
        break;
      case E::value:
        ElementDone();
        break;
    }
    return true;
  }

  std::string Where() const {
    std::string out;
    for (const Frame& f : stack_) {
      if (f.array)
        out += fmt::format("[{}]", f.index);
      else if (!f.key.empty())
        out += out.empty() ? f.key : "." + f.key;
    }
    return out;
  }
  const std::string& duplicate() const { return duplicate_; }

 private:
  struct Frame {
    bool array;
    long index;       // arrays: the element being parsed
    std::string key;  // objects: the last key read
  };
  void ElementDone() {
    if (!stack_.empty() && stack_.back().array) ++stack_.back().index;
  }
  std::vector<Frame> stack_;
  std::set<std::string> top_keys_;
  std::string duplicate_;
};

// nlohmann's what() is "[json.exception.kind.id] text"; the bracket says nothing to a user.
std::string_view Describe(const nlohmann::json::exception& e) {
  std::string_view what = e.what();
  if (const auto pos = what.find("] "); pos != std::string_view::npos) what.remove_prefix(pos + 2);
  return what;
}

Eigen::MatrixXd MatrixAt(const nlohmann::json& root, const char* key) {
  if (!root.contains(key)) throw InputError(key, "missing (expected an array of rows)");
  const nlohmann::json& rows = root.at(key);
  if (!rows.is_array() || rows.empty()) throw InputError(key, "expected a non-empty array of rows");
  const auto nr = static_cast<Eigen::Index>(rows.size());
  if (nr > kMaxDim)
    throw InputError(key, fmt::format("has {} rows, at most {} allowed", nr, kMaxDim));
  if (!rows[0].is_array() || rows[0].empty())
    throw InputError(fmt::format("{}[0]", key), "expected a non-empty array of numbers");
  const auto nc = static_cast<Eigen::Index>(rows[0].size());
  if (nc > kMaxDim)
    throw InputError(key, fmt::format("has {} columns, at most {} allowed", nc, kMaxDim));
  Eigen::MatrixXd M(nr, nc);
  for (Eigen::Index i = 0; i < nr; ++i) {
    const auto& row = rows[static_cast<size_t>(i)];
    if (!row.is_array() || static_cast<Eigen::Index>(row.size()) != nc)
      throw InputError(fmt::format("{}[{}]", key, i),
                       fmt::format("expected an array of {} numbers like row 0", nc));
    for (Eigen::Index j = 0; j < nc; ++j) {
      const auto& v = row[static_cast<size_t>(j)];
      if (!v.is_number())
        throw InputError(fmt::format("{}[{}][{}]", key, i, j),
                         fmt::format("expected a number, got {}", v.type_name()));
      M(i, j) = v.get<double>();
    }
  }
  return M;
}

// The solver's own symmetry test (care.cpp): relative to the Frobenius norm.
void RequireSymmetric(const char* key, const Eigen::MatrixXd& X) {
  if ((X - X.transpose()).norm() <= 1e-12 * std::max(1.0, X.norm())) return;
  Eigen::Index i = 0, j = 0;
  (X - X.transpose()).cwiseAbs().maxCoeff(&i, &j);
  throw InputError(key, fmt::format("must be symmetric, but {0}[{1}][{2}] = {3} and "
                                    "{0}[{2}][{1}] = {4}",
                                    key, i, j, X(i, j), X(j, i)));
}

}  // namespace

CareProblem ParseCareProblem(const std::string& text, const std::string& origin) {
  nlohmann::json root;
  PathTracker path;
  try {
    root = nlohmann::json::parse(text, std::ref(path));
  } catch (const nlohmann::json::parse_error& e) {
    const std::string where = path.Where();
    throw InputError(origin, fmt::format("malformed JSON at byte {}{}: {}", e.byte,
                                         where.empty() ? "" : " (in " + where + ")", Describe(e)));
  } catch (const nlohmann::json::exception& e) {
    // 1e400 and the like: out_of_range 406, thrown while the number is read.
    const std::string where = path.Where();
    throw InputError(where.empty() ? origin : where,
                     fmt::format("{} (beyond the range of a double)", Describe(e)));
  }
  if (!root.is_object()) throw InputError(origin, "expected a JSON object with keys A, B, Q, R");
  if (!path.duplicate().empty()) throw InputError(path.duplicate(), "given more than once");
  for (const auto& item : root.items()) {
    const std::string& k = item.key();
    if (k != "A" && k != "B" && k != "Q" && k != "R")
      throw InputError(k, "unknown key, expected A, B, Q or R");
  }
  CareProblem p{MatrixAt(root, "A"), MatrixAt(root, "B"), MatrixAt(root, "Q"), MatrixAt(root, "R")};
  const Eigen::Index n = p.A.rows(), m = p.B.cols();
  if (p.A.cols() != n)
    throw InputError("A", fmt::format("must be square, got {}x{}", n, p.A.cols()));
  if (p.B.rows() != n)
    throw InputError("B", fmt::format("must have {} rows like A, got {}", n, p.B.rows()));
  internal::RequireSize("Q", p.Q, n, n);
  internal::RequireSize("R", p.R, m, m);

  // Q and R symmetric, R positive definite and invertible; Q may be indefinite (H-infinity
  // problems, or a PSD Q with eigenvalues made slightly negative by rounding): whether a
  // stabilising solution exists is the solver's to decide, and it says so with a status.
  RequireSymmetric("Q", p.Q);
  RequireSymmetric("R", p.R);
  // The solver's own check, so "accepted here" and "accepted there" agree.
  RequireInvertibleR(p.R);
  return p;
}

CareProblem LoadCareProblem(const std::string& path) {
  return ParseCareProblem(internal::ReadTextFile(path, "input"), path);
}

}  // namespace nfoc
