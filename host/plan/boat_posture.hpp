#pragma once
// Ship-type ("boat") welding posture of the object (paper Section 3.2, second step).
//
// Constraint: at every theta the object orientation R_wo(theta) (world <- o) keeps the fillet
// bisector at the point being welded vertical, b_hat -> up, so the torch works straight down
// into the fillet. This leaves one free rotation about the vertical, fixed by the strategy:
//
// * fixed-travel: R_ft(theta) = E F(theta)^T maps the seam triad F = [t_hat, b_hat x t_hat,
//   b_hat] onto the world triad E = [travel, side, up]: the seam tangent always points along
//   `travel`, so the torch keeps one orientation. The object turns once about the vertical
//   per revolution: the twist about `up` of R_ft(theta) R_ft(theta_ref)^T, unwrapped, reaches
//   -2 pi after theta_ref + 2 pi (fixed_travel_yaw; the sign follows from the seam running
//   counter-clockwise about z_o).
// * min-rotation: R_mr(theta) = Rot(up, psi(theta)) R_ft(theta) with
//   psi(theta) = -fixed_travel_yaw(theta). Then R_mr(theta) R_mr(theta_ref)^T has zero twist
//   about the vertical at every theta: relative to its pose at theta_ref the object only tilts
//   (swing about a horizontal axis) and never turns about the vertical, so the grippers and
//   arms do not sweep around it, and a full turn returns to the start orientation. The world
//   seam tangent becomes Rot(up, psi) travel: the torch must yaw by psi about the vertical
//   (torch_yaw; +2 pi over a full turn).
//   Note: "zero twist relative to theta_ref" is not "zero vertical angular velocity". The
//   tilt path encloses a solid angle, so omega . up of min-rotation is not zero pointwise
//   (paper workpiece: |omega . up| peaks at 1.3-1.9 theta_dot depending on theta_ref, and
//   integrates to +2.88 rad per turn), while fixed-travel integrates to -3.40 rad per turn
//   (not -2 pi, for the same reason; the two differ by exactly the torch's 2 pi). A
//   zero-vertical-rate law exists (psi' = -omega_ft . up) but leaves the object turned by
//   3.40 rad (= -2.88 rad, 165 deg) about the vertical after a full turn, which is what
//   min-rotation is meant to avoid; it is not offered.
//
// theta_ref is the start of the weld (first segment): min-rotation holds the twist it had there.

#include "common/model/cell_model.hpp"  // OrientationStrategy (plain data; shared with the cell file)
#include "common/math/se3.hpp"
#include "host/plan/seam.hpp"

#include <string_view>
#include <vector>

namespace coweld {

// OrientationStrategy { fixed_travel, min_rotation } is defined in common/model/cell_model.hpp.

/// "fixed-travel" | "min-rotation"; throws std::invalid_argument naming the bad value.
OrientationStrategy parse_orientation_strategy(std::string_view name);
std::string_view to_string(OrientationStrategy s) noexcept;

/// The fixed world triad the seam triad maps onto: travel (torch travel direction relative to
/// the work, for increasing theta), side, up (the vertical, normally z_w = (0, 0, 1)).
struct WorldTriad {
  Vec3 travel = Vec3::UnitX();
  Vec3 side = Vec3::UnitY();
  Vec3 up = Vec3::UnitZ();
};

/// Throws std::invalid_argument unless the triad is unit, orthogonal and right-handed
/// (travel x side = up) within 1e-9.
void validate_world_triad(const WorldTriad& triad);

/// R_wo and its theta derivatives, plus the torch yaw psi about `up` (0 for fixed-travel).
struct PostureJet {
  Mat3 r;
  Mat3 dr;
  Mat3 ddr;
  double torch_yaw = 0.0;
  double dtorch_yaw = 0.0;
  double ddtorch_yaw = 0.0;
};

/// Axial vector of the skew-symmetric part of m.
Vec3 vee_skew(const Mat3& m) noexcept;
/// Angular velocity (world) per unit theta rate: omega = angular_rate(j) * theta_dot.
Vec3 angular_rate(const PostureJet& j) noexcept;
/// d(angular_rate)/dtheta: alpha = angular_rate_derivative(j) theta_dot^2 + angular_rate(j) theta_ddot.
Vec3 angular_rate_derivative(const PostureJet& j) noexcept;
/// Twist angle about `up` of rotation q (swing-twist decomposition), in (-pi, pi].
/// Undefined (returns 0) when q turns `up` upside down.
double twist_about(const Mat3& q, const Vec3& up) noexcept;

class BoatPosture {
 public:
  /// Validates the triad. For min-rotation it tabulates the fixed-travel yaw over one turn and
  /// throws std::runtime_error if the seam's tilt path swings within ~8 deg of upside down,
  /// where the twist about the vertical (and so min-rotation) is undefined (only near r = R).
  BoatPosture(const Seam& seam, const WorldTriad& triad, OrientationStrategy strategy,
              double theta_ref = 0.0);

  OrientationStrategy strategy() const noexcept { return strategy_; }
  const WorldTriad& triad() const noexcept { return triad_; }
  const Seam& seam() const noexcept { return seam_; }
  double theta_ref() const noexcept { return theta_ref_; }

  PostureJet jet(double theta) const noexcept;
  Mat3 rotation(double theta) const noexcept { return jet(theta).r; }
  /// Yaw psi about `up` that the torch must follow (world seam tangent = Rot(up, psi) travel).
  double torch_yaw(double theta) const noexcept { return jet(theta).torch_yaw; }
  /// Unwrapped twist about `up` of R_ft(theta) R_ft(theta_ref)^T (fixed-travel posture),
  /// whatever the strategy: -2 pi per turn. NaN for a fixed-travel posture whose tilt path
  /// makes it undefined (the case where min-rotation would throw).
  double fixed_travel_yaw(double theta) const noexcept;

 private:
  struct YawJet {
    double phi;
    double dphi;
    double ddphi;
  };
  YawJet fixed_travel_yaw_jet(double theta, const SeamFrameJet& f) const noexcept;

  Seam seam_;
  WorldTriad triad_;
  OrientationStrategy strategy_;
  double theta_ref_;
  Mat3 e_;      // columns travel, side, up
  Mat3 f_ref_;  // seam triad at theta_ref
  std::vector<double> yaw_table_;  // unwrapped fixed-travel yaw on a uniform grid over one turn
  double yaw_per_turn_ = 0.0;
};

}  // namespace coweld
