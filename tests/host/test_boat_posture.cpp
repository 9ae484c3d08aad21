// Boat posture: the vertical-bisector constraint, the two strategies, their derivatives and
// the yaw they accumulate over a full turn.
#include "host/plan/boat_posture.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <random>
#include <stdexcept>

namespace coweld {
namespace {

constexpr double kR = 0.051;
constexpr double kr = 0.0445;

WorldTriad turned_triad(double yaw) {
  WorldTriad t;
  t.travel = rot_z(yaw) * Vec3::UnitX();
  t.side = rot_z(yaw) * Vec3::UnitY();
  return t;
}

// A tilted "up" as well, to show nothing assumes the triad is the world axes.
WorldTriad tilted_triad() {
  const Mat3 q = rpy(0.3, -0.2, 1.1);
  WorldTriad t;
  t.travel = q.col(0);
  t.side = q.col(1);
  t.up = q.col(2);
  return t;
}

std::vector<double> thetas() {
  std::vector<double> t;
  for (int k = 0; k <= 150; ++k) t.push_back(-2.0 + 10.0 * k / 150.0);  // spans > 1.5 turns
  return t;
}

TEST(BoatPosture, TriadValidation) {
  EXPECT_NO_THROW(validate_world_triad(WorldTriad{}));
  EXPECT_NO_THROW(validate_world_triad(turned_triad(0.7)));
  EXPECT_NO_THROW(validate_world_triad(tilted_triad()));
  WorldTriad t;
  t.travel = Vec3(1.1, 0, 0);
  EXPECT_THROW(validate_world_triad(t), std::invalid_argument);
  t = WorldTriad{};
  t.side = Vec3(1, 1, 0).normalized();
  EXPECT_THROW(validate_world_triad(t), std::invalid_argument);
  t = WorldTriad{};
  t.side = -Vec3::UnitY();  // left-handed
  EXPECT_THROW(validate_world_triad(t), std::invalid_argument);
  t = WorldTriad{};
  t.up = Vec3(0, 0, std::nan(""));
  EXPECT_THROW(validate_world_triad(t), std::invalid_argument);
  EXPECT_THROW(BoatPosture(Seam(kR, kr), t, OrientationStrategy::kFixedTravel), std::invalid_argument);
}

TEST(BoatPosture, StrategyNames) {
  EXPECT_EQ(parse_orientation_strategy("fixed-travel"), OrientationStrategy::kFixedTravel);
  EXPECT_EQ(parse_orientation_strategy("min-rotation"), OrientationStrategy::kMinRotation);
  EXPECT_EQ(to_string(OrientationStrategy::kMinRotation), "min-rotation");
  EXPECT_THROW(parse_orientation_strategy("spin"), std::invalid_argument);
}

TEST(BoatPosture, TwistAboutMatchesConstruction) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    const Vec3 up = Vec3(u(rng), u(rng), u(rng)).normalized();
    const Vec3 horiz = up.unitOrthogonal();
    const Vec3 axis = Eigen::AngleAxisd(kPi * u(rng), up) * horiz;
    const double twist = 3.1 * u(rng);
    const double swing = 3.0 * u(rng);
    const Mat3 q = Eigen::AngleAxisd(twist, up).toRotationMatrix() * Eigen::AngleAxisd(swing, axis).toRotationMatrix();
    EXPECT_NEAR(twist_about(q, up), twist, 1e-12);
    // Swing-twist is order independent for the twist angle.
    const Mat3 q2 = Eigen::AngleAxisd(swing, axis).toRotationMatrix() * Eigen::AngleAxisd(twist, up).toRotationMatrix();
    EXPECT_NEAR(twist_about(q2, up), twist, 1e-12);
  }
}

struct Case {
  OrientationStrategy strategy;
  WorldTriad triad;
  double theta_ref;
};

std::vector<Case> cases() {
  return {{OrientationStrategy::kFixedTravel, WorldTriad{}, 0.0},
          {OrientationStrategy::kMinRotation, WorldTriad{}, 0.0},
          {OrientationStrategy::kFixedTravel, turned_triad(-0.9), 0.5},
          {OrientationStrategy::kMinRotation, turned_triad(2.0), 1.3},
          {OrientationStrategy::kMinRotation, tilted_triad(), -0.4}};
}

TEST(BoatPosture, BisectorVerticalAndRotationValid) {
  const Seam seam(kR, kr);
  for (const Case& c : cases()) {
    const BoatPosture bp(seam, c.triad, c.strategy, c.theta_ref);
    for (double th : thetas()) {
      const PostureJet j = bp.jet(th);
      EXPECT_LT((j.r.transpose() * j.r - Mat3::Identity()).norm(), 1e-14);
      EXPECT_NEAR(j.r.determinant(), 1.0, 1e-14);
      const Vec3 b_w = j.r * seam.unit_bisector(th);
      const double angle = std::atan2(b_w.cross(c.triad.up).norm(), b_w.dot(c.triad.up));
      EXPECT_LT(angle, 1e-12) << to_string(c.strategy) << " theta " << th;  // spec: 0.05 deg
      // The seam tangent stays horizontal and is turned by the torch yaw about `up`.
      const Vec3 t_w = j.r * seam.unit_tangent(th);
      const Vec3 expected = Eigen::AngleAxisd(j.torch_yaw, c.triad.up) * c.triad.travel;
      EXPECT_LT((t_w - expected).norm(), 1e-13);
      if (c.strategy == OrientationStrategy::kFixedTravel) {
        EXPECT_LT((t_w - c.triad.travel).norm(), 1e-14);
        EXPECT_EQ(j.torch_yaw, 0.0);
      }
    }
    // At theta_ref both strategies give the same orientation.
    const BoatPosture ft(seam, c.triad, OrientationStrategy::kFixedTravel, c.theta_ref);
    EXPECT_LT((bp.rotation(c.theta_ref) - ft.rotation(c.theta_ref)).norm(), 1e-14);
  }
}

TEST(BoatPosture, DerivativesMatchFiniteDifferences) {
  const Seam seam(kR, kr);
  const double h = 1e-5;
  for (const Case& c : cases()) {
    const BoatPosture bp(seam, c.triad, c.strategy, c.theta_ref);
    for (double th : thetas()) {
      const PostureJet j = bp.jet(th);
      const PostureJet jp = bp.jet(th + h);
      const PostureJet jm = bp.jet(th - h);
      EXPECT_LT((j.dr - (jp.r - jm.r) / (2.0 * h)).norm(), 2e-8) << th;
      EXPECT_LT((j.ddr - (jp.dr - jm.dr) / (2.0 * h)).norm(), 2e-7) << th;
      EXPECT_LT((j.ddr - (jp.r - 2.0 * j.r + jm.r) / (h * h)).norm(), 1e-3) << th;
      EXPECT_NEAR(j.dtorch_yaw, (jp.torch_yaw - jm.torch_yaw) / (2.0 * h), 2e-8) << th;
      EXPECT_NEAR(j.ddtorch_yaw, (jp.dtorch_yaw - jm.dtorch_yaw) / (2.0 * h), 2e-7) << th;
      // Angular rate from a second formulation: log of the small relative rotation.
      const Vec3 w_fd = log_so3(jp.r * jm.r.transpose()) / (2.0 * h);
      EXPECT_LT((angular_rate(j) - w_fd).norm(), 2e-8) << th;
      EXPECT_LT((angular_rate_derivative(j) - (angular_rate(jp) - angular_rate(jm)) / (2.0 * h)).norm(), 2e-7);
    }
  }
}

// Sequential unwrapping of the twist about `up` of R(theta) R(theta_ref)^T, independent of the
// tabulation inside BoatPosture.
std::vector<double> unwrapped_yaw(const BoatPosture& bp, double th0, double th1, int n) {
  std::vector<double> out;
  const Mat3 r0 = bp.rotation(th0);
  double prev = 0.0;
  double acc = 0.0;
  for (int k = 0; k <= n; ++k) {
    const double th = th0 + (th1 - th0) * k / n;
    const double y = twist_about(bp.rotation(th) * r0.transpose(), bp.triad().up);
    acc += wrap_pi(y - prev);
    prev = y;
    out.push_back(acc);
  }
  return out;
}

TEST(BoatPosture, FullTurnYaw) {
  const Seam seam(kR, kr);
  const int n = 4000;
  for (const Case& c : cases()) {
    const BoatPosture bp(seam, c.triad, c.strategy, c.theta_ref);
    const double th0 = c.theta_ref;
    const double th1 = th0 + 2.0 * kPi;
    const std::vector<double> yaw = unwrapped_yaw(bp, th0, th1, n);
    // A closed loop either way: the full turn ends on the start orientation.
    EXPECT_LT((bp.rotation(th1) - bp.rotation(th0)).norm(), 1e-12);
    double max_abs = 0.0;
    for (double y : yaw) max_abs = std::max(max_abs, std::abs(y));
    // Vertical spin rate integrated over the turn (trapezoid; smooth periodic integrand).
    double spin = 0.0;
    for (int k = 0; k < n; ++k) {
      const double th = th0 + 2.0 * kPi * k / n;
      spin += angular_rate(bp.jet(th)).dot(c.triad.up) * 2.0 * kPi / n;
    }
    if (c.strategy == OrientationStrategy::kFixedTravel) {
      EXPECT_NEAR(std::abs(yaw.back()), 2.0 * kPi, 1e-9);
      EXPECT_NEAR(yaw.back(), -2.0 * kPi, 1e-9);  // the seam runs counter-clockwise about z_o
      for (int k = 0; k <= n; k += 50) {
        const double th = th0 + 2.0 * kPi * k / n;
        EXPECT_NEAR(bp.fixed_travel_yaw(th), yaw[static_cast<std::size_t>(k)], 1e-10);
      }
      EXPECT_NEAR(spin, -3.398, 2e-3);  // not 2 pi: the tilt path's solid angle (see header)
      std::cout << "fixed-travel: yaw over a turn " << yaw.back() << " rad, integral of omega.up " << spin
                << " rad\n";
    } else {
      EXPECT_LT(max_abs, 1e-10);  // the object never turns about the vertical
      EXPECT_NEAR(bp.torch_yaw(th1) - bp.torch_yaw(th0), 2.0 * kPi, 1e-10);
      // omega_mr . up = psi' + omega_ft . up, so the spin integrals differ by exactly 2 pi.
      const BoatPosture ft(seam, c.triad, OrientationStrategy::kFixedTravel, c.theta_ref);
      double spin_ft = 0.0;
      double peak = 0.0;
      for (int k = 0; k < n; ++k) {
        const double th = th0 + 2.0 * kPi * k / n;
        spin_ft += angular_rate(ft.jet(th)).dot(c.triad.up) * 2.0 * kPi / n;
        peak = std::max(peak, std::abs(angular_rate(bp.jet(th)).dot(c.triad.up)));
      }
      EXPECT_NEAR(spin - spin_ft, 2.0 * kPi, 1e-9);
      std::cout << "min-rotation: max |twist| " << max_abs << " rad, integral of omega.up " << spin
                << " rad, peak |omega.up|/theta_dot " << peak << ", torch yaw over a turn "
                << bp.torch_yaw(th1) - bp.torch_yaw(th0) << " rad\n";
    }
    // Several turns keep adding the same yaw (periodic extension of the table).
    EXPECT_NEAR(bp.fixed_travel_yaw(th0 + 4.0 * kPi + 0.3) - bp.fixed_travel_yaw(th0 + 0.3), -4.0 * kPi, 1e-10);
    EXPECT_NEAR(bp.fixed_travel_yaw(th0 - 2.0 * kPi + 0.3) - bp.fixed_travel_yaw(th0 + 0.3), 2.0 * kPi, 1e-10);
  }
}

TEST(BoatPosture, FixedTravelTurnsAboutZoNotInHeadingOfZo) {
  // Physical picture: the lower pipe's axis x_o sweeps once around the vertical, while the
  // upper pipe's axis z_o stays leaning towards +side (its heading does not wind).
  const Seam seam(kR, kr);
  const BoatPosture bp(seam, WorldTriad{}, OrientationStrategy::kFixedTravel, 0.0);
  auto winding = [&](int axis) {
    double prev = 0.0;
    double acc = 0.0;
    for (int k = 0; k <= 2000; ++k) {
      const Vec3 v = bp.rotation(2.0 * kPi * k / 2000) * Vec3::Unit(axis);
      const double hd = std::atan2(v.y(), v.x());
      if (k > 0) acc += wrap_pi(hd - prev);
      prev = hd;
    }
    return acc;
  };
  EXPECT_NEAR(std::abs(winding(0)), 2.0 * kPi, 1e-9);
  EXPECT_NEAR(winding(2), 0.0, 1e-9);
}

TEST(BoatPosture, MinRotationUndefinedNearEqualRadii) {
  // r -> R: at theta_ref = pi/2 the bisector at 3 pi/2 is nearly opposite in the object, so the
  // tilt would turn `up` upside down and the twist about the vertical is undefined.
  const Seam seam(kR, kR * (1.0 - 1e-8));
  EXPECT_THROW(BoatPosture(seam, WorldTriad{}, OrientationStrategy::kMinRotation, kPi / 2.0), std::runtime_error);
  EXPECT_NO_THROW(BoatPosture(seam, WorldTriad{}, OrientationStrategy::kFixedTravel, kPi / 2.0));
}

}  // namespace
}  // namespace coweld
