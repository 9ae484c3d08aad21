#include "common/control/internal_force_profile.hpp"

#include "common/math/se3.hpp"

#include <algorithm>
#include <cmath>

namespace coweld {

double internal_force_scale(const InternalForceProfile& p, double t) noexcept {
  if (t < p.grasp || t >= p.release) return 0.0;
  const double ramp = p.ramp_time > 0.0 ? p.ramp_time : 1e-9;
  const double up = std::clamp((t - p.grasp) / ramp, 0.0, 1.0);
  const double down = std::clamp((p.release - t) / ramp, 0.0, 1.0);
  double s = std::min(up, down);
  if (t >= p.weld_start && t <= p.weld_end && p.wave_frequency > 0.0) {
    // The variation fades in and out over one ramp time so the desired force never steps.
    const double window = std::clamp(std::min(t - p.weld_start, p.weld_end - t) / ramp, 0.0, 1.0);
    s *= 1.0 + window * p.wave_fraction * std::sin(2.0 * kPi * p.wave_frequency * (t - p.weld_start));
  }
  return s;
}

}  // namespace coweld
