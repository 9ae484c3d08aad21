// Column i of the geometric Jacobian is sign_i [a_i x (p - o_i); a_i], a_i the unit axis of
// joint i and o_i a point on it, both from the link frames of opw_kinematics.
#include "common/math/jacobian.hpp"

#include "common/math/opw_kinematics.hpp"

#include <Eigen/LU>

#include <algorithm>
#include <array>
#include <cmath>

namespace coweld {
namespace {

// Local axis of joint i (1-based link frame i): z for J1, J4, J6; y for J2, J3, J5.
constexpr std::array<int, kAxes> kAxisColumn{2, 1, 1, 2, 1, 2};

// Fills the axes and the points of the six joints; returns the tool pose.
Pose joint_axes(const RobotModel& m, const Joints& q, std::array<Vec3, kAxes>& axis,
                std::array<Vec3, kAxes>& origin) noexcept {
  const std::array<Pose, 7> f = link_frames(m.opw, q);
  for (int i = 0; i < kAxes; ++i) {
    axis[i] = m.opw.sign_corrections[i] * f[i + 1].linear().col(kAxisColumn[i]);
    origin[i] = f[i + 1].translation();
  }
  return f[6] * m.flange * m.tool;
}

}  // namespace

Mat6 geometric_jacobian(const RobotModel& model, const Joints& q) noexcept {
  std::array<Vec3, kAxes> axis, origin;
  const Vec3 p = joint_axes(model, q, axis, origin).translation();
  Mat6 j;
  for (int i = 0; i < kAxes; ++i) {
    j.block<3, 1>(0, i) = axis[i].cross(p - origin[i]);
    j.block<3, 1>(3, i) = axis[i];
  }
  return j;
}

Mat36 translational_jacobian(const RobotModel& model, const Joints& q, const Vec3& point_in_base) noexcept {
  std::array<Vec3, kAxes> axis, origin;
  joint_axes(model, q, axis, origin);
  Mat36 j;
  for (int i = 0; i < kAxes; ++i) j.col(i) = axis[i].cross(point_in_base - origin[i]);
  return j;
}

double manipulability(const Mat6& j) noexcept {
  // sqrt(det(J J^T)) = |det J| for a square J, without squaring the condition number.
  return std::abs(j.determinant());
}

double manipulability(const Mat36& j) noexcept {
  const Mat3 jjt = j * j.transpose();
  return std::sqrt(std::max(0.0, jjt.determinant()));
}

}  // namespace coweld
