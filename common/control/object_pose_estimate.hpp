#pragma once
// Where the workpiece really is, from what the controller measures at one transfer robot: its
// measured TCP (calibrated base, forward kinematics of the measured joints, tool) and the wrench
// its wrist sensor reads, through the grasp's compliance.
//
// Grasp model (the simulator's, board/sim/cell_plant.hpp): a spring between the robot's TCP
// and the object's grip frame, unloaded when the TCP sits on the grip frame (the gripper closes
// where the pipe is). The robot applies to the object, in the TCP frame,
//   f = K_t (p_tcp - p_rest),  n = K_r dtheta,  with R_tcp = R_rest exp(dtheta)
// (p, dtheta in TCP axes, K diagonal). So the unloaded (rest) TCP, i.e. the grip frame, is
//   T_w_grip = T_w_tcp * [exp(-K_r^-1 n), -K_t^-1 f]
// and the object T_w_o = T_w_grip * T_o_grip^-1. The dampers of the grasp are left out: the
// relative velocity across a closed grasp is small, and the controller does not know them.
//
// Pure, noexcept, allocation-free (the RT cycle calls it).

#include "common/math/se3.hpp"

namespace coweld {

/// Grasp compliance as the controller is told it (calibration): stiffness per TCP axis,
/// [kx ky kz] N/m and [krx kry krz] N m/rad. Every entry > 0 to be usable.
bool grasp_stiffness_valid(const Vec6& stiffness) noexcept;

/// The grasp deflection T_tcp_grip (rest pose of the spring seen from the loaded TCP) for the
/// wrench `wrench_tcp` = [f; n] the robot applies to the object, TCP frame.
/// Precondition: grasp_stiffness_valid(stiffness).
Pose grasp_deflection(const Vec6& wrench_tcp, const Vec6& stiffness) noexcept;

/// T_w_o from the measured TCP T_w_tcp, the measured wrench (as above) and the planned grip
/// T_o_grip (the TCP in the object when the grasp is unloaded).
Pose object_pose_estimate(const Pose& t_w_tcp, const Vec6& wrench_tcp, const Vec6& stiffness,
                          const Pose& t_o_grip) noexcept;

/// One step of a first-order low-pass on poses: moves `filtered` the fraction `alpha` (0..1) of
/// the way to `measured`, translation linearly and rotation along the geodesic.
void low_pass_pose(const Pose& measured, double alpha, Pose& filtered) noexcept;

}  // namespace coweld
