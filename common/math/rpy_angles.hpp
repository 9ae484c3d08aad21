#pragma once
// The inverse of se3.hpp rpy(): roll-pitch-yaw angles of a rotation, for writing poses back in
// the cell file's `rpy_deg` form (e.g. a calibrated base).
#include "common/math/se3.hpp"

#include <algorithm>
#include <cmath>

namespace coweld {

/// [roll, pitch, yaw] with R = rpy(roll, pitch, yaw), pitch in [-pi/2, pi/2] (at +-pi/2 the
/// angles are not unique: roll takes all of the turn and yaw is 0).
inline Vec3 rpy_angles(const Mat3& r) noexcept {
  const double pitch = std::asin(std::clamp(-r(2, 0), -1.0, 1.0));
  if (std::abs(r(2, 0)) > 1.0 - 1e-12) return {std::atan2(-r(2, 0) * r(0, 1), r(1, 1)), pitch, 0.0};
  return {std::atan2(r(2, 1), r(2, 2)), pitch, std::atan2(r(1, 0), r(0, 0))};
}

}  // namespace coweld
