#include "common/control/object_pose_estimate.hpp"

#include <cmath>

namespace coweld {

bool grasp_stiffness_valid(const Vec6& stiffness) noexcept {
  for (int i = 0; i < 6; ++i) {
    if (!(stiffness[i] > 0.0) || !std::isfinite(stiffness[i])) return false;
  }
  return true;
}

Pose grasp_deflection(const Vec6& wrench_tcp, const Vec6& stiffness) noexcept {
  const Vec3 dp = wrench_tcp.head<3>().cwiseQuotient(stiffness.head<3>());
  const Vec3 dth = wrench_tcp.tail<3>().cwiseQuotient(stiffness.tail<3>());
  // The TCP sits at rest * [exp(dth), dp]; undo that.
  return make_pose(exp_so3(-dth), -dp);
}

Pose object_pose_estimate(const Pose& t_w_tcp, const Vec6& wrench_tcp, const Vec6& stiffness,
                          const Pose& t_o_grip) noexcept {
  return t_w_tcp * grasp_deflection(wrench_tcp, stiffness) * t_o_grip.inverse();
}

void low_pass_pose(const Pose& measured, double alpha, Pose& filtered) noexcept {
  const Mat3 r = exp_so3(alpha * log_so3(measured.linear() * filtered.linear().transpose())) * filtered.linear();
  const Vec3 p = filtered.translation() + alpha * (measured.translation() - filtered.translation());
  filtered = make_pose(r, p);
}

}  // namespace coweld
