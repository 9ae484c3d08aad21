#pragma once
// Wrench the transfer robots must apply to the object at its centre of mass so that it follows
// a given motion (paper Eq. 13, Newton-Euler). RT-safe: noexcept, allocation-free.
//   f_m = M c_ddot - M g
//   n_m = I_w w_dot + w x I_w w,   I_w = R_w_m I_m R_w_m^T
// c_ddot, w, w_dot and g are world-frame; I_m is the inertia about the centre of mass in the
// body frame m, so I_w follows the object's rotation (the paper leaves the frame implicit).
// The result is h_m = [f_m; n_m], the input of distribute() (grip_matrix.hpp).

#include "common/math/se3.hpp"

namespace coweld {

inline constexpr double kStandardGravity = 9.80665;  // m/s^2

/// World gravity for a z-up world.
inline Vec3 gravity_z_up() noexcept { return Vec3(0.0, 0.0, -kStandardGravity); }

/// Mass (kg) and inertia about the centre of mass in the body frame (kg m^2).
struct RigidBodyInertia {
  double mass = 0.0;
  Mat3 inertia_body = Mat3::Zero();
};

/// Motion of the centre-of-mass frame m, all vectors in the world frame.
struct BodyMotion {
  Mat3 rotation = Mat3::Identity();       // R_w_m
  Vec3 linear_acc = Vec3::Zero();         // c_ddot (m/s^2)
  Vec3 angular_vel = Vec3::Zero();        // w (rad/s)
  Vec3 angular_acc = Vec3::Zero();        // w_dot (rad/s^2)
};

/// World-frame inertia R I_m R^T.
Mat3 world_inertia(const RigidBodyInertia& body, const Mat3& r_w_m) noexcept;

/// h_m = [f_m; n_m] of Eq. 13.
Vec6 required_wrench(const RigidBodyInertia& body, const BodyMotion& motion,
                     const Vec3& gravity) noexcept;

}  // namespace coweld
