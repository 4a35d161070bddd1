// Angle wrapping: the one convention every layer uses.
#pragma once

#include <cmath>
#include <numbers>

namespace tbe {

// a wrapped into (-pi, pi]: the IEEE remainder by a full turn, -pi taken as pi.
[[nodiscard]] inline double wrap_angle(double a) {
  a = std::remainder(a, 2.0 * std::numbers::pi);
  return a == -std::numbers::pi ? std::numbers::pi : a;
}

// a wrapped into [-pi/2, pi/2]: the difference of two yaws of a box, which looks the same
// turned by half a turn.
[[nodiscard]] inline double wrap_half_turn(double a) {
  return std::remainder(a, std::numbers::pi);
}

}  // namespace tbe
