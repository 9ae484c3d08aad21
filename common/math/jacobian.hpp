#pragma once
// Geometric Jacobians of an OPW robot with respect to the controller's joint values q
// (dtheta_i/dq_i = sign_i is folded in), base frame, twist rows [v; w]. noexcept,
// allocation-free, fixed-size: the real-time path calls them.

#include "common/model/robot_model.hpp"
#include "common/math/se3.hpp"

namespace coweld {

using Mat36 = Eigen::Matrix<double, 3, 6>;

/// J with [v_tcp; w] = J dq, v_tcp the velocity of the tool centre point (tool_pose()).
Mat6 geometric_jacobian(const RobotModel& model, const Joints& q) noexcept;

/// Jv with v = Jv dq for a point rigidly attached to the tool (flange) and at
/// `point_in_base` at this q, e.g. the centre of an object the gripper holds.
Mat36 translational_jacobian(const RobotModel& model, const Joints& q, const Vec3& point_in_base) noexcept;

/// Yoshikawa's manipulability sqrt(det(J J^T)) (0 at a singularity). For the 6x6 Jacobian this
/// is |det J|; it mixes m and rad, so compare it only between configurations of one robot.
double manipulability(const Mat6& j) noexcept;
double manipulability(const Mat36& j) noexcept;

}  // namespace coweld
