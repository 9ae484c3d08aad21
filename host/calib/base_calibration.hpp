#pragma once
// Relative base calibration of a transfer robot from a closed-chain run: while two robots hold
// the same rigid workpiece, the trusted reference robot (its base is the world) says where the
// object is, and the other robot's measured grip must sit at a fixed place on it. A base error
// of the other robot shows as a constant world-frame transform C between where its joints say
// its grip is and where the object says it is:
//   C * M_k = O_k * G     for every sample k,
// with M_k = T_w_tcp(measured joints, calibrated base) * grasp deflection (the robot's own
// wrist wrench over the grasp stiffness), O_k = the object's pose from the reference robot
// (common/control/object_pose_estimate.hpp), G = the grip in the object (unknown: a gripper closes
// where it is). The real base is then base * E with E = base^-1 C base.
//
// Rotation (Park-Martin AX = XB): for sample pairs, A = O_i O_j^T = C (M_i M_j^T) C^T, so the
// rotation vectors satisfy log(A) = C log(B); C by SVD (Kabsch) over all pairs. It needs the
// object turned about at least two directions (a weld turns it about its seam axis and the
// boat posture's changing tilt); the second singular value of the pair set says how well.
// Translation: C p_M + t = p_O + R_O g, linear least squares in (t, g).
//
// Why it matters: 15 N of internal force read through a base 0.2 deg off is 0.05 N sideways
// that no force law can see (`coweld sim --breakdown`, row base-rotation).

#include "common/math/se3.hpp"

#include <cstddef>
#include <span>

namespace coweld::calib {

/// One closed-chain sample: measured TCPs (calibrated bases, FK of the measured joints, tool)
/// and the TCP-frame wrenches each robot applies to the object (tared), reference robot first.
struct ChainSample {
  Pose tcp_reference = Pose::Identity();
  Vec6 wrench_reference = Vec6::Zero();
  Pose tcp_other = Pose::Identity();
  Vec6 wrench_other = Vec6::Zero();
};

struct BaseCalibration {
  Pose world_correction = Pose::Identity();  // C: real T_w_tcp = C * measured
  Pose base_error = Pose::Identity();        // E: real base = base * E
  Pose grip_in_object = Pose::Identity();    // G
  std::size_t samples = 0;
  std::size_t pairs = 0;
  /// Singular values of the pairs' rotation vectors (rad, RMS over the pairs): the second
  /// one is how well the rotation is observed about the weakest of two directions.
  Vec3 excitation = Vec3::Zero();
  double rotation_residual_rms = 0.0;     // rad, |log(A) - C log(B)| over the pairs
  double translation_residual_rms = 0.0;  // m, |C p_M + t - p_O - R_O g| over the samples
};

/// Least excitation (second singular value above, rad) calibrate_base() accepts: 5 deg.
inline constexpr double kMinRotationExcitation = 0.0873;

/// Solves the above. `stiffness` is the grasp stiffness the controller is calibrated with
/// ([kx ky kz krx kry krz], TCP axes), `grip_reference` the reference robot's T_o_tcp,
/// `base_other` the other robot's base as the cell has it. Throws std::invalid_argument when
/// there are fewer than 10 samples, the stiffness is not usable, or the object did not turn
/// enough about two directions (the message gives the figures).
BaseCalibration calibrate_base(std::span<const ChainSample> samples, const Vec6& stiffness, const Pose& grip_reference,
                               const Pose& base_other);

}  // namespace coweld::calib
