#include "host/plan/time_law.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace coweld {
namespace {

bool positive_finite(double x) { return std::isfinite(x) && x > 0.0; }

// Highest peak speed a rest-to-rest S-curve of length L can reach with a and j (no v limit):
// the speed whose acceleration plus deceleration distance v * Ta(v) is exactly L.
double reachable_peak_speed(double len, double a, double j) {
  // Trapezoidal acceleration (a reached): v^2 / a + v a / j = L.
  const double v = 0.5 * a * (-a / j + std::sqrt(a * a / (j * j) + 4.0 * len / a));
  if (v * j >= a * a) return v;
  // Triangular acceleration (a not reached): 2 v sqrt(v / j) = L.
  return std::pow(0.5 * len * std::sqrt(j), 2.0 / 3.0);
}

}  // namespace

TimeLawKind parse_time_law(std::string_view name) {
  if (name == "uniform-theta") return TimeLawKind::kUniformTheta;
  if (name == "constant-travel-speed") return TimeLawKind::kConstantTravelSpeed;
  throw std::invalid_argument("time law must be 'uniform-theta' or 'constant-travel-speed', not '" +
                              std::string(name) + "'");
}

std::string_view to_string(TimeLawKind k) noexcept {
  return k == TimeLawKind::kUniformTheta ? "uniform-theta" : "constant-travel-speed";
}

SCurve::SCurve(double length, const SCurveLimits& limits) : length_(length), limits_(limits) {
  if (!std::isfinite(length) || length < 0.0) {
    throw std::invalid_argument("SCurve: path length must be finite and >= 0, got " + std::to_string(length));
  }
  if (!positive_finite(limits.v_max) || !positive_finite(limits.a_max) || !positive_finite(limits.j_max)) {
    throw std::invalid_argument("SCurve: v_max, a_max, j_max must be finite and > 0 (got " +
                                std::to_string(limits.v_max) + ", " + std::to_string(limits.a_max) + ", " +
                                std::to_string(limits.j_max) + ")");
  }
  if (length == 0.0) return;
  const double a = limits.a_max;
  const double j = limits.j_max;
  const double v = std::min(limits.v_max, reachable_peak_speed(length, a, j));
  if (v * j >= a * a) {
    tj_ = a / j;
    tca_ = v / a - a / j;
  } else {
    tj_ = std::sqrt(v / j);
    tca_ = 0.0;
  }
  v_peak_ = v;
  a_peak_ = j * tj_;
  const double ta = 2.0 * tj_ + tca_;
  tv_ = std::max(0.0, (length - v * ta) / v);
  duration_ = 2.0 * ta + tv_;

  const double ap = a_peak_;
  p1_ = {j * tj_ * tj_ * tj_ / 6.0, 0.5 * j * tj_ * tj_, ap, j};
  p2_ = {p1_.s + p1_.ds * tca_ + 0.5 * ap * tca_ * tca_, p1_.ds + ap * tca_, ap, 0.0};
  p3_ = {p2_.s + p2_.ds * tj_ + 0.5 * ap * tj_ * tj_ - j * tj_ * tj_ * tj_ / 6.0, v_peak_, 0.0, 0.0};
}

SCurve SCurve::with_duration(double length, double duration, double a_max, double j_max) {
  if (!positive_finite(length) || !positive_finite(duration)) {
    throw std::invalid_argument("SCurve::with_duration: length and duration must be finite and > 0");
  }
  const double v_top = reachable_peak_speed(length, a_max, j_max);
  const SCurve fastest(length, {v_top, a_max, j_max});
  if (duration < fastest.duration() * (1.0 - 1e-12)) {
    throw std::invalid_argument("SCurve::with_duration: " + std::to_string(duration) +
                                " s is shorter than the " + std::to_string(fastest.duration()) +
                                " s the acceleration and jerk limits allow for length " +
                                std::to_string(length));
  }
  if (duration <= fastest.duration()) return fastest.stretched(std::max(duration, fastest.duration()));
  // Duration decreases strictly with the cruise speed; duration(L / T) > T >= duration(v_top).
  double lo = length / duration;
  double hi = v_top;
  for (int it = 0; it < 200 && hi - lo > 1e-15 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (SCurve(length, {mid, a_max, j_max}).duration() > duration) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return SCurve(length, {hi, a_max, j_max}).stretched(duration);
}

SCurve SCurve::stretched(double new_duration) const {
  if (!(new_duration >= duration() * (1.0 - 1e-12)) || !std::isfinite(new_duration)) {
    throw std::invalid_argument("SCurve::stretched: " + std::to_string(new_duration) +
                                " s is shorter than the curve's " + std::to_string(duration()) + " s");
  }
  SCurve c = *this;
  if (duration_ > 0.0) c.scale_ = std::max(1.0, new_duration / duration_);
  return c;
}

PathState SCurve::accel_half(double t) const noexcept {
  const double j = limits_.j_max;
  auto advance = [](const PathState& p, double jerk, double tau) {
    return PathState{p.s + p.ds * tau + 0.5 * p.dds * tau * tau + jerk * tau * tau * tau / 6.0,
                     p.ds + p.dds * tau + 0.5 * jerk * tau * tau, p.dds + jerk * tau, jerk};
  };
  if (t <= tj_) return advance(PathState{}, j, t);
  if (t <= tj_ + tca_) return advance(p1_, 0.0, t - tj_);
  const double ta = 2.0 * tj_ + tca_;
  if (t <= ta) return advance(p2_, -j, t - tj_ - tca_);
  return PathState{p3_.s + v_peak_ * (t - ta), v_peak_, 0.0, 0.0};
}

PathState SCurve::at_unscaled(double t) const noexcept {
  if (duration_ <= 0.0) return PathState{};
  t = std::clamp(t, 0.0, duration_);
  if (t <= 0.5 * duration_) return accel_half(t);
  // Mirror image: s(t) = L - s(T - t), so the stop is exact and as smooth as the start.
  const PathState m = accel_half(duration_ - t);
  return PathState{length_ - m.s, m.ds, -m.dds, m.ddds};
}

PathState SCurve::at(double t) const noexcept {
  PathState p = at_unscaled(t / scale_);
  p.ds /= scale_;
  p.dds /= scale_ * scale_;
  p.ddds /= scale_ * scale_ * scale_;
  return p;
}

}  // namespace coweld
