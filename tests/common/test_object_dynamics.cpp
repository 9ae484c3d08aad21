// Required wrench at the centre of mass (Eq. 13) against a static closed form, hand-computed
// gyroscopic torques and finite differences of linear and angular momentum along a trajectory.
#include "common/control/object_dynamics.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace coweld {
namespace {

TEST(ObjectDynamics, StaticObjectNeedsItsWeight) {
  RigidBodyInertia body;
  body.mass = 1.7;
  body.inertia_body = Vec3(0.01, 0.02, 0.03).asDiagonal();
  BodyMotion motion;
  motion.rotation = rpy(0.4, -1.0, 2.0);
  const Vec6 h = required_wrench(body, motion, gravity_z_up());
  EXPECT_NEAR(h[0], 0.0, 1e-15);
  EXPECT_NEAR(h[1], 0.0, 1e-15);
  EXPECT_NEAR(h[2], 1.7 * 9.80665, 1e-12);  // f_m = -M g points up
  EXPECT_LT(h.tail<3>().norm(), 1e-15);
}

TEST(ObjectDynamics, GyroscopicTorqueByHand) {
  RigidBodyInertia body;
  body.mass = 0.0;
  body.inertia_body = Vec3(1.0, 2.0, 3.0).asDiagonal();
  BodyMotion motion;
  motion.angular_vel = Vec3(1.0, 1.0, 0.0);
  // R = I: I w = (1, 2, 0), w x I w = (0, 0, 1*2 - 1*1) = (0, 0, 1).
  Vec6 h = required_wrench(body, motion, Vec3::Zero());
  EXPECT_LT((h.tail<3>() - Vec3(0.0, 0.0, 1.0)).norm(), 1e-15);
  // R = Rz(90 deg): body x lies along world y, so I_w = diag(2, 1, 3), I_w w = (2, 1, 0),
  // w x I_w w = (0, 0, 1*1 - 1*2) = (0, 0, -1).
  motion.rotation = rot_z(kPi / 2.0);
  h = required_wrench(body, motion, Vec3::Zero());
  EXPECT_LT((h.tail<3>() - Vec3(0.0, 0.0, -1.0)).norm(), 1e-14);
  // Spin about a principal axis: no gyroscopic torque; angular acceleration adds I_w w_dot.
  motion.angular_vel = Vec3(0.0, 0.0, 5.0);
  motion.angular_acc = Vec3(1.0, 0.0, 0.0);  // world x = body -y after Rz(90): I = 2
  h = required_wrench(body, motion, Vec3::Zero());
  EXPECT_LT((h.tail<3>() - Vec3(2.0, 0.0, 0.0)).norm(), 1e-14);
}

// A smooth test trajectory with analytic velocities:
//   c(t) = (0.1 sin 2t, 0.05 t^2, -0.2 cos t)
//   R(t) = Rz(a(t)) Rx(b(t)), a = 0.7 t + 0.3 t^2, b = 0.5 sin 3t
//   w = a' z + Rz(a) b' x,  w_dot = a'' z + a' z x (Rz(a) b' x) + Rz(a) b'' x
struct Sample {
  Vec3 c, c_dot, c_ddot, w, w_dot;
  Mat3 r;
};

Sample sample(double t) {
  Sample s;
  s.c = Vec3(0.1 * std::sin(2 * t), 0.05 * t * t, -0.2 * std::cos(t));
  s.c_dot = Vec3(0.2 * std::cos(2 * t), 0.1 * t, 0.2 * std::sin(t));
  s.c_ddot = Vec3(-0.4 * std::sin(2 * t), 0.1, 0.2 * std::cos(t));
  const double a = 0.7 * t + 0.3 * t * t, ad = 0.7 + 0.6 * t, add = 0.6;
  const double b = 0.5 * std::sin(3 * t), bd = 1.5 * std::cos(3 * t), bdd = -4.5 * std::sin(3 * t);
  s.r = rot_z(a) * rot_x(b);
  const Vec3 x_rot = rot_z(a) * Vec3::UnitX();
  s.w = ad * Vec3::UnitZ() + bd * x_rot;
  s.w_dot = add * Vec3::UnitZ() + ad * Vec3::UnitZ().cross(bd * x_rot) + bdd * x_rot;
  return s;
}

TEST(ObjectDynamics, TrajectoryAngularVelocityIsConsistent) {
  // Guard on the test fixture itself: w from the analytic formula matches the rotation's
  // finite difference (R(t+h) R(t-h)^T = exp(2 h w)).
  for (double t = 0.0; t < 3.0; t += 0.37) {
    const double h = 1e-5;
    const Vec3 w_fd = log_so3(sample(t + h).r * sample(t - h).r.transpose()) / (2 * h);
    EXPECT_LT((w_fd - sample(t).w).norm(), 1e-8) << t;
    const Vec3 wd_fd = (sample(t + h).w - sample(t - h).w) / (2 * h);
    EXPECT_LT((wd_fd - sample(t).w_dot).norm(), 1e-7) << t;
  }
}

TEST(ObjectDynamics, MatchesMomentumRateByFiniteDifference) {
  RigidBodyInertia body;
  body.mass = 2.3;
  // A non-diagonal body inertia (positive definite).
  body.inertia_body << 0.05, 0.004, -0.002,  //
      0.004, 0.03, 0.001,                   //
      -0.002, 0.001, 0.02;
  const Vec3 g = gravity_z_up();
  auto linear_momentum = [&](double t) { return Vec3(body.mass * sample(t).c_dot); };
  auto angular_momentum = [&](double t) {
    const Sample s = sample(t);
    return Vec3(s.r * body.inertia_body * s.r.transpose() * s.w);
  };
  const double h = 1e-4;  // central differences: error ~ h^2 * third derivative ~ 1e-8
  for (double t = 0.0; t < 3.0; t += 0.29) {
    const Sample s = sample(t);
    BodyMotion m;
    m.rotation = s.r;
    m.linear_acc = s.c_ddot;
    m.angular_vel = s.w;
    m.angular_acc = s.w_dot;
    const Vec6 wrench = required_wrench(body, m, g);
    // Newton: dp/dt = f_m + M g (sum of robot forces plus gravity).
    const Vec3 dp = (linear_momentum(t + h) - linear_momentum(t - h)) / (2 * h);
    EXPECT_LT((wrench.head<3>() + body.mass * g - dp).norm(), 1e-6) << t;
    // Euler: dL/dt = n_m, L = I_w(t) w(t) about the centre of mass, world frame.
    const Vec3 dl = (angular_momentum(t + h) - angular_momentum(t - h)) / (2 * h);
    EXPECT_LT((wrench.tail<3>() - dl).norm(), 1e-7) << t;
  }
}

}  // namespace
}  // namespace coweld
