#pragma once
// The axis of a sweep grid (basin maps, controllability maps): evenly spaced, or log-spaced and
// mirrored about zero for quantities that span decades of both signs.
#include <cstddef>
#include <string_view>
#include <vector>

#include "nfoc/error.hpp"

namespace nfoc {

/// Largest point count of one axis: enough for any figure, small enough that a typo cannot ask
/// for gigabytes.
constexpr std::size_t kMaxGridAxisCount = 100000;

/// One axis of a map grid.
struct GridAxis {
  enum class Spacing {
    kLinear,        ///< count values lo, ..., hi evenly spaced (count == 1: the single value lo)
    kLogSymmetric,  ///< 2 count values -hi, ..., -lo, lo, ..., hi: magnitudes evenly spaced in
                    ///< log10 from lo to hi (0 < lo < hi), mirrored to negative values
  };
  double lo = 0.0;
  double hi = 0.0;
  std::size_t count = 1;
  Spacing spacing = Spacing::kLinear;

  static GridAxis Linear(double lo, double hi, std::size_t count);
  static GridAxis LogSymmetric(double lo, double hi, std::size_t count);
  /// A cross-section: the axis held at one value.
  static GridAxis Fixed(double value);

  bool fixed() const { return spacing == Spacing::kLinear && count == 1; }
  /// The grid values, ascending.
  std::vector<double> Values() const;
  /// Finite bounds, count >= 2 and lo < hi (a fixed axis: finite lo); log-symmetric also lo > 0.
  /// The first of these the axis breaks, reported under @p field (empty when none).
  FieldError Check(std::string_view field) const;
  /// @throws InputError(field, ...) for what Check reports.
  void Validate(std::string_view field) const;
};

/// Parses "A:B:N" (two finite numbers, an integer N >= 2, A < B; log-symmetric also A > 0).
/// @throws InputError(field, ...) saying what is wrong.
GridAxis ParseGridAxis(std::string_view text, std::string_view field, GridAxis::Spacing spacing);

}  // namespace nfoc
