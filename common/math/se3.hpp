#pragma once
// SE(3) helpers on Eigen fixed-size types. Header-only, allocation-free, RT-safe.
// Conventions: a pose T_a_b (read "b in a") maps coordinates in frame b to frame a;
// quaternions are printed and stored as (w, x, y, z); twists and wrenches are [linear; angular].

#include <Eigen/Core>
#include <Eigen/Geometry>

#include <cmath>

namespace coweld {

using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat3 = Eigen::Matrix3d;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Quat = Eigen::Quaterniond;
using Pose = Eigen::Isometry3d;

inline constexpr double kPi = 3.14159265358979323846;

constexpr double deg2rad(double deg) noexcept { return deg * (kPi / 180.0); }
constexpr double rad2deg(double rad) noexcept { return rad * (180.0 / kPi); }

/// Skew-symmetric matrix S(r) with S(r) v = r x v.
inline Mat3 skew(const Vec3& r) noexcept {
  Mat3 s;
  s << 0.0, -r.z(), r.y(),  //
      r.z(), 0.0, -r.x(),   //
      -r.y(), r.x(), 0.0;
  return s;
}

inline Mat3 rot_x(double a) noexcept { return Eigen::AngleAxisd(a, Vec3::UnitX()).toRotationMatrix(); }
inline Mat3 rot_y(double a) noexcept { return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix(); }
inline Mat3 rot_z(double a) noexcept { return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix(); }

/// Pose from a rotation and a translation.
inline Pose make_pose(const Mat3& r, const Vec3& p) noexcept {
  Pose t = Pose::Identity();
  t.linear() = r;
  t.translation() = p;
  return t;
}

inline Pose make_pose(const Quat& q, const Vec3& p) noexcept {
  return make_pose(q.normalized().toRotationMatrix(), p);
}

/// Pure translation / pure rotation poses.
inline Pose translation(const Vec3& p) noexcept { return make_pose(Mat3::Identity(), p); }
inline Pose rotation(const Mat3& r) noexcept { return make_pose(r, Vec3::Zero()); }

/// Roll-pitch-yaw (fixed axes x, then y, then z): R = Rz(yaw) Ry(pitch) Rx(roll).
inline Mat3 rpy(double roll, double pitch, double yaw) noexcept {
  return rot_z(yaw) * rot_y(pitch) * rot_x(roll);
}

/// Rotation vector (axis * angle) of R, angle in [0, pi]. Exact near identity and near pi.
inline Vec3 log_so3(const Mat3& r) noexcept {
  const Eigen::AngleAxisd aa(r);
  return aa.axis() * aa.angle();
}

/// R = exp([w]x).
inline Mat3 exp_so3(const Vec3& w) noexcept {
  const double angle = w.norm();
  if (angle < 1e-300) return Mat3::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

/// Pose error of `actual` with respect to `desired` in the base frame of both:
/// [p_actual - p_desired; log(R_actual R_desired^T)].
inline Vec6 pose_error(const Pose& actual, const Pose& desired) noexcept {
  Vec6 e;
  e.head<3>() = actual.translation() - desired.translation();
  e.tail<3>() = log_so3(actual.linear() * desired.linear().transpose());
  return e;
}

/// Angle between two rotations (rad).
inline double rotation_angle_between(const Mat3& a, const Mat3& b) noexcept {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

/// Wrap an angle to (-pi, pi].
inline double wrap_pi(double a) noexcept {
  a = std::remainder(a, 2.0 * kPi);
  return a <= -kPi ? a + 2.0 * kPi : a;
}

/// Adjoint that maps a wrench expressed at frame b (in b) to frame a (in a):
/// [f_a; n_a] = [R 0; S(p) R  R] [f_b; n_b] for T_a_b = (R, p).
inline Mat6 wrench_adjoint(const Pose& t_a_b) noexcept {
  Mat6 x = Mat6::Zero();
  const Mat3& r = t_a_b.linear();
  x.topLeftCorner<3, 3>() = r;
  x.bottomRightCorner<3, 3>() = r;
  x.bottomLeftCorner<3, 3>() = skew(t_a_b.translation()) * r;
  return x;
}

}  // namespace coweld
