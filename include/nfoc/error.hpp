#pragma once
// Two error channels, as DEVELOPERS.md asks:
//  - InputError: the caller gave something malformed or unphysical. Thrown at the boundary with a
//    message that names the field; the command line turns it into exit code 2.
//  - Numerical failures (no stabilising Riccati solution, a diverging run) are never thrown: they
//    are typed results (CareStatus, RunStatus) the caller can act on.
//
// The options contract (after Ceres' Solver::Options): every Options struct has
//   bool IsValid(std::string* why) const;  // false, and "field: what was expected" in *why
//   void Validate() const;                 // the throwing form, at the boundary: InputError
//                                          // (field, what), whose what() is the same text
// Both come from one check that returns the first FieldError it finds.
#include <cstddef>
#include <initializer_list>
#include <stdexcept>
#include <string>
#include <string_view>

#include <Eigen/Core>

namespace nfoc {

class InputError : public std::invalid_argument {
 public:
  InputError(std::string_view field, std::string_view what);
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

/// The first constraint an options struct breaks: the field it names and what was expected of
/// it, the two parts of the InputError its Validate() throws. An empty field: none is broken.
struct FieldError {
  std::string field;
  std::string what;
  explicit operator bool() const { return !field.empty(); }
};

namespace internal {

// The checks behind the Require* functions below, returning what they would throw.
FieldError CheckFinite(std::string_view field, double value);
FieldError CheckPositive(std::string_view field, double value);
FieldError CheckNonNegative(std::string_view field, double value);

/// IsValid's tail: true when `e` names no field; otherwise false, and "field: what" in *why
/// (when why is given).
bool ReportValid(const FieldError& e, std::string* why);
/// Validate's tail: throws InputError(e.field, e.what) when `e` names a field.
void ThrowIfInvalid(const FieldError& e);
/// A nested struct's IsValid as a FieldError: its "field: what" split at the first ": " (field
/// names never contain one).
FieldError SplitWhy(const std::string& why);
template <class Options>
FieldError FirstError(const Options& options) {
  std::string why;
  return options.IsValid(&why) ? FieldError{} : SplitWhy(why);
}
/// For a nested struct that has only a throwing Validate(): the InputError it throws, caught.
template <class Check>
FieldError Caught(Check&& check) {
  try {
    check();
    return {};
  } catch (const InputError& e) {
    return {e.field(), std::string(e.what()).substr(e.field().size() + 2)};
  }
}

/// Inverts an enum's ToString over @p all, which lists every enumerator. @throws
/// InputError(field, "unknown name 'x', expected a, b or c") for a name none of them has.
template <class E>
E ParseName(std::string_view name, std::string_view field, std::initializer_list<E> all) {
  for (E e : all)
    if (name == ToString(e)) return e;
  std::string expected;
  std::size_t i = 0;
  for (E e : all) {
    expected += i == 0 ? "" : (i + 1 == all.size() ? " or " : ", ");
    expected += ToString(e);
    ++i;
  }
  throw InputError(field, "unknown name '" + std::string(name) + "', expected " + expected);
}

void RequireFinite(std::string_view field, double value);
void RequirePositive(std::string_view field, double value);
void RequireNonNegative(std::string_view field, double value);
void RequireSize(std::string_view field, const Eigen::Ref<const Eigen::MatrixXd>& m,
                 Eigen::Index rows, Eigen::Index cols);
void RequireAllFinite(std::string_view field, const Eigen::Ref<const Eigen::MatrixXd>& m);

}  // namespace internal
}  // namespace nfoc
