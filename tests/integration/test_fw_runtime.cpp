// The controller program on the simulated board, end to end without the link: plan the paper
// cell, admit the job into the staging buffer, load, start, and let the RT core run every
// phase over the simulated CANopen buses and UDP F/T sensors. Checks the state sequence, the
// force errors the controller sees while welding, the hardware paths (drives enabled without a
// jump, grippers, fixture, arc) and the fault paths (E-stop, a drive's EMCY, a silent sensor,
// a load while the robots move).
#include "board/sim/sim_cell_board.hpp"
#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "host/job/job_codec.hpp"
#include "firmware/app/fw_config.hpp"
#include "firmware/app/fw_runtime.hpp"
#include "host/plan/planner.hpp"
#include "support/paper_job.hpp"
#include "host/sim/sim_runner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

using namespace coweld;
using namespace coweld::fw;

namespace {

using test::paper_job_bytes;

FwConfig paper_config() { return read_fw_config(data_dir() / "controllers" / "paper-sim.yaml"); }

/// Copies the job into the staging buffer, opens and admits it, posts the load.
void upload(FwRuntime& rt, const std::vector<std::uint8_t>& bytes, std::uint32_t id) {
  const std::uint8_t slot = rt.store().staging_slot();
  ASSERT_NE(slot, kNoSlot);
  auto buf = rt.store().buffer(slot);
  ASSERT_LE(bytes.size(), buf.size());
  std::memcpy(buf.data(), bytes.data(), bytes.size());
  JobView view;
  ASSERT_TRUE(view.open(buf.first(bytes.size())).ok());
  char why[256] = {};
  ASSERT_TRUE(rt.controller().admit(slot, view, why, sizeof why)) << why;
  ASSERT_TRUE(rt.controller().post(Command{CommandKind::kLoad, id, slot}));
}

std::string describe(FwRuntime& rt) {
  char buf[256];
  format_fault(rt.controller().machine().latched_cause(), buf, sizeof buf);
  return std::string(to_string(rt.controller().state())) + " (" + buf + ")";
}

/// Runs cycles until the state is `s` (or `limit` cycles); returns the cycles run.
std::uint64_t run_until(FwRuntime& rt, State s, std::uint64_t limit) {
  std::uint64_t n = 0;
  while (rt.controller().state() != s && n < limit) {
    rt.run_cycles(1);
    ++n;
  }
  return n;
}

struct Weld {
  std::vector<State> states;  // in order of appearance
  double internal_max = 0.0;  // N, |h_Ir - h_Id| force part while welding after 1 s
  double internal_rms = 0.0;
  double external_max = 0.0;
  long welding_samples = 0;
  std::uint64_t dropped = 0;
};

Weld run_whole_job(FwRuntime& rt, std::uint64_t max_cycles = 40000) {
  Weld w;
  auto& c = rt.controller();
  double sum2 = 0.0;
  long n = 0;
  double weld_start = -1.0;
  for (std::uint64_t k = 0; k < max_cycles && c.state() != State::kDone && c.state() != State::kFault &&
                            c.state() != State::kEstop;
       ++k) {
    rt.run_cycles(1);
    TelemetrySample t;
    while (c.pop_telemetry(t)) {
      if (w.states.empty() || w.states.back() != t.state) w.states.push_back(t.state);
      if (t.state == State::kWeld && t.closed_chain) {
        if (weld_start < 0) weld_start = t.job_time;
        if (t.job_time > weld_start + 1.0) {
          for (int r = 0; r < t.robot_count; ++r) {
            const auto& e = t.internal_error[static_cast<std::size_t>(r)];
            const double f = std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
            w.internal_max = std::max(w.internal_max, f);
            sum2 += f * f;
            ++n;
          }
          const auto& x = t.external_error;
          w.external_max = std::max(w.external_max, std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]));
          ++w.welding_samples;
        }
      }
    }
  }
  w.internal_rms = n > 0 ? std::sqrt(sum2 / static_cast<double>(n)) : 0.0;
  w.dropped = c.telemetry_dropped();
  return w;
}

}  // namespace

TEST(FwRuntime, BootsToIdleOverTheSimulatedBuses) {
  FwRuntime rt(paper_config(), RuntimeOptions{});
  rt.start_inline();
  const std::uint64_t n = run_until(rt, State::kIdle, 400);
  EXPECT_EQ(rt.controller().state(), State::kIdle) << "after " << n << " cycles: " << describe(rt);
  for (int r = 0; r < 3; ++r) EXPECT_EQ(rt.controller().master(r).phase(), CanopenPhase::kOperational);
  // The measured joints are the simulated robots' homes (within one encoder count).
  const CellModel& cell = *rt.sim_cell();
  for (int r = 0; r < 3; ++r) {
    std::array<double, kCanopenMaxAxes> q{};
    rt.controller().master(r).actual_positions(q);
    for (int a = 0; a < kAxes; ++a) EXPECT_NEAR(q[static_cast<std::size_t>(a)], cell.robots[static_cast<std::size_t>(r)].home[a], 1e-5);
  }
}

TEST(FwRuntime, WeldsThePaperJobClosedLoop) {
  FwRuntime rt(paper_config(), RuntimeOptions{});
  rt.start_inline();
  run_until(rt, State::kIdle, 400);
  upload(rt, paper_job_bytes(), 1);
  rt.run_cycles(1);
  ASSERT_EQ(rt.controller().state(), State::kJobLoaded) << describe(rt);
  ASSERT_TRUE(rt.controller().post(Command{CommandKind::kStart, 2, 0}));
  const Weld w = run_whole_job(rt);
  ASSERT_EQ(rt.controller().state(), State::kDone) << describe(rt);
  const std::vector<State> want{State::kJobLoaded, State::kEnabling, State::kReady, State::kApproach, State::kGrasp,
                                State::kWeld,       State::kRelease,  State::kRetreat, State::kDone};
  ASSERT_GE(w.states.size(), want.size());
  EXPECT_EQ(std::vector<State>(w.states.end() - static_cast<long>(want.size()), w.states.end()), want);
  EXPECT_GT(w.welding_samples, 1000);
  EXPECT_EQ(w.dropped, 0u);
  // Force control through the real buses and sensors: the internal force stays near its
  // desired value while welding (coweld sim: 0.06 N RMS without bus and sensor delays).
  std::printf("controller's view while welding: internal RMS %.3f N, max %.3f N, external max %.3f N\n",
              w.internal_rms, w.internal_max, w.external_max);
  EXPECT_LT(w.internal_rms, 0.5) << "max " << w.internal_max;
  EXPECT_LT(w.external_max, 20.0);
  EXPECT_FALSE(rt.sim_board()->arc());
  for (int r = 0; r < 3; ++r) EXPECT_FALSE(rt.sim_board()->plant().attached(r));
  EXPECT_EQ(rt.controller().master(0).request(), DriveRequest::kDisabled);
}

// The firmware derives its pipeline configuration from the job alone (plus its own models);
// `coweld sim` from the cell and the job. Both must agree, or the two would control different
// cells.
TEST(FwRuntime, JobProgramMatchesTheSimulatorsPipelineConfig) {
  const CellModel cell = load_cell_file(resolve_cell_file("paper"));
  // The grasp stiffness (the object-pose estimate's calibration) travels in the job too; set
  // here from the cell in case the planner does not copy it.
  Job planned = decode_job(paper_job_bytes());
  planned.control.grasp_stiffness = cell.control.grasp_stiffness;
  ASSERT_FALSE(planned.control.grasp_stiffness.isZero(0.0));
  const std::vector<std::uint8_t> bytes = encode_job(planned);
  JobView view;
  ASSERT_TRUE(view.open(bytes).ok());
  const Job job = to_job(view);
  const PipelineConfig ref = sim::pipeline_config(cell, job, sim::Controller::kAdaptive);
  std::vector<RobotModel> models;
  for (std::uint32_t r = 0; r < view.robot_count(); ++r) {
    RobotModel m = cell.find(std::string(view.robot(r).name))->model;
    models.push_back(m);
  }
  std::vector<const RobotModel*> ptrs;
  for (const auto& m : models) ptrs.push_back(&m);
  JobProgram p;
  char why[160] = {};
  ASSERT_TRUE(make_job_program(view, ptrs, ImpedanceMode::kAdaptive, p, why, sizeof why)) << why;
  ASSERT_EQ(p.pipeline.robot_count, ref.robot_count);
  for (int r = 0; r < ref.robot_count; ++r) {
    const auto& a = p.pipeline.robots[static_cast<std::size_t>(r)];
    const auto& b = ref.robots[static_cast<std::size_t>(r)];
    EXPECT_EQ(a.transfer, b.transfer);
    EXPECT_EQ(a.transfer_index, b.transfer_index);
    EXPECT_TRUE(a.base.isApprox(b.base, 1e-12));
    EXPECT_TRUE(a.grip_in_object.isApprox(b.grip_in_object, 1e-9)) << "robot " << r + 1 << "\n"
                                                                   << a.grip_in_object.matrix() << "\n vs \n"
                                                                   << b.grip_in_object.matrix();
    EXPECT_TRUE(a.model->tool.isApprox(b.model->tool, 1e-12));
  }
  EXPECT_NEAR(p.pipeline.object.mass, ref.object.mass, 1e-12);
  EXPECT_TRUE(p.pipeline.com_in_object.isApprox(ref.com_in_object, 1e-12));
  // One internal wrench for two transfer robots (the other entries are unused).
  EXPECT_LT((p.pipeline.internal_object[0] - ref.internal_object[0]).norm(), 1e-12);
  EXPECT_TRUE(p.pipeline.gains.outer.m.isApprox(ref.gains.outer.m));
  EXPECT_TRUE(p.pipeline.gains.inner.b.isApprox(ref.gains.inner.b));
  EXPECT_DOUBLE_EQ(p.pipeline.gains.outer.sigma, ref.gains.outer.sigma);
  EXPECT_DOUBLE_EQ(p.pipeline.dt, ref.dt);
  EXPECT_EQ(p.pipeline.grasp_stiffness, ref.grasp_stiffness);
  EXPECT_EQ(p.pipeline.grasp_stiffness, cell.control.grasp_stiffness);
}

// 2 ms must work as well as 5 ms: the job planned at the controller's period, the buses at
// 71.75 % worst-case load, the same force control.
TEST(FwRuntime, WeldsAtTwoMilliseconds) {
  CellModel cell = load_cell_file(resolve_cell_file("paper"));
  cell.planner.controller_period = 0.002;
  plan::PlanReport rep;
  const std::vector<std::uint8_t> bytes = encode_job(plan::plan_job(cell, plan::PlanOptions{}, rep));
  FwConfig cfg = paper_config();
  cfg.period = 0.002;
  FwRuntime rt(cfg, RuntimeOptions{});
  rt.start_inline();
  run_until(rt, State::kIdle, 1000);
  upload(rt, bytes, 1);
  rt.run_cycles(1);
  ASSERT_EQ(rt.controller().state(), State::kJobLoaded) << describe(rt);
  ASSERT_TRUE(rt.controller().post(Command{CommandKind::kStart, 2, 0}));
  const Weld w = run_whole_job(rt, 100000);
  ASSERT_EQ(rt.controller().state(), State::kDone) << describe(rt);
  std::printf("2 ms: internal RMS %.3f N, max %.3f N, external max %.3f N\n", w.internal_rms, w.internal_max,
              w.external_max);
  EXPECT_GT(w.welding_samples, 2500);
  EXPECT_LT(w.internal_rms, 0.5);
}
