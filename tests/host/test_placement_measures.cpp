// DATBDMM, worst-direction manipulability and GJE against closed forms.
#include "host/plan/placement_measures.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <random>
#include <vector>

namespace coweld::plan {
namespace {

Mat36 random_jacobian(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Mat36 j;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 6; ++c) j(r, c) = u(rng);
  return j;
}

TEST(PlacementMeasures, IdentityArmsGiveHalf) {
  // J = [I 0] for both arms: J J^T = I, J_vc = 2 I, (u^T J_vc u)^-1 = 1/2 in every direction.
  Mat36 j = Mat36::Zero();
  j.leftCols<3>() = Mat3::Identity();
  const std::vector<Mat36> arms{j, j};
  EXPECT_DOUBLE_EQ(directional_manipulability(arms, Vec3::UnitX()), 0.5);
  EXPECT_DOUBLE_EQ(directional_manipulability(arms, Vec3(0.6, 0.0, 0.8)), 0.5);
  EXPECT_DOUBLE_EQ(worst_direction_manipulability(arms), 0.5);
}

TEST(PlacementMeasures, ScaledArmEllipsoid) {
  // Arm 1 is 3x faster along x, arm 2 is the identity: along x, J_vc = 1/9 + 1 -> 0.9.
  Mat36 j1 = Mat36::Zero();
  j1.leftCols<3>() = Vec3(3.0, 1.0, 1.0).asDiagonal();
  Mat36 j2 = Mat36::Zero();
  j2.leftCols<3>() = Mat3::Identity();
  const std::vector<Mat36> arms{j1, j2};
  EXPECT_NEAR(directional_manipulability(arms, Vec3::UnitX()), 1.0 / (1.0 / 9.0 + 1.0), 1e-15);
  EXPECT_NEAR(directional_manipulability(arms, Vec3::UnitY()), 0.5, 1e-15);
  EXPECT_NEAR(worst_direction_manipulability(arms), 0.5, 1e-15);  // y and z are the worst
}

TEST(PlacementMeasures, MatchesExplicitInverseOnRandomArms) {
  std::mt19937 rng(7);
  for (int k = 0; k < 100; ++k) {
    const std::vector<Mat36> arms{random_jacobian(rng), random_jacobian(rng), random_jacobian(rng)};
    Mat3 ref = Mat3::Zero();
    for (const auto& j : arms) ref += (j * j.transpose()).inverse();
    Vec3 u = Vec3::Random().normalized();
    EXPECT_NEAR(directional_manipulability(arms, u), 1.0 / (u.transpose() * ref * u), 1e-9);
    const Eigen::SelfAdjointEigenSolver<Mat3> es(ref);
    EXPECT_NEAR(worst_direction_manipulability(arms), 1.0 / es.eigenvalues().maxCoeff(), 1e-9);
    // The worst direction bounds every direction from below.
    EXPECT_LE(worst_direction_manipulability(arms), directional_manipulability(arms, u) * (1 + 1e-12));
  }
}

TEST(PlacementMeasures, SingularArmScoresZero) {
  Mat36 j = Mat36::Zero();
  j(0, 0) = 1.0;
  j(1, 1) = 1.0;  // no z motion at all
  Mat36 ok = Mat36::Zero();
  ok.leftCols<3>() = Mat3::Identity();
  const std::vector<Mat36> arms{j, ok};
  EXPECT_EQ(directional_manipulability(arms, Vec3::UnitX()), 0.0);
  EXPECT_EQ(worst_direction_manipulability(arms), 0.0);
}

TEST(PlacementMeasures, JointExercise) {
  std::vector<Joints> q(3, Joints::Zero());
  q[1][0] = 0.1;
  q[2][0] = 0.3;
  q[2][5] = -0.2;
  Joints w = Joints::Ones();
  w[5] = 0.5;
  // (0.1)^2 + (0.2)^2 + 0.5 * (0.2)^2
  EXPECT_NEAR(joint_exercise(q, w), 0.01 + 0.04 + 0.02, 1e-15);
  EXPECT_EQ(joint_exercise(std::span<const Joints>(q.data(), 1), w), 0.0);
}

}  // namespace
}  // namespace coweld::plan
