#pragma once
// Time laws along a path (object_trajectory.hpp uses them): a jerk-limited, rest-to-rest,
// symmetric 7-segment S-curve s(t) over a path of given length, with |s_dot| <= v_max,
// |s_ddot| <= a_max and |jerk| <= j_max. The path variable is theta - theta0 (rad) for
// `uniform-theta` and the seam arc length (m) for `constant-travel-speed`; the limits are in
// the same units (rad/s, rad/s^2, rad/s^3 or m/s, m/s^2, m/s^3).
//
// Profile: jerk +j, 0, -j (accelerate), cruise, -j, 0, +j (decelerate), both halves mirror
// images, so s(T) = length exactly and the stop is as smooth as the start. If v_max cannot be
// reached on a short path, the peak speed is lowered (closed form); if a_max cannot be reached
// before v_max, the constant-acceleration phases vanish.

#include <string_view>

namespace coweld {

enum class TimeLawKind { kUniformTheta, kConstantTravelSpeed };

/// "uniform-theta" | "constant-travel-speed"; throws std::invalid_argument otherwise.
TimeLawKind parse_time_law(std::string_view name);
std::string_view to_string(TimeLawKind k) noexcept;

struct SCurveLimits {
  double v_max = 0.0;
  double a_max = 0.0;
  double j_max = 0.0;
};

/// Path position and its first three time derivatives.
struct PathState {
  double s = 0.0;
  double ds = 0.0;
  double dds = 0.0;
  double ddds = 0.0;
};

class SCurve {
 public:
  /// length >= 0, limits > 0 and finite; throws std::invalid_argument otherwise.
  SCurve(double length, const SCurveLimits& limits);

  /// The S-curve of `length` that lasts exactly `duration` with the given a_max and j_max
  /// (the paper's weld time, uniform-theta). Finds the cruise speed by bisection. Throws
  /// std::invalid_argument if even an unlimited cruise speed needs longer than `duration`.
  static SCurve with_duration(double length, double duration, double a_max, double j_max);

  /// The same curve played slower (t -> t * duration() / new_duration), so that it lasts
  /// new_duration >= duration(); speeds, accelerations and jerks only shrink. Used to end the
  /// motion on a controller tick. Throws if new_duration < duration() (beyond rounding).
  SCurve stretched(double new_duration) const;

  double length() const noexcept { return length_; }
  double duration() const noexcept { return duration_ * scale_; }
  /// Peak speed actually reached (<= v_max), after any stretch.
  double peak_speed() const noexcept { return v_peak_ / scale_; }
  /// Peak acceleration actually reached (<= a_max), after any stretch.
  double peak_accel() const noexcept { return a_peak_ / (scale_ * scale_); }
  const SCurveLimits& limits() const noexcept { return limits_; }

  /// State at time t; t is clamped to [0, duration()].
  PathState at(double t) const noexcept;

 private:
  PathState at_unscaled(double t) const noexcept;
  PathState accel_half(double t) const noexcept;  // 0 <= t <= duration_ / 2

  double length_ = 0.0;
  SCurveLimits limits_;
  double tj_ = 0.0;     // duration of each constant-jerk phase
  double tca_ = 0.0;    // duration of each constant-acceleration phase
  double tv_ = 0.0;     // cruise duration
  double v_peak_ = 0.0;
  double a_peak_ = 0.0;
  double duration_ = 0.0;  // unscaled
  double scale_ = 1.0;     // time stretch factor >= 1
  PathState p1_, p2_, p3_;  // states at the ends of the three acceleration phases
};

}  // namespace coweld
