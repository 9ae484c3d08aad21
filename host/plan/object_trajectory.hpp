#pragma once
// Object trajectory for the weld (paper Section 3.2, second step; Eq. 5, 6), sampled at the
// controller period, with analytic velocities and accelerations (they feed Newton-Euler).
//
// Per welding sample: theta(t) from the time law, the object pose T_wo = (R_wo(theta), p_o),
// R_wo from the boat posture, and p_o from the position mode:
// * origin-fixed (paper Eq. 5): p_o = p, the torch follows the seam point;
// * seam-fixed: p_o(theta) = p_s - R_wo(theta) C(theta) with p_s = p + R_wo(theta_ref) C(theta_ref):
//   the point being welded stays at p_s in space and the torch stands still (fixed-travel).
// At theta_ref both modes put the object origin at p.
// Derivatives: omega = w1 theta_dot, alpha = w1' theta_dot^2 + w1 theta_ddot with
// w1 = vee(R' R^T); for seam-fixed p_o' = -(R' C + R C'), p_o'' = -(R'' C + 2 R' C' + R C'').
// For constant-travel-speed, theta = theta(s) by arc-length inversion and
// theta_dot = s_dot / |C'|, theta_ddot = (s_ddot - (C'.C''/|C'|) theta_dot^2) / |C'|.
//
// Torch frame (world): tip at the world image of C(theta). Untilted axes: x along the world
// seam tangent Rot(up, psi) travel (psi = torch yaw, 0 for fixed-travel), z = -up (pointing
// down into the fillet, along -b_hat), y = z x x (= -Rot(up, psi) side). Then tilted
// intrinsically: first by the work angle about the torch x axis (positive tips the torch
// axis towards +side), then by the travel angle about the new y axis (positive points the
// torch axis forwards along the travel direction, i.e. a push angle):
//   R_torch = Rot(up, psi) [travel, -side, -up] Rx(work) Ry(travel_angle).
//
// Repositioning between segments (arc off): T_wo is interpolated by slerp (constant world
// axis) and linear position on u in [0, 1], u(t) an S-curve with normalised limits chosen so
// that both the origin's linear motion and the rotation respect their own v/a/j limits.
// The torch target is interpolated the same way and lifted back along its axis by
// lift * sin^2(pi u). theta is NaN on those samples.

#include "common/math/se3.hpp"
#include "host/plan/boat_posture.hpp"
#include "host/plan/seam.hpp"
#include "host/plan/time_law.hpp"

#include <string_view>
#include <utility>
#include <vector>

namespace coweld {

// PositionMode { origin_fixed, seam_fixed } is defined in common/model/cell_model.hpp.

/// "origin-fixed" | "seam-fixed"; throws std::invalid_argument otherwise.
PositionMode parse_position_mode(std::string_view name);
std::string_view to_string(PositionMode m) noexcept;

struct TorchAngles {
  double work = 0.0;    ///< rad, about the travel direction (see header comment)
  double travel = 0.0;  ///< rad, about the side direction, positive = push
};

struct WeldMotionParams {
  WorldTriad triad;
  OrientationStrategy orientation = OrientationStrategy::kFixedTravel;
  PositionMode position = PositionMode::kOriginFixed;
  Vec3 p = Vec3::Zero();   ///< initial welding position: object origin in w at theta_ref (m)
  double theta_ref = 0.0;  ///< weld start: min-rotation reference and seam-fixed weld point (rad)
  TimeLawKind time_law = TimeLawKind::kConstantTravelSpeed;
  /// Path limits: rad/s, rad/s^2, rad/s^3 for uniform-theta; m/s, m/s^2, m/s^3 (seam travel)
  /// for constant-travel-speed.
  SCurveLimits limits{0.005, 0.05, 1.0};
  double dt = 0.005;  ///< controller period (s)
  TorchAngles torch;
};

/// Kinematic state of the object (origin of frame o, world frame) and the torch target.
struct ObjectState {
  double theta = 0.0;
  double dtheta = 0.0;
  double ddtheta = 0.0;
  Pose t_wo = Pose::Identity();
  Vec3 lin_vel = Vec3::Zero();
  Vec3 ang_vel = Vec3::Zero();
  Vec3 lin_acc = Vec3::Zero();
  Vec3 ang_acc = Vec3::Zero();
  Vec3 seam_point_w = Vec3::Zero();  ///< world image of C(theta)
  Pose t_w_torch = Pose::Identity();
  double torch_yaw = 0.0;
};

struct ObjectSample {
  double t = 0.0;       ///< s, from the start of the trajectory
  bool welding = false; ///< arc on (false on repositioning samples, where theta is NaN)
  int segment = -1;     ///< weld segment index, or -1 for a repositioning move
  ObjectState state;
};

/// Position, velocity and acceleration (world) of a point fixed in the object at p_o (frame o),
/// e.g. the centre of mass: a = a_o + alpha x r + omega x (omega x r), r = R_wo p_o.
struct PointMotion {
  Vec3 p;
  Vec3 v;
  Vec3 a;
};
PointMotion body_point_motion(const ObjectState& s, const Vec3& p_o) noexcept;

struct RepositionLimits {
  SCurveLimits linear{0.05, 0.2, 2.0};   ///< origin of o: m/s, m/s^2, m/s^3
  SCurveLimits angular{0.5, 2.0, 20.0};  ///< rotation angle: rad/s, rad/s^2, rad/s^3
  double torch_lift = 0.02;              ///< m, peak retreat of the torch along its axis
};

class WeldMotion {
 public:
  /// Validates everything (triad, limits, dt > 0, finite p and theta_ref); throws
  /// std::invalid_argument naming the bad field.
  WeldMotion(const Seam& seam, const WeldMotionParams& params);

  const Seam& seam() const noexcept { return posture_.seam(); }
  const BoatPosture& posture() const noexcept { return posture_; }
  const WeldMotionParams& params() const noexcept { return params_; }
  /// The seam-fixed weld point p_s = p + R_wo(theta_ref) C(theta_ref).
  const Vec3& weld_point() const noexcept { return weld_point_; }

  /// Pure kinematics: the object state at theta with the given theta rates.
  ObjectState state(double theta, double dtheta, double ddtheta) const noexcept;

  /// The time law for the segment [theta0, theta1] (theta1 > theta0), stretched so that it
  /// ends on a multiple of dt. Its path variable is theta - theta0 or arc length.
  SCurve segment_law(double theta0, double theta1) const;
  /// theta, theta_dot, theta_ddot at time t of the segment law (solves from theta0).
  ObjectState state_at(const SCurve& law, double theta0, double t) const noexcept;

  /// Samples at t = k dt, k = 0..K, of the segment [theta0, theta1]; t starts at t0.
  std::vector<ObjectSample> sample_segment(double theta0, double theta1, int segment = 0,
                                           double t0 = 0.0) const;

 private:
  WeldMotionParams params_;
  BoatPosture posture_;
  Vec3 weld_point_;
};

/// Repositioning move (arc off) from `from` to `to`, sampled at dt: samples at
/// t = from.t + k dt, k = 1..K (the first sample after `from`; the last equals `to`'s pose).
/// Returns no samples when the poses already coincide. Throws on invalid limits or dt.
std::vector<ObjectSample> plan_reposition(const ObjectSample& from, const ObjectState& to,
                                          const RepositionLimits& limits, double dt);

/// A weld made of segments welded one after another, with a repositioning move between them.
struct WeldTrajectory {
  std::vector<ObjectSample> samples;  ///< continuous time, one sample per dt
  std::vector<std::pair<std::size_t, std::size_t>> segment_ranges;  ///< [first, last] sample per segment
};
WeldTrajectory plan_weld(const WeldMotion& motion, const std::vector<std::pair<double, double>>& segments,
                         const RepositionLimits& limits);

}  // namespace coweld
