// The shared control cycle: planned targets pass through untouched when the forces are as
// desired, excess internal force is relieved, and a step allocates nothing.
#include "support/alloc_counter.hpp"
#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "common/math/opw_kinematics.hpp"
#include "common/control/control_pipeline.hpp"
#include "host/plan/planner.hpp"
#include "host/sim/sim_runner.hpp"

#include <gtest/gtest.h>

#include <memory>

namespace coweld {
namespace {

class Pipeline : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    cell_ = std::make_unique<CellModel>(load_cell_file(resolve_cell_file("paper")));
    plan::PlanReport rep;
    plan::PlanOptions o;
    o.position = Vec3(0.6822, -0.9996, 0.6480);
    job_ = std::make_unique<Job>(plan::plan_job(*cell_, o, rep));
  }
  static void TearDownTestSuite() {
    job_.reset();
    cell_.reset();
  }
  void SetUp() override {
    // The simulator's own set-up; no correction limits, so the law is seen as it is.
    PipelineConfig c = sim::pipeline_config(*cell_, *job_, sim::Controller::kAdaptive);
    c.gains.outer_limits = ImpedanceLimits{};
    c.gains.inner_limits = ImpedanceLimits{};
    ASSERT_TRUE(pipeline_.configure(c));
    std::array<Joints, kMaxCellRobots> q0{};
    for (std::size_t r = 0; r < 3; ++r) q0[r] = job_->samples[k0_].robots[r].q;
    pipeline_.reset(q0);
  }
  // Setpoint k and the wrenches that exactly realise the desired distribution there.
  void setpoint(std::size_t k, PipelineSetpoint& sp, PipelineMeasurement& m, bool desired_forces) {
    const JobSample& s = job_->samples[k];
    sim::set_planned_motion(s, sp);
    sp.closed_chain = true;
    sp.internal_scale = 1.0;
    for (std::size_t r = 0; r < 3; ++r) {
      m.q[r] = s.robots[r].q;
      m.wrench_tcp[r].setZero();
    }
    if (!desired_forces) return;
    // One cycle with zero wrenches gives the desired split in the terms; feed it back.
    PipelineOutput probe;
    ControlPipeline copy = pipeline_;
    copy.step(sp, m, probe);
    for (std::size_t r = 0; r < 2; ++r) {
      const Pose tcp = cell_->robots[r].base * tool_pose(cell_->robots[r].model, m.q[r]);
      const Vec6 h = block(probe.terms.desired.external, static_cast<int>(r)) + block(probe.terms.desired.internal, static_cast<int>(r));
      m.wrench_tcp[r] << tcp.linear().transpose() * h.head<3>(), tcp.linear().transpose() * h.tail<3>();
    }
  }
  static std::unique_ptr<CellModel> cell_;
  static std::unique_ptr<Job> job_;
  static constexpr std::size_t k0_ = 2000;  // a welding sample
  ControlPipeline pipeline_;
};
std::unique_ptr<CellModel> Pipeline::cell_;
std::unique_ptr<Job> Pipeline::job_;

TEST_F(Pipeline, DesiredForcesLeaveThePlanUntouched) {
  // The impedance laws alone: without the object pose estimate (control.grasp_stiffness), the
  // welder follows T_mr, which equals the plan when the forces are as desired.
  PipelineConfig c = pipeline_.config();
  ASSERT_FALSE(c.grasp_stiffness.isZero(0.0)) << "the paper cell calibrates the grasp stiffness";
  c.grasp_stiffness.setZero();
  ControlPipeline plain;
  ASSERT_TRUE(plain.configure(c));
  std::array<Joints, kMaxCellRobots> q0{};
  for (std::size_t r = 0; r < 3; ++r) q0[r] = job_->samples[k0_].robots[r].q;
  plain.reset(q0);
  PipelineSetpoint sp;
  PipelineMeasurement m;
  PipelineOutput out;
  for (std::size_t k = k0_; k < k0_ + 50; ++k) {
    setpoint(k, sp, m, true);
    plain.step(sp, m, out);
    ASSERT_EQ(out.status, PipelineStatus::kOk) << to_string(out.status);
    for (std::size_t r = 0; r < 3; ++r) ASSERT_LT((out.q_cmd[r] - sp.q_plan[r]).cwiseAbs().maxCoeff(), 1e-6) << r;
  }
  EXPECT_LT(out.outer_offset.norm(), 1e-9);
  // With the estimate (the cell's configuration) the transfer robots are still on the plan;
  // the welder aims at the object where robot1's TCP and its squeezed grasp put it, which is
  // not where the plan has it (the grasp deflects by 15 N / k).
  for (std::size_t k = k0_; k < k0_ + 50; ++k) {
    setpoint(k, sp, m, true);
    pipeline_.step(sp, m, out);
    ASSERT_EQ(out.status, PipelineStatus::kOk) << to_string(out.status);
    for (std::size_t r = 0; r < 2; ++r) ASSERT_LT((out.q_cmd[r] - sp.q_plan[r]).cwiseAbs().maxCoeff(), 1e-6) << r;
  }
  EXPECT_GT((out.t_wo_weld.translation() - out.t_wo_corrected.translation()).norm(), 1e-6);
}

TEST_F(Pipeline, ExcessInternalForceIsRelieved) {
  PipelineSetpoint sp;
  PipelineMeasurement m;
  PipelineOutput out;
  Vec3 excess_world = Vec3::Zero();
  for (std::size_t k = k0_; k < k0_ + 20; ++k) {
    setpoint(k, sp, m, true);
    // Robot1 pushes 5 N more along its TCP z than desired, robot2 takes it back: internal.
    const Pose t1 = cell_->robots[0].base * tool_pose(cell_->robots[0].model, m.q[0]);
    const Pose t2 = cell_->robots[1].base * tool_pose(cell_->robots[1].model, m.q[1]);
    excess_world = 5.0 * t1.linear().col(2);
    m.wrench_tcp[0].head<3>() += t1.linear().transpose() * excess_world;
    m.wrench_tcp[1].head<3>() -= t2.linear().transpose() * excess_world;
    pipeline_.step(sp, m, out);
  }
  // Robot1's grasp target moved against its excess force, robot2's the other way.
  EXPECT_LT(out.inner_offset[0].head<3>().dot(excess_world), 0.0);
  EXPECT_GT(out.inner_offset[1].head<3>().dot(excess_world), 0.0);
  EXPECT_LT(out.outer_offset.head<3>().norm(), 1e-6);  // a pure internal error moves no object
}

TEST_F(Pipeline, AllocStepDoesNotAllocate) {
  PipelineSetpoint sp;
  PipelineMeasurement m;
  PipelineOutput out;
  setpoint(k0_, sp, m, true);
  m.wrench_tcp[0][2] += 1.0;
  long allocations = 0;
  {
    test::AllocCounter counter;
    for (int i = 0; i < 1000; ++i) pipeline_.step(sp, m, out);
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
}

}  // namespace
}  // namespace coweld
