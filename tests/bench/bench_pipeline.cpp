// One control cycle of the paper cell (3 robots, 18 axes): wrenches to the world, the
// decomposition, the outer and both inner impedance loops, corrected targets and IK of all
// three robots, joint limits. Issue goal: <= 10 us median.
#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "common/math/opw_kinematics.hpp"
#include "common/model/workpiece.hpp"
#include "common/control/control_pipeline.hpp"
#include "host/plan/planner.hpp"
#include "host/sim/sim_runner.hpp"

#include <benchmark/benchmark.h>

#include <memory>

namespace {

using namespace coweld;

struct Fixture {
  CellModel cell = load_cell_file(resolve_cell_file("paper"));
  Job job;
  ControlPipeline pipeline;
  Fixture() {
    plan::PlanReport rep;
    plan::PlanOptions o;
    o.position = Vec3(0.6822, -0.9996, 0.6480);
    job = plan::plan_job(cell, o, rep);
    pipeline.configure(sim::pipeline_config(cell, job, sim::Controller::kAdaptive));
  }
};

void BM_ControlCycle_PaperCell_3Robots(benchmark::State& state) {
  static Fixture f;
  std::array<Joints, kMaxCellRobots> q0{};
  const std::size_t k0 = 2000;  // a welding sample
  for (std::size_t r = 0; r < 3; ++r) q0[r] = f.job.samples[k0].robots[r].q;
  f.pipeline.reset(q0);
  PipelineSetpoint sp;
  PipelineMeasurement m;
  PipelineOutput out;
  std::size_t k = k0;
  for (auto _ : state) {
    const JobSample& s = f.job.samples[k];
    sim::set_planned_motion(s, sp);
    sp.closed_chain = true;
    sp.internal_scale = 1.0;
    for (std::size_t r = 0; r < 3; ++r) {
      m.q[r] = s.robots[r].q;
      m.wrench_tcp[r] << 0.1, -0.2, 14.8, 0.01, 0.0, -0.01;
    }
    f.pipeline.step(sp, m, out);
    benchmark::DoNotOptimize(out.q_cmd.data());
    if (++k >= k0 + 1000) k = k0;
  }
}
BENCHMARK(BM_ControlCycle_PaperCell_3Robots)->Unit(benchmark::kMicrosecond)->Repetitions(5)->ReportAggregatesOnly(true);

}  // namespace

BENCHMARK_MAIN();
