#pragma once
// Saddle seam of a pipe-to-pipe (set-on) joint (paper Eq. 3, 4; Section 3.2).
//
// Object frame o: origin at the intersection of the pipe centre lines, x_o along the lower
// pipe Ra (radius R), z_o along the upper pipe Rb (radius r), r <= R. With
// w(theta) = sqrt(R^2 - r^2 sin^2 theta), the seam point is
//   C(theta) = (r cos theta, r sin theta, w(theta)),
// the outward unit normals at C are n_b = (cos, sin, 0) (upper pipe) and
// n_a = (0, r sin, w) / R (lower pipe), their sum b = n_a + n_b bisects the fillet and the
// tangent t = dC/dtheta is orthogonal to both. Increasing theta runs counter-clockwise about
// z_o. Everything is in metres and radians, in frame o.
//
// Domain: 0 < r <= R. For r = R the two pipes are equal and the seam has corners at
// theta = +-pi/2 (w = 0 there): point, normals and arc length stay valid, but the
// derivatives (tangent, frame jets) are undefined exactly at those two points.
//
// All evaluation functions are pure and noexcept; only the constructor throws.

#include "common/math/se3.hpp"

namespace coweld {

/// C and its first three derivatives with respect to theta (frame o).
struct SeamJet {
  Vec3 c;    ///< C(theta)
  Vec3 d1;   ///< dC/dtheta (the unnormalised tangent t)
  Vec3 d2;   ///< d2C/dtheta2
  Vec3 d3;   ///< d3C/dtheta3
};

/// The seam triad F = [t_hat, s_hat, b_hat] (columns, frame o) with s_hat = b_hat x t_hat,
/// and its first two derivatives with respect to theta. F is a rotation matrix (t_hat and
/// b_hat are exactly orthogonal), so the boat posture is R_wo = E F^T for a world triad E.
struct SeamFrameJet {
  Mat3 f;
  Mat3 df;
  Mat3 ddf;
};

class Seam {
 public:
  /// big_r: radius R of the lower pipe Ra (along x_o); small_r: radius r of the upper pipe
  /// Rb (along z_o). Throws std::invalid_argument unless both are finite and 0 < r <= R.
  Seam(double big_r, double small_r);

  double big_r() const noexcept { return big_r_; }
  double small_r() const noexcept { return small_r_; }

  /// C(theta).
  Vec3 point(double theta) const noexcept;
  /// C and derivatives up to third order.
  SeamJet jet(double theta) const noexcept;

  /// Outward unit normal of the upper pipe Rb at C: (cos, sin, 0).
  Vec3 normal_upper(double theta) const noexcept;
  /// Outward unit normal of the lower pipe Ra at C: (0, r sin, w) / R.
  Vec3 normal_lower(double theta) const noexcept;
  /// Fillet bisector b = n_a + n_b (not unit; |b| = sqrt(2 + 2 (r/R) sin^2)).
  Vec3 bisector(double theta) const noexcept;
  Vec3 unit_bisector(double theta) const noexcept;
  /// Tangent t = dC/dtheta (not unit) and its unit vector.
  Vec3 tangent(double theta) const noexcept;
  Vec3 unit_tangent(double theta) const noexcept;
  /// |dC/dtheta| (m/rad), never below r.
  double speed(double theta) const noexcept;

  /// Paper Eq. 4 exactly as printed: alpha = acos(w / (R sqrt(2 + 2 (r/R) sin^2))), the
  /// angle between the bisector and z_o.
  double eq4_alpha(double theta) const noexcept;

  /// The seam triad [t_hat, b_hat x t_hat, b_hat] and its theta derivatives (analytic).
  SeamFrameJet frame_jet(double theta) const noexcept;

  /// Length of one full turn of the seam (m), computed once at construction.
  double turn_length() const noexcept { return turn_length_; }
  /// Signed arc length from theta_a to theta_b (m): negative when theta_b < theta_a.
  /// Adaptive Gauss-Legendre, relative accuracy about 1e-14.
  double arc_length(double theta_a, double theta_b) const noexcept;
  /// The theta >= theta_start whose arc length from theta_start is s (s >= 0; a negative s
  /// is treated as 0). Safeguarded Newton on the arc length; |error| in s below ~1e-15 m.
  double theta_at_arc_length(double theta_start, double s) const noexcept;

 private:
  double integrate_speed(double a, double b) const noexcept;

  double big_r_;
  double small_r_;
  double turn_length_;
};

}  // namespace coweld
