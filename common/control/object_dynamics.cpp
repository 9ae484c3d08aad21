#include "common/control/object_dynamics.hpp"

namespace coweld {

Mat3 world_inertia(const RigidBodyInertia& body, const Mat3& r_w_m) noexcept {
  return r_w_m * body.inertia_body * r_w_m.transpose();
}

Vec6 required_wrench(const RigidBodyInertia& body, const BodyMotion& motion,
                     const Vec3& gravity) noexcept {
  const Mat3 i_w = world_inertia(body, motion.rotation);
  const Vec3& w = motion.angular_vel;
  Vec6 h;
  h.head<3>() = body.mass * (motion.linear_acc - gravity);
  h.tail<3>() = i_w * motion.angular_acc + w.cross(i_w * w);
  return h;
}

}  // namespace coweld
