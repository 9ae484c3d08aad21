#include "firmware/control/path_follower.hpp"

#include <algorithm>
#include <cmath>

namespace coweld::fw {

void advance_path(PathState& p, double last, double rate_step) noexcept {
  const double d = std::clamp(p.target_rate - p.rate, -rate_step, rate_step);
  p.rate = std::max(0.0, p.rate + d);
  p.s = std::clamp(p.s + p.rate, 0.0, std::max(0.0, last));
  if (p.s >= last) p.rate = 0.0;
}

namespace {

struct Bracket {
  std::uint64_t i = 0;
  std::uint64_t j = 0;
  double f = 0.0;
};

Bracket bracket(const JobView& job, double s) noexcept {
  const std::uint64_t n = job.sample_count();
  Bracket b;
  if (n == 0 || !(s > 0.0)) return b;
  const double last = static_cast<double>(n - 1);
  if (s >= last) {
    b.i = b.j = n - 1;
    return b;
  }
  b.i = static_cast<std::uint64_t>(s);
  b.j = b.i + 1;
  b.f = s - static_cast<double>(b.i);
  return b;
}

}  // namespace

Joints interpolate_joints(const JobView& job, double s, std::uint32_t robot) noexcept {
  const Bracket b = bracket(job, s);
  const Joints qi = job.robot_sample(b.i, robot).q;
  if (b.i == b.j) return qi;
  return qi + b.f * (job.robot_sample(b.j, robot).q - qi);
}

void interpolate_setpoint(const JobView& job, double s, double rate, PipelineSetpoint& sp) noexcept {
  const Bracket b = bracket(job, s);
  const JobObjectState oi = job.object_state(b.i);
  const JobObjectState oj = b.i == b.j ? oi : job.object_state(b.j);
  const Vec3 p = oi.pose.position + b.f * (oj.pose.position - oi.pose.position);
  const Quat q = oi.pose.rotation.slerp(b.f, oj.pose.rotation).normalized();
  sp.t_wo = make_pose(q, p);
  sp.com_velocity = rate * (oi.velocity + b.f * (oj.velocity - oi.velocity));
  sp.com_acceleration = rate * rate * (oi.acceleration + b.f * (oj.acceleration - oi.acceleration));
  const std::uint32_t nr = std::min<std::uint32_t>(job.robot_count(), static_cast<std::uint32_t>(sp.q_plan.size()));
  for (std::uint32_t r = 0; r < nr; ++r) {
    const Joints qi = job.robot_sample(b.i, r).q;
    sp.q_plan[r] = b.i == b.j ? qi : Joints(qi + b.f * (job.robot_sample(b.j, r).q - qi));
  }
}

}  // namespace coweld::fw
