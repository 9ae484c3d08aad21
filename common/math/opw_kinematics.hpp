#pragma once
// Forward and inverse kinematics of a 6-axis ortho-parallel robot with a spherical wrist in
// the OPW form of Brandstötter, Angerer and Hofbaur (2014), derived here from the geometry.
//
// Joint convention (robot_model.hpp): OPW model angle theta_i = sign_i * q_i - offset_i,
// q the controller's joint value. Everything in this header is noexcept, allocation-free and
// fixed-size: the real-time path calls it.
//
// Link frames (link_frames()): 0 base; 1 = Rz(theta1); 2 = frame1 T(a1, b, c1) Ry(theta2);
// 3 = frame2 T(0, 0, c2) Ry(theta3); 4 = frame3 T(a2, 0, c3) Rz(theta4) (wrist centre);
// 5 = frame4 Ry(theta5); 6 = frame5 T(0, 0, c4) Rz(theta6) = OPW flange. Joint i turns about
// the local z (i = 1, 4, 6) or y (i = 2, 3, 5) axis of frame i, through its origin.
//
// IK branches: id = 4 * shoulder + 2 * elbow + wrist, each bit in OPW model angles:
//   shoulder 0: the wrist centre lies in front of the J1 axis (x > 0 in frame 1), 1 behind;
//   elbow    0: theta3 + atan2(a2, c3) >= 0, 1 below zero;
//   wrist    0: theta5 >= 0 (wrapped to (-pi, pi]), 1 below zero.
// ER16-1600 / iER8-720-MI at q = 0 are branch 0.

#include "common/model/robot_model.hpp"
#include "common/math/se3.hpp"

#include <array>
#include <cstdint>

namespace coweld {

inline constexpr int kIkBranches = 8;

/// Capacity of IkSolutions. Worst case it is sized for: 8 branches x 2 values of J1 (a range
/// of exactly 360 deg holds both -180 and +180) x 3 values each of J4 and J6 (ranges up to
/// 720 deg) x 1 value of J2, J3, J5 (ranges below 360 deg): 8 * 2 * 3 * 3 = 144. A robot
/// whose ranges allow more fills the buffer and ik_all() reports it (IkSolutions::full).
inline constexpr int kMaxIkSolutions = 144;

/// IK accepts a joint value up to this far outside its limit and clamps it onto the limit,
/// so that a pose made at a limit (FK of q at the limit) is found again.
inline constexpr double kIkLimitTolerance = 1e-10;

/// Two solutions closer than this (max abs, rad) are the same solution.
inline constexpr double kIkDuplicateTolerance = 1e-9;

/// OPW model angles theta from joint values q, and back (q not wrapped).
Joints opw_model_angles(const OpwParameters& p, const Joints& q) noexcept;
Joints opw_joint_values(const OpwParameters& p, const Joints& theta) noexcept;

/// OPW flange (link 6) in the robot base.
Pose opw_forward(const OpwParameters& p, const Joints& q) noexcept;

/// Wrist centre (origin of links 4 and 5) in the robot base.
Vec3 opw_wrist_centre(const OpwParameters& p, const Joints& q) noexcept;

/// All link frames 0..6 in the robot base (see above); [6] equals opw_forward().
std::array<Pose, 7> link_frames(const OpwParameters& p, const Joints& q) noexcept;

/// Mechanical flange = opw_forward * model.flange; tool centre point = flange_pose * model.tool.
Pose flange_pose(const RobotModel& model, const Joints& q) noexcept;
Pose tool_pose(const RobotModel& model, const Joints& q) noexcept;

/// The 8 analytic branches for an OPW flange pose, as joint values q wrapped to (-pi, pi],
/// joint limits NOT applied. Index = branch id. A branch is invalid when the pose is out of
/// reach for it (an acos argument beyond 1 by more than a tiny tolerance, or the wrist centre
/// inside the |b| cylinder round J1). Coincident branches (workspace boundary, shoulder
/// singularity) are all reported. At a wrist singularity (|sin theta5| < 1e-10) theta4 is
/// taken from q4_hint and the whole wrist rotation goes into theta6, so FK still reproduces
/// the pose.
struct OpwBranches {
  std::array<Joints, kIkBranches> q;
  std::array<bool, kIkBranches> valid;
};
OpwBranches opw_inverse(const OpwParameters& p, const Pose& opw_flange_in_base,
                        double q4_hint = 0.0) noexcept;

/// Branch id (see above) of a joint vector. Ambiguous exactly on a branch boundary.
int ik_branch(const OpwParameters& p, const Joints& q) noexcept;

/// Every solution within the joint limits, with every 2*pi-shifted copy of a joint that its
/// range allows, no duplicates (kIkDuplicateTolerance). branch[i] is the branch id of q[i].
/// `full` says the capacity was reached and solutions may be missing.
struct IkSolutions {
  std::array<Joints, kMaxIkSolutions> q;
  std::array<std::int8_t, kMaxIkSolutions> branch;
  int count = 0;
  bool full = false;
};

/// All IK solutions for a tool pose (tool centre point in the robot base). At a wrist
/// singularity q4 = q4_hint (then kept or moved by 2*pi only).
IkSolutions ik_all(const RobotModel& model, const Pose& tool_in_base, double q4_hint = 0.0) noexcept;

/// The solution nearest `seed` in the Euclidean norm of q - seed (rad, unweighted; per joint
/// the nearest allowed 2*pi shift is taken, which minimises that norm and the max-abs norm
/// alike within a branch). At a wrist singularity q4 stays at the seed's q4 (or a 2*pi shift).
/// False, `out` untouched, when the pose has no solution within the limits.
bool ik_nearest(const RobotModel& model, const Pose& tool_in_base, const Joints& seed,
                Joints& out) noexcept;

/// As ik_nearest(), but only from the seed's branch (ik_branch(seed)): keeps shoulder,
/// elbow and wrist configuration along a trajectory. Near a branch boundary (e.g. passing
/// through q5 = 0) prefer ik_nearest().
bool ik_nearest_same_branch(const RobotModel& model, const Pose& tool_in_base, const Joints& seed,
                            Joints& out) noexcept;

}  // namespace coweld
