// Grip matrix, load distribution and measured split (Eq. 15-19, 22) for N = 1..4 robots,
// against invariants (W W_dag = I, W V = 0, projector, rank), the paper's printed N = 2
// matrices and a direct Newton-Euler sum.
#include "common/control/grip_matrix.hpp"

#include <gtest/gtest.h>

#include <random>

namespace coweld {
namespace {

using MatX = Eigen::MatrixXd;
using VecX = Eigen::VectorXd;

GraspSet random_grasps(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  GraspSet g;
  g.count = n;
  for (int i = 0; i < n; ++i) g.r[static_cast<std::size_t>(i)] = Vec3(u(rng), u(rng), u(rng));
  return g;
}

VecX random_vec(int n, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-50.0, 50.0);
  VecX v(n);
  for (int i = 0; i < n; ++i) v[i] = u(rng);
  return v;
}

class GripMatrixN : public ::testing::TestWithParam<int> {};

TEST_P(GripMatrixN, PseudoInverseIsRightInverse) {
  std::mt19937 rng(10 + static_cast<unsigned>(GetParam()));
  for (int t = 0; t < 50; ++t) {
    const GraspSet g = random_grasps(GetParam(), rng);
    const MatX w = grip_matrix(g);
    const MatX wd = grip_pinv(g);
    ASSERT_EQ(w.rows(), 6);
    ASSERT_EQ(w.cols(), 6 * GetParam());
    ASSERT_EQ(wd.rows(), 6 * GetParam());
    EXPECT_LT((w * wd - MatX::Identity(6, 6)).norm(), 1e-13);
  }
}

TEST_P(GripMatrixN, InternalBasisSpansNullSpace) {
  const int n = GetParam();
  std::mt19937 rng(20 + static_cast<unsigned>(n));
  for (int t = 0; t < 50; ++t) {
    const GraspSet g = random_grasps(n, rng);
    const MatX w = grip_matrix(g);
    const MatX v = internal_basis(g);
    ASSERT_EQ(v.rows(), 6 * n);
    ASSERT_EQ(v.cols(), 6 * (n - 1));
    EXPECT_LT((w * v).norm(), 1e-13);
    // Rank 6(N-1) = dim null(W) (W has full row rank 6): V spans all internal wrenches.
    Eigen::JacobiSVD<MatX> svd_w(w);
    EXPECT_GT(svd_w.singularValues().minCoeff(), 1e-3);
    if (n > 1) {
      Eigen::FullPivLU<MatX> lu(v);
      EXPECT_EQ(lu.rank(), 6 * (n - 1));
    }
  }
}

TEST_P(GripMatrixN, ExternalProjectorIsIdempotentWithNullSpaceV) {
  const int n = GetParam();
  std::mt19937 rng(30 + static_cast<unsigned>(n));
  for (int t = 0; t < 30; ++t) {
    const GraspSet g = random_grasps(n, rng);
    const MatX w = grip_matrix(g);
    const MatX wd = grip_pinv(g);
    const MatX p = external_projector(g);
    const MatX q = internal_projector(g);
    EXPECT_LT((p - wd * w).norm(), 1e-12);  // block-wise build == product
    EXPECT_LT((p * p - p).norm(), 1e-12);
    EXPECT_LT((q * q - q).norm(), 1e-12);
    EXPECT_LT((p + q - MatX::Identity(6 * n, 6 * n)).norm(), 1e-13);
    EXPECT_LT((p * internal_basis(g)).norm(), 1e-12);
    Eigen::FullPivLU<MatX> lu(p);
    EXPECT_EQ(lu.rank(), 6);
  }
}

TEST_P(GripMatrixN, DistributionReproducesResultant) {
  const int n = GetParam();
  std::mt19937 rng(40 + static_cast<unsigned>(n));
  for (int t = 0; t < 50; ++t) {
    const GraspSet g = random_grasps(n, rng);
    const Vec6 h_m = random_vec(6, rng);
    const InternalStack h_i = random_vec(6 * (n - 1), rng);
    WrenchSplit d;
    ASSERT_EQ(distribute(g, h_m, h_i, d), GripStatus::kOk);
    const WrenchStack h = d.external + d.internal;
    // Block-wise result == matrix form of Eq. 17.
    const VecX h_ref = grip_pinv(g) * h_m + internal_basis(g) * VecX(h_i);
    EXPECT_LT((VecX(h) - h_ref).norm(), 1e-11);
    // Independent reference: Newton-Euler sums (Eq. 14) of the per-robot wrenches.
    Vec3 f = Vec3::Zero();
    Vec3 m = Vec3::Zero();
    for (int i = 0; i < n; ++i) {
      const Vec3 fi = h.segment<3>(6 * i);
      f += fi;
      m += h.segment<3>(6 * i + 3) + g.r[static_cast<std::size_t>(i)].cross(fi);
    }
    EXPECT_LT((f - h_m.head<3>()).norm(), 1e-11);
    EXPECT_LT((m - h_m.tail<3>()).norm(), 1e-11);
    Vec6 res;
    ASSERT_EQ(resultant(g, h, res), GripStatus::kOk);
    EXPECT_LT((res - h_m).norm(), 1e-11);
    EXPECT_LT((VecX(res) - grip_matrix(g) * VecX(h)).norm(), 1e-11);
  }
}

TEST_P(GripMatrixN, MeasuredSplitSeparatesPureWrenches) {
  const int n = GetParam();
  std::mt19937 rng(50 + static_cast<unsigned>(n));
  for (int t = 0; t < 50; ++t) {
    const GraspSet g = random_grasps(n, rng);
    const Vec6 h_m = random_vec(6, rng);
    const InternalStack h_i = random_vec(6 * (n - 1), rng);
    WrenchSplit d;
    ASSERT_EQ(distribute(g, h_m, h_i, d), GripStatus::kOk);

    WrenchSplit s;
    // Pure internal: no external part.
    ASSERT_EQ(split_measured(g, d.internal, s), GripStatus::kOk);
    EXPECT_LT(s.external.norm(), 1e-11);
    EXPECT_LT((s.internal - d.internal).norm(), 1e-11);
    // Pure external: no internal part.
    ASSERT_EQ(split_measured(g, d.external, s), GripStatus::kOk);
    EXPECT_LT(s.internal.norm(), 1e-11);
    EXPECT_LT((s.external - d.external).norm(), 1e-11);
    // Mixed: recovers both parts; and equals the matrix form of Eq. 22 for any h_r.
    ASSERT_EQ(split_measured(g, d.external + d.internal, s), GripStatus::kOk);
    EXPECT_LT((s.external - d.external).norm(), 1e-10);
    EXPECT_LT((s.internal - d.internal).norm(), 1e-10);
    const VecX h_r = random_vec(6 * n, rng);
    ASSERT_EQ(split_measured(g, WrenchStack(h_r), s), GripStatus::kOk);
    const VecX ext_ref = grip_pinv(g) * (grip_matrix(g) * h_r);
    EXPECT_LT((VecX(s.external) - ext_ref).norm(), 1e-11);
    EXPECT_LT((VecX(s.internal) - (h_r - ext_ref)).norm(), 1e-11);
  }
}

INSTANTIATE_TEST_SUITE_P(Robots, GripMatrixN, ::testing::Values(1, 2, 3, 4));

TEST(GripMatrix, TwoRobotsMatchPaperEquations) {
  // Paper Eq. 15, 18 (last block -S(r2), corrected) and 19 typed in by hand.
  const Vec3 r1(0.12, -0.05, 0.03);
  const Vec3 r2(-0.02, 0.09, -0.11);
  GraspSet g;
  g.count = 2;
  g.r = {r1, r2, Vec3::Zero(), Vec3::Zero()};
  const Mat3 i3 = Mat3::Identity();
  const Mat3 z3 = Mat3::Zero();
  const Mat3 s1 = skew(r1);
  const Mat3 s2 = skew(r2);
  Eigen::Matrix<double, 6, 12> w;
  w << i3, z3, i3, z3,  //
      s1, i3, s2, i3;
  Eigen::Matrix<double, 12, 6> wd;
  wd << i3, z3,  //
      -s1, i3,   //
      i3, z3,    //
      -s2, i3;
  wd *= 0.5;
  Eigen::Matrix<double, 12, 6> v;
  v << i3, z3,  //
      -s1, i3,  //
      -i3, z3,  //
      s2, -i3;
  EXPECT_LT((grip_matrix(g) - w).norm(), 1e-15);
  EXPECT_LT((grip_pinv(g) - wd).norm(), 1e-15);
  EXPECT_LT((internal_basis(g) - v).norm(), 1e-15);

  // The paper's printed W_dag (+S(r2) in the last block) is not a right inverse: keep the
  // typo detectable.
  Eigen::Matrix<double, 12, 6> wd_printed = wd;
  wd_printed.block<3, 3>(9, 0) = 0.5 * s2;
  EXPECT_GT((w * wd_printed - Mat6::Identity()).norm(), 1e-3);
}

TEST(GripMatrix, SqueezeBetweenTwoRobotsIsInternal) {
  // Two robots on the x axis pressing towards each other with 15 N: W h = 0, all internal.
  GraspSet g;
  g.count = 2;
  g.r[0] = Vec3(-0.1, 0.0, 0.0);
  g.r[1] = Vec3(0.1, 0.0, 0.0);
  WrenchStack h(12);
  h.setZero();
  h[0] = 15.0;   // robot 1 pushes +x
  h[6] = -15.0;  // robot 2 pushes -x
  WrenchSplit s;
  ASSERT_EQ(split_measured(g, h, s), GripStatus::kOk);
  EXPECT_LT(s.external.norm(), 1e-14);
  EXPECT_LT((s.internal - h).norm(), 1e-14);
  // The paper's h_i = [0, 0, 15, 0, 0, 0] maps to +-15 N along z at the two contacts.
  InternalStack h_i(6);
  h_i << 0.0, 0.0, 15.0, 0.0, 0.0, 0.0;
  WrenchSplit d;
  ASSERT_EQ(distribute(g, Vec6::Zero(), h_i, d), GripStatus::kOk);
  EXPECT_NEAR(d.internal[2], 15.0, 1e-14);
  EXPECT_NEAR(d.internal[8], -15.0, 1e-14);
}

TEST(GripMatrix, GraspSetFromPoses) {
  const Pose t_w_m = make_pose(rpy(0.3, -0.2, 1.1), Vec3(0.5, -0.75, 0.4));
  const std::array<Pose, 2> t_m_c = {translation(Vec3(-0.1, 0.02, 0.0)),
                                     make_pose(rot_x(0.4), Vec3(0.0, 0.0, 0.09))};
  GraspSet g;
  ASSERT_EQ(make_grasp_set(t_w_m, t_m_c, g), GripStatus::kOk);
  ASSERT_EQ(g.count, 2);
  for (std::size_t i = 0; i < 2; ++i) {
    // Lever = world contact position minus world centre of mass.
    const Vec3 ref = (t_w_m * t_m_c[i]).translation() - t_w_m.translation();
    EXPECT_LT((g.r[i] - ref).norm(), 1e-14);
  }
}

TEST(GripMatrix, RejectsBadInput) {
  GraspSet g;
  g.count = 0;
  EXPECT_EQ(check(g), GripStatus::kBadRobotCount);
  g.count = kMaxTransferRobots + 1;
  EXPECT_EQ(check(g), GripStatus::kBadRobotCount);
  EXPECT_EQ(grip_matrix(g).cols(), 0);
  WrenchSplit s;
  WrenchStack h(12);
  h.setZero();
  EXPECT_EQ(split_measured(g, h, s), GripStatus::kBadRobotCount);
  g.count = 3;
  EXPECT_EQ(split_measured(g, h, s), GripStatus::kBadSize);
  InternalStack h_i(6);
  h_i.setZero();
  EXPECT_EQ(distribute(g, Vec6::Zero(), h_i, s), GripStatus::kBadSize);
  EXPECT_STRNE(to_string(GripStatus::kBadSize), "");
  std::array<Pose, kMaxTransferRobots + 1> too_many{};
  EXPECT_EQ(make_grasp_set(Pose::Identity(), too_many, g), GripStatus::kBadRobotCount);
}

}  // namespace
}  // namespace coweld
