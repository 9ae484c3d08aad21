#pragma once
// The three measures of the initial-welding-position objective (paper Eq. 1; Section 3.2,
// first step), as pure functions of Jacobians and joint samples.
//
// DATBDMM, the dual-arm task-based directional manipulability: with J_i the 3x6 translational
// Jacobian of transfer robot i at the object's centre, J_vc = sum_i (J_i J_i^T)^-1 and the
// measure along the object's unit motion direction u is (u^T J_vc u)^-1: the squared radius of
// the arms' common velocity ellipsoid along u (Chiacchio et al. 1991). Computed with LDLT
// solves, never explicit inverses. N >= 2 transfer robots.

#include "common/model/robot_model.hpp"
#include "common/math/se3.hpp"

#include <Eigen/Core>

#include <span>
#include <vector>

namespace coweld::plan {

using Mat36 = Eigen::Matrix<double, 3, 6>;

/// J_vc = sum_i (J_i J_i^T)^-1. False when some J_i J_i^T is singular (then jvc is untouched).
bool common_velocity_matrix(std::span<const Mat36> jacobians, Mat3& jvc);

/// (u^T J_vc u)^-1 for a unit direction u; 0 when some arm is singular.
double directional_manipulability(std::span<const Mat36> jacobians, const Vec3& u);

/// The worst direction's value, 1 / lambda_max(J_vc) (used where the centre barely moves).
double worst_direction_manipulability(std::span<const Mat36> jacobians);

/// GJE term of one robot: sum over samples k >= 1 of sum_i w_i (q_i(k) - q_i(k-1))^2.
double joint_exercise(std::span<const Joints> trajectory, const Joints& weights);

}  // namespace coweld::plan
