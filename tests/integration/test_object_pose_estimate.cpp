// The object-pose estimate (common/control/object_pose_estimate.hpp) and what the pipeline does with
// it: the estimate undoes a crafted grasp deflection exactly, and the simulator's own grasp
// model (board/sim CellPlant: spring rest pose, sign of the wrench, the sensor's frame) gives
// back the object's pose; the pipeline without the grasp stiffness is bit for bit what it was
// before the estimate existed; with it, the welding robot's target moves to the estimated
// object without a step when the chain closes and fades back when it opens.
#include "support/alloc_counter.hpp"
#include "board/sim/cell_plant.hpp"
#include "common/math/opw_kinematics.hpp"
#include "common/control/control_pipeline.hpp"
#include "common/control/object_pose_estimate.hpp"
#include "support/pipeline_scenario.hpp"
#include "support/test_robots.hpp"

#include <gtest/gtest.h>

#include <random>

namespace coweld {
namespace {

Pose random_pose(std::mt19937& g, double reach) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Vec3 w(u(g), u(g), u(g));
  return make_pose(exp_so3(2.0 * w), reach * Vec3(u(g), u(g), u(g)));
}

double pose_distance(const Pose& a, const Pose& b) {
  return (a.translation() - b.translation()).norm() + log_so3(a.linear() * b.linear().transpose()).norm();
}

TEST(ObjectPoseEstimate, UndoesACraftedDeflection) {
  std::mt19937 g(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const Pose t_wo = random_pose(g, 1.0);
    const Pose t_o_grip = random_pose(g, 0.2);
    Vec6 k;
    k << 3000 + 4000 * (u(g) + 1), 3000 + 4000 * (u(g) + 1), 3000 + 4000 * (u(g) + 1), 20 + 40 * (u(g) + 1),
        20 + 40 * (u(g) + 1), 20 + 40 * (u(g) + 1);
    // The spring turned by dth and stretched by dp (both in TCP axes) from its rest pose, the
    // grip: R_tcp = R_grip exp(dth), p_tcp = p_grip + R_tcp dp.
    const Vec3 dp = 0.003 * Vec3(u(g), u(g), u(g));
    const Vec3 dth = 0.02 * Vec3(u(g), u(g), u(g));
    const Pose t_w_tcp = t_wo * t_o_grip * rotation(exp_so3(dth)) * translation(dp);
    Vec6 wrench;  // what the robot applies to the object: pulled towards the TCP
    wrench << k.head<3>().cwiseProduct(dp), k.tail<3>().cwiseProduct(dth);
    const Pose est = object_pose_estimate(t_w_tcp, wrench, k, t_o_grip);
    ASSERT_LT(pose_distance(est, t_wo), 1e-12) << trial;
    // Sign check: ignoring the wrench is off by the deflection.
    const Pose naive = t_w_tcp * t_o_grip.inverse();
    EXPECT_GT(pose_distance(naive, t_wo), 0.5 * dp.norm());
  }
}

TEST(ObjectPoseEstimate, StiffnessValidity) {
  EXPECT_TRUE(grasp_stiffness_valid((Vec6() << 5e3, 5e3, 5e3, 50, 50, 50).finished()));
  EXPECT_FALSE(grasp_stiffness_valid(Vec6::Zero()));
  EXPECT_FALSE(grasp_stiffness_valid((Vec6() << 5e3, 5e3, 0, 50, 50, 50).finished()));
  EXPECT_FALSE(grasp_stiffness_valid((Vec6() << 5e3, 5e3, -1, 50, 50, 50).finished()));
  EXPECT_FALSE(grasp_stiffness_valid((Vec6() << 5e3, 5e3, 5e3, 50, 50, std::nan("")).finished()));
}

TEST(ObjectPoseEstimate, LowPassMovesAFractionAlongTheGeodesic) {
  Pose f = Pose::Identity();
  const Pose target = make_pose(rot_z(0.2), Vec3(0.01, -0.02, 0.03));
  low_pass_pose(target, 0.25, f);
  EXPECT_LT((f.translation() - 0.25 * target.translation()).norm(), 1e-15);
  EXPECT_LT((log_so3(f.linear()) - Vec3(0.0, 0.0, 0.05)).norm(), 1e-14);
  for (int i = 0; i < 200; ++i) low_pass_pose(target, 0.25, f);
  EXPECT_LT(pose_distance(f, target), 1e-12);
}

// The simulator's grasp: attach the gripper where the TCP is, move the robot with the object held
// in the fixture, read the wrist sensor. The estimate from the measured joints and the reading
// must give back the (fixed) object pose. Dampers off so that the reading is the spring alone.
TEST(ObjectPoseEstimate, AgreesWithTheSimulatorsGraspModel) {
  sim::PlantConfig pc;
  pc.grasp.stiffness = 5e3;
  pc.grasp.rotational_stiffness = 50.0;
  pc.grasp.damping = 0.0;
  pc.grasp.rotational_damping = 0.0;
  pc.ft.noise.setZero();
  pc.ft.bias.setZero();
  pc.encoder_resolution = 0.0;
  pc.object_mass = 0.2;
  pc.object_inertia = Mat3::Identity() * 1e-3;
  pc.object_pose0 = make_pose(rpy(0.1, -0.2, 0.3), Vec3(0.9, 0.05, 0.6));
  sim::PlantRobotSetup s;
  s.model = test::er16_1600();
  s.model.tool = translation(Vec3(0.0, 0.0, 0.15));
  for (int i = 0; i < 6; ++i) s.model.limits.max_acceleration[i] = 10.0;
  s.real_base = make_pose(rot_z(0.05), Vec3(0.01, -0.02, 0.0));
  s.q0 << 0.1, 0.2, -0.1, 0.3, 1.2, -0.4;
  s.has_ft_sensor = true;
  // The gripper closes 1 mm and a little off the planned grip: the estimate must use where
  // it really closed, which for a trusted robot is where it was told to.
  const Pose tcp0 = s.real_base * tool_pose(s.model, s.q0);
  s.grip_in_object = pc.object_pose0.inverse() * tcp0 * make_pose(rot_x(0.01), Vec3(0.001, 0.0, 0.0));
  sim::CellPlant plant(pc, {s});
  plant.advance(0.05);
  plant.attach(0);
  const Pose t_o_closed = pc.object_pose0.inverse() * plant.tcp_pose_world(0);
  Joints q1 = s.q0;
  q1 += (Joints() << 2e-3, -1.5e-3, 1e-3, 4e-3, -3e-3, 5e-3).finished();
  plant.command(0, q1);
  plant.advance(2.0);
  Vec6 f;
  ASSERT_GT(plant.read_ft(0, f), 0);
  plant.advance(0.01);
  ASSERT_GT(plant.read_ft(0, f), 0);
  ASSERT_GT(f.head<3>().norm(), 5.0);  // a real load: several mm of deflection
  ASSERT_GT(f.tail<3>().norm(), 0.1);
  const Pose t_w_tcp = s.real_base * tool_pose(s.model, plant.encoder(0));
  const Vec6 k = (Vec6() << 5e3, 5e3, 5e3, 50, 50, 50).finished();
  const Pose est = object_pose_estimate(t_w_tcp, f, k, t_o_closed);
  EXPECT_LT(pose_distance(est, plant.object_pose()), 1e-9);
  EXPECT_LT(pose_distance(est, pc.object_pose0), 1e-9);
  // The wrench the sensor reads is the one the robot applies to the object (world, at the grip).
  const Vec6 hw = plant.grasp_wrench_world(0);
  EXPECT_LT((t_w_tcp.linear() * f.head<3>() - hw.head<3>()).norm(), 1e-9);
}

// Without the grasp stiffness the pipeline is the one before the estimate existed: the hash of
// every output bit of the synthetic scenario, recorded with the pipeline of commit 73801bf (the
// last without the estimate; compiled from that tree with this header, -O3, x86-64 baseline).
TEST(ObjectPoseEstimate, PipelineWithoutStiffnessIsBitIdenticalToBefore) {
  const test::PipelineScenario s;
  ASSERT_TRUE(s.config.grasp_stiffness.isZero(0.0));
  ControlPipeline p;
  ASSERT_TRUE(p.configure(s.config));
  EXPECT_EQ(s.run(p), 0xb566588fd762b15eull);
}

TEST(ObjectPoseEstimate, PipelineRejectsPartialStiffness) {
  test::PipelineScenario s;
  s.config.grasp_stiffness << 5e3, 5e3, 0.0, 50, 50, 50;
  ControlPipeline p;
  EXPECT_FALSE(p.configure(s.config));
  s.config.grasp_stiffness << 5e3, 5e3, 5e3, 50, 50, 50;
  EXPECT_TRUE(p.configure(s.config));
}

// With the stiffness: the transfer robots are untouched (the estimate only moves the welders),
// the welder's target is the estimated object times the planned torch pose once the filter has
// settled, and there is no step in its commands when the chain closes or opens.
TEST(ObjectPoseEstimate, WelderFollowsTheEstimateWithoutSteps) {
  const test::PipelineScenario s;
  test::PipelineScenario with;
  with.config.grasp_stiffness << 5e3, 5e3, 5e3, 50, 50, 50;
  ControlPipeline off, on;
  ASSERT_TRUE(off.configure(s.config));
  ASSERT_TRUE(on.configure(with.config));
  std::vector<PipelineOutput> a, b;  // without, with the estimate
  std::vector<PipelineMeasurement> ms;
  std::vector<PipelineSetpoint> sps;
  s.run(off, [&](int, const PipelineSetpoint&, const PipelineMeasurement&, const PipelineOutput& o) { a.push_back(o); });
  with.run(on, [&](int, const PipelineSetpoint& sp, const PipelineMeasurement& m, const PipelineOutput& o) {
    b.push_back(o);
    ms.push_back(m);
    sps.push_back(sp);
  });
  ASSERT_EQ(a.size(), b.size());
  const auto n = a.size();
  double max_diff = 0.0;
  std::vector<Joints> diff(n);  // what the estimate adds to the welder's command
  for (std::size_t k = 0; k < n; ++k) {
    ASSERT_EQ(b[k].status, PipelineStatus::kOk) << k;
    for (std::size_t r = 0; r < 2; ++r) ASSERT_EQ(a[k].q_cmd[r], b[k].q_cmd[r]) << "transfer robot " << r << " cycle " << k;
    diff[k] = b[k].q_cmd[2] - a[k].q_cmd[2];
    max_diff = std::max(max_diff, diff[k].cwiseAbs().maxCoeff());
    const bool closed = sps[k].closed_chain;
    if (!closed) {
      // Outside the chain the welder's object frame is T_mr itself.
      EXPECT_EQ(b[k].t_wo_weld.matrix(), b[k].t_wo_corrected.matrix()) << k;
    }
  }
  EXPECT_GT(max_diff, 1e-3);  // the estimate moved the welder
  // It comes in smoothly when the chain closes: nothing at the first closed cycle, then a
  // growth with no step (the blend's smoothstep starts with zero slope).
  const auto close = static_cast<std::size_t>(test::PipelineScenario::kClose);
  EXPECT_EQ(diff[close - 1].cwiseAbs().maxCoeff(), 0.0);
  EXPECT_LT(diff[close].cwiseAbs().maxCoeff(), 1e-3 * max_diff);
  for (std::size_t k = close; k < close + 10; ++k) {
    EXPECT_LE((diff[k + 1] - diff[k]).cwiseAbs().maxCoeff(), (diff[k + 2] - diff[k + 1]).cwiseAbs().maxCoeff() + 1e-12) << k;
  }
  // After the chain opens and the blend time has passed, the welder is back on the plan.
  const std::size_t after = static_cast<std::size_t>(test::PipelineScenario::kOpen) +
                            static_cast<std::size_t>(std::ceil(kReleaseBlendTime / s.config.dt)) + 2;
  ASSERT_LT(after, n);
  EXPECT_LT((b[after].q_cmd[2] - a[after].q_cmd[2]).cwiseAbs().maxCoeff(), 1e-12);
  // Settled (many filter time constants after the close): the welder's object frame is the
  // filter of the estimate's deviation from T_mr; check it against the estimate itself.
  const std::size_t k = static_cast<std::size_t>(test::PipelineScenario::kOpen) - 1;
  const PipelineRobot& r1 = with.config.robots[0];
  const Pose tcp1 = r1.base * tool_pose(*r1.model, ms[k].q[0]);
  const Pose est = object_pose_estimate(tcp1, ms[k].wrench_tcp[0], with.config.grasp_stiffness, r1.grip_in_object);
  // The filter lags a slowly varying estimate by ~ time constant x its rate: well under 0.1 mm.
  EXPECT_LT((b[k].t_wo_weld.translation() - est.translation()).norm(), 1e-4);
  EXPECT_LT(log_so3(b[k].t_wo_weld.linear() * est.linear().transpose()).norm(), 1e-4);
}

TEST(ObjectPoseEstimate, StepWithTheEstimateDoesNotAllocate) {
  test::PipelineScenario s;
  s.config.grasp_stiffness << 5e3, 5e3, 5e3, 50, 50, 50;
  ControlPipeline p;
  ASSERT_TRUE(p.configure(s.config));
  long allocations = -1;
  s.run(p, [&](int k, const PipelineSetpoint& sp, const PipelineMeasurement& m, const PipelineOutput&) {
    if (k != test::PipelineScenario::kClose + 50) return;
    PipelineOutput out;
    test::AllocCounter counter;
    for (int i = 0; i < 100; ++i) p.step(sp, m, out);
    allocations = counter.count();
  });
  EXPECT_EQ(allocations, 0);
}

}  // namespace
}  // namespace coweld
