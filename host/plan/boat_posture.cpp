#include "host/plan/boat_posture.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace coweld {
namespace {

constexpr int kYawGrid = 2048;  // intervals over one turn; the yaw rate stays below ~3 rad/rad

// Twist about e3 of m, as atan2(N, D) with N = m10 - m01 = 4 qw qz, D = m00 + m11 = 2 (qw^2 - qz^2).
double twist_e3(const Mat3& m) noexcept { return std::atan2(m(1, 0) - m(0, 1), m(0, 0) + m(1, 1)); }

}  // namespace

OrientationStrategy parse_orientation_strategy(std::string_view name) {
  if (name == "fixed-travel") return OrientationStrategy::kFixedTravel;
  if (name == "min-rotation") return OrientationStrategy::kMinRotation;
  throw std::invalid_argument("orientation strategy must be 'fixed-travel' or 'min-rotation', not '" +
                              std::string(name) + "'");
}

std::string_view to_string(OrientationStrategy s) noexcept {
  return s == OrientationStrategy::kFixedTravel ? "fixed-travel" : "min-rotation";
}

void validate_world_triad(const WorldTriad& t) {
  constexpr double tol = 1e-9;
  auto vec = [](const Vec3& v) {
    return "(" + std::to_string(v.x()) + ", " + std::to_string(v.y()) + ", " + std::to_string(v.z()) + ")";
  };
  if (!t.travel.allFinite() || !t.side.allFinite() || !t.up.allFinite()) {
    throw std::invalid_argument("world triad: non-finite component");
  }
  if (std::abs(t.travel.norm() - 1.0) > tol || std::abs(t.side.norm() - 1.0) > tol ||
      std::abs(t.up.norm() - 1.0) > tol) {
    throw std::invalid_argument("world triad: travel " + vec(t.travel) + ", side " + vec(t.side) +
                                ", up " + vec(t.up) + " must be unit vectors");
  }
  if (std::abs(t.travel.dot(t.side)) > tol || std::abs(t.travel.dot(t.up)) > tol ||
      std::abs(t.side.dot(t.up)) > tol) {
    throw std::invalid_argument("world triad: travel " + vec(t.travel) + ", side " + vec(t.side) +
                                ", up " + vec(t.up) + " must be mutually orthogonal");
  }
  if ((t.travel.cross(t.side) - t.up).norm() > tol) {
    throw std::invalid_argument("world triad: travel x side must equal up (right-handed); got " +
                                vec(t.travel.cross(t.side)) + " for up " + vec(t.up));
  }
}

Vec3 vee_skew(const Mat3& m) noexcept {
  return 0.5 * Vec3(m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1));
}

Vec3 angular_rate(const PostureJet& j) noexcept { return vee_skew(j.dr * j.r.transpose()); }

Vec3 angular_rate_derivative(const PostureJet& j) noexcept {
  // d/dtheta (R' R^T) = R'' R^T + R' R'^T; the second term is symmetric and drops out of vee.
  return vee_skew(j.ddr * j.r.transpose());
}

double twist_about(const Mat3& q, const Vec3& up) noexcept {
  // Express q in a frame whose third axis is `up`; the twist there is the twist about e3.
  const Vec3 a = up.unitOrthogonal();
  Mat3 e;
  e.col(0) = a;
  e.col(1) = up.cross(a);
  e.col(2) = up;
  return twist_e3(e.transpose() * q * e);
}

BoatPosture::BoatPosture(const Seam& seam, const WorldTriad& triad, OrientationStrategy strategy,
                         double theta_ref)
    : seam_(seam), triad_(triad), strategy_(strategy), theta_ref_(theta_ref) {
  validate_world_triad(triad);
  if (!std::isfinite(theta_ref)) throw std::invalid_argument("BoatPosture: theta_ref must be finite");
  e_.col(0) = triad.travel;
  e_.col(1) = triad.side;
  e_.col(2) = triad.up;
  f_ref_ = seam_.frame_jet(theta_ref).f;

  // Unwrapped fixed-travel yaw over one turn: R_ft(th) R_ft(ref)^T = E (F^T F_ref) E^T, so its
  // twist about `up` is the twist about e3 of M = F(th)^T F_ref, independent of the triad.
  // Fixed-travel needs the table only to report its yaw, so a failure there is not fatal.
  auto fail = [this](const std::string& why) {
    if (strategy_ == OrientationStrategy::kMinRotation) throw std::runtime_error(why);
    yaw_table_.clear();
  };
  yaw_table_.assign(kYawGrid + 1, 0.0);
  const double h = 2.0 * kPi / kYawGrid;
  double prev = 0.0;
  for (int k = 1; k <= kYawGrid; ++k) {
    const double th = theta_ref + k * h;
    const Mat3 m = seam_.frame_jet(th).f.transpose() * f_ref_;
    const double n = m(1, 0) - m(0, 1);
    const double d = m(0, 0) + m(1, 1);
    // n^2 + d^2 = 4 (qw^2 + qz^2)^2 vanishes only when M turns e3 upside down; 1e-4 is
    // about 8 deg short of that.
    if (n * n + d * d < 1e-4) {
      fail(
          "BoatPosture: the seam tilt path turns the bisector nearly upside down relative to "
          "theta_ref = " + std::to_string(theta_ref) + " rad at theta = " + std::to_string(th) +
          " rad; the yaw about the vertical is undefined there (r too close to R?)");
      return;
    }
    const double wrapped = std::atan2(n, d);
    const double step = wrap_pi(wrapped - prev);
    if (std::abs(step) > 0.25 * kPi) {
      fail("BoatPosture: fixed-travel yaw changes too fast near theta = " +
                               std::to_string(th) + " rad to unwrap reliably");
      return;
    }
    yaw_table_[static_cast<std::size_t>(k)] = yaw_table_[static_cast<std::size_t>(k - 1)] + step;
    prev = wrapped;
  }
  if (yaw_table_.empty()) return;
  // R_ft is 2 pi periodic, so a turn adds an exact multiple of 2 pi.
  yaw_per_turn_ = 2.0 * kPi * std::round(yaw_table_.back() / (2.0 * kPi));
}

BoatPosture::YawJet BoatPosture::fixed_travel_yaw_jet(double theta, const SeamFrameJet& f) const noexcept {
  const Mat3 m = f.f.transpose() * f_ref_;
  const Mat3 m1 = f.df.transpose() * f_ref_;
  const Mat3 m2 = f.ddf.transpose() * f_ref_;
  const double n = m(1, 0) - m(0, 1);
  const double d = m(0, 0) + m(1, 1);
  const double n1 = m1(1, 0) - m1(0, 1);
  const double d1 = m1(0, 0) + m1(1, 1);
  const double n2 = m2(1, 0) - m2(0, 1);
  const double d2 = m2(0, 0) + m2(1, 1);

  // Branch: the tabulated unwrapped value nearest the exact wrapped one.
  const double u = theta - theta_ref_;
  const double turns = std::floor(u / (2.0 * kPi));
  const double x = (u - turns * 2.0 * kPi) / (2.0 * kPi) * kYawGrid;
  const int i = std::min(kYawGrid - 1, std::max(0, static_cast<int>(x)));
  const double frac = x - i;
  const double approx = yaw_table_[static_cast<std::size_t>(i)] * (1.0 - frac) +
                        yaw_table_[static_cast<std::size_t>(i + 1)] * frac;
  const double wrapped = std::atan2(n, d);

  YawJet y;
  y.phi = approx + wrap_pi(wrapped - approx) + turns * yaw_per_turn_;
  const double g = n * n + d * d;
  const double num = n1 * d - n * d1;
  y.dphi = num / g;
  const double dnum = n2 * d - n * d2;
  const double dg = 2.0 * (n * n1 + d * d1);
  y.ddphi = (dnum * g - num * dg) / (g * g);
  return y;
}

double BoatPosture::fixed_travel_yaw(double theta) const noexcept {
  if (yaw_table_.empty()) return std::numeric_limits<double>::quiet_NaN();
  return fixed_travel_yaw_jet(theta, seam_.frame_jet(theta)).phi;
}

PostureJet BoatPosture::jet(double theta) const noexcept {
  const SeamFrameJet f = seam_.frame_jet(theta);
  PostureJet j;
  const Mat3 r = e_ * f.f.transpose();
  const Mat3 dr = e_ * f.df.transpose();
  const Mat3 ddr = e_ * f.ddf.transpose();
  if (strategy_ == OrientationStrategy::kFixedTravel) {
    j.r = r;
    j.dr = dr;
    j.ddr = ddr;
    return j;
  }
  const YawJet y = fixed_travel_yaw_jet(theta, f);
  const double psi = -y.phi;
  const double dpsi = -y.dphi;
  const double ddpsi = -y.ddphi;
  const Mat3 a = Eigen::AngleAxisd(psi, triad_.up).toRotationMatrix();
  const Mat3 k = skew(triad_.up);  // dA/dpsi = K A, and K commutes with A
  const Mat3 ka = k * a;
  j.r = a * r;
  j.dr = dpsi * ka * r + a * dr;
  j.ddr = ddpsi * ka * r + dpsi * dpsi * (k * ka) * r + 2.0 * dpsi * ka * dr + a * ddr;
  j.torch_yaw = psi;
  j.dtorch_yaw = dpsi;
  j.ddtorch_yaw = ddpsi;
  return j;
}

}  // namespace coweld
