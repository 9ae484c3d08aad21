// Jacobians against central finite differences of FK, manipulability against singular values.
#include "common/math/jacobian.hpp"

#include "common/math/opw_kinematics.hpp"
#include "support/test_robots.hpp"

#include <gtest/gtest.h>

#include <Eigen/SVD>

#include <random>

namespace coweld {
namespace {

using test::er16_1600;
using test::ier8_720;
using test::random_joints;

std::vector<RobotModel> robots_with_tools() {
  std::vector<RobotModel> r{er16_1600(), ier8_720()};
  // A long, bent tool so the TCP is far from the flange (errors in p - o_i would show).
  for (RobotModel& m : r) {
    m.flange = make_pose(rpy(0.0, 0.0, 0.3), Vec3(0.0, 0.0, 0.005));
    m.tool = make_pose(rpy(0.2, 0.6, -0.1), Vec3(0.03, -0.01, 0.35));
  }
  return r;
}

constexpr double kStep = 1e-6;

// Central differences: [dp; log(R+ R-^T)] / 2h per joint.
Mat6 numeric_jacobian(const RobotModel& m, const Joints& q) {
  Mat6 j;
  for (int i = 0; i < 6; ++i) {
    Joints qp = q, qm = q;
    qp[i] += kStep;
    qm[i] -= kStep;
    const Pose tp = tool_pose(m, qp);
    const Pose tm = tool_pose(m, qm);
    j.block<3, 1>(0, i) = (tp.translation() - tm.translation()) / (2 * kStep);
    j.block<3, 1>(3, i) = log_so3(tp.linear() * tm.linear().transpose()) / (2 * kStep);
  }
  return j;
}

TEST(Jacobian, MatchesFiniteDifferencesOfFk) {
  std::mt19937_64 rng(31);
  for (const RobotModel& m : robots_with_tools()) {
    for (int k = 0; k < 500; ++k) {
      const Joints q = random_joints(m, rng);
      const Mat6 j = geometric_jacobian(m, q);
      const Mat6 n = numeric_jacobian(m, q);
      ASSERT_LT((j - n).cwiseAbs().maxCoeff(), 1e-7) << m.name << " q " << q.transpose() << "\n" << j - n;
    }
  }
}

TEST(Jacobian, TranslationalJacobianOfAnAttachedPoint) {
  std::mt19937_64 rng(32);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (const RobotModel& m : robots_with_tools()) {
    for (int k = 0; k < 500; ++k) {
      const Joints q = random_joints(m, rng);
      const Vec3 point(u(rng), u(rng), 0.5 + u(rng));  // anywhere near the robot, in the base
      // The same material point in the tool frame, carried along by FK.
      const Vec3 in_tool = tool_pose(m, q).inverse(Eigen::Isometry) * point;
      Mat36 n;
      for (int i = 0; i < 6; ++i) {
        Joints qp = q, qm = q;
        qp[i] += kStep;
        qm[i] -= kStep;
        n.col(i) = (tool_pose(m, qp) * in_tool - tool_pose(m, qm) * in_tool) / (2 * kStep);
      }
      const Mat36 j = translational_jacobian(m, q, point);
      ASSERT_LT((j - n).cwiseAbs().maxCoeff(), 1e-7) << m.name;
      // At the TCP it is the top half of the geometric Jacobian.
      const Mat36 at_tcp = translational_jacobian(m, q, tool_pose(m, q).translation());
      ASSERT_LT((at_tcp - geometric_jacobian(m, q).topRows<3>()).cwiseAbs().maxCoeff(), 1e-14);
    }
  }
}

TEST(Jacobian, ManipulabilityIsTheProductOfSingularValues) {
  std::mt19937_64 rng(33);
  for (const RobotModel& m : robots_with_tools()) {
    for (int k = 0; k < 300; ++k) {
      const Joints q = random_joints(m, rng);
      const Mat6 j = geometric_jacobian(m, q);
      const Eigen::JacobiSVD<Mat6> svd(j);
      const double ref = svd.singularValues().prod();
      EXPECT_NEAR(manipulability(j), ref, 1e-12 + 1e-9 * ref) << m.name;
      const Mat36 jv = j.topRows<3>();
      // Dynamic size: GCC 12 sees a false "maybe uninitialized" in the fixed 3x6 JacobiSVD.
      const Eigen::MatrixXd jv_dynamic = jv;
      const Eigen::JacobiSVD<Eigen::MatrixXd> svd3(jv_dynamic);
      const double ref3 = svd3.singularValues().prod();
      EXPECT_NEAR(manipulability(jv), ref3, 1e-12 + 1e-9 * ref3) << m.name;
    }
  }
}

TEST(Jacobian, ManipulabilityVanishesAtSingularities) {
  std::mt19937_64 rng(34);
  for (const RobotModel& m : robots_with_tools()) {
    for (int k = 0; k < 100; ++k) {
      Joints q = random_joints(m, rng);
      const double regular = manipulability(geometric_jacobian(m, q));
      // Wrist singularity: theta5 = 0 lines J4 up with J6.
      q[4] = 0.0;
      const Mat6 j = geometric_jacobian(m, q);
      EXPECT_LT(manipulability(j), 1e-12) << m.name;
      EXPECT_LT(Eigen::JacobiSVD<Mat6>(j).singularValues()[5], 1e-12);
      // Elbow singularity: theta3 + psi3 = 0 stretches the arm.
      const double psi3 = std::atan2(m.opw.a2, m.opw.c3);
      q[4] = 0.5;
      q[2] = m.opw.sign_corrections[2] * (-psi3 + m.opw.offsets[2]);
      EXPECT_LT(manipulability(geometric_jacobian(m, q)), 1e-12) << m.name;
      (void)regular;
    }
    // And it is not zero in general (the test above could not pass on a zero function).
    const Joints q = (Joints() << 0.2, 0.3, -0.4, 0.5, 0.7, 0.1).finished();
    EXPECT_GT(manipulability(geometric_jacobian(m, q)), 1e-4) << m.name;
  }
}

}  // namespace
}  // namespace coweld
