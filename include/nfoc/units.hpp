#pragma once
// SI and radians inside the library; degrees only where the paper uses them, at interfaces.

namespace nfoc {

constexpr double kDegToRad = 0.017453292519943295;
constexpr double kRadToDeg = 57.29577951308232;

}  // namespace nfoc
