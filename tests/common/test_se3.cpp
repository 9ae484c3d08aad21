// SE(3) helpers against closed forms and invariants.
#include "common/math/rpy_angles.hpp"
#include "common/math/se3.hpp"

#include <gtest/gtest.h>

#include <random>

namespace coweld {
namespace {

TEST(Se3, SkewIsCrossProduct) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int k = 0; k < 100; ++k) {
    const Vec3 r(u(rng), u(rng), u(rng));
    const Vec3 v(u(rng), u(rng), u(rng));
    EXPECT_LT((skew(r) * v - r.cross(v)).norm(), 1e-14);
    EXPECT_LT((skew(r) + skew(r).transpose()).norm(), 1e-15);
  }
}

TEST(Se3, ExpLogRoundTrip) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    Vec3 w(u(rng), u(rng), u(rng));
    w *= (kPi - 1e-6) * std::abs(u(rng)) / w.norm();
    const Mat3 r = exp_so3(w);
    EXPECT_LT((r.transpose() * r - Mat3::Identity()).norm(), 1e-14);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-14);
    EXPECT_LT((log_so3(r) - w).norm(), 1e-9) << w.transpose();
  }
}

TEST(Se3, RpyMatchesElementaryRotations) {
  const double roll = 0.3, pitch = -0.7, yaw = 2.1;
  const Mat3 r = rpy(roll, pitch, yaw);
  // Column 0 of Rz(y)Ry(p)Rx(r) in closed form.
  EXPECT_NEAR(r(0, 0), std::cos(yaw) * std::cos(pitch), 1e-15);
  EXPECT_NEAR(r(1, 0), std::sin(yaw) * std::cos(pitch), 1e-15);
  EXPECT_NEAR(r(2, 0), -std::sin(pitch), 1e-15);
  EXPECT_NEAR(r(2, 1), std::cos(pitch) * std::sin(roll), 1e-15);
}

TEST(Se3, WrapPi) {
  EXPECT_NEAR(wrap_pi(3.0 * kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_pi(-kPi), kPi, 1e-12);
  EXPECT_NEAR(wrap_pi(0.5 - 4.0 * kPi), 0.5, 1e-12);
}

TEST(Se3, WrenchAdjointPreservesPower) {
  // A wrench moved between frames does the same work on the same rigid twist.
  const Pose t = make_pose(rpy(0.1, 0.2, 0.3), Vec3(0.4, -0.5, 0.6));
  Vec6 wrench_b;
  wrench_b << 1.0, -2.0, 3.0, 0.5, 0.25, -0.75;
  Vec6 twist_b;  // [v; w] of frame b at its origin, in b
  twist_b << 0.3, 0.1, -0.2, 0.05, -0.4, 0.2;
  Vec6 twist_a;  // the same motion at a's origin, in a: v_a = R v_b + p x (R w_b)
  twist_a.tail<3>() = t.linear() * twist_b.tail<3>();
  twist_a.head<3>() = t.linear() * twist_b.head<3>() + t.translation().cross(twist_a.tail<3>());
  const Vec6 wrench_a = wrench_adjoint(t) * wrench_b;
  EXPECT_NEAR(wrench_a.dot(twist_a), wrench_b.dot(twist_b), 1e-12);
}

}  // namespace
}  // namespace coweld

namespace coweld {
namespace {

TEST(Se3, RpyAnglesInvertRpy) {
  for (double r = -3.0; r <= 3.0; r += 0.7) {
    for (double p = -1.5; p <= 1.5; p += 0.3) {
      for (double y = -3.0; y <= 3.0; y += 0.9) {
        const Vec3 a = rpy_angles(rpy(r, p, y));
        EXPECT_NEAR(a[0], r, 1e-12);
        EXPECT_NEAR(a[1], p, 1e-12);
        EXPECT_NEAR(a[2], y, 1e-12);
      }
    }
  }
  // At pitch +-90 deg the angles are not unique; the matrix must still come back.
  for (const double p : {kPi / 2, -kPi / 2}) {
    const Mat3 m = rpy(0.4, p, -0.3);
    const Vec3 a = rpy_angles(m);
    EXPECT_LT((rpy(a[0], a[1], a[2]) - m).norm(), 1e-9);
  }
}

}  // namespace
}  // namespace coweld
