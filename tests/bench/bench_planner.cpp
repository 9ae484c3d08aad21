// Planning the paper cell end to end (GA search, object trajectory, IK of every robot at
// every sample, phases, job) — issue goal: <= 5 s. Also one objective evaluation.
#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "host/plan/placement_objective.hpp"
#include "host/plan/planner.hpp"

#include <benchmark/benchmark.h>

namespace {

const coweld::CellModel& paper() {
  static const coweld::CellModel cell = coweld::load_cell_file(coweld::resolve_cell_file("paper"));
  return cell;
}

void BM_PlanPaperCell(benchmark::State& state) {
  for (auto _ : state) {
    coweld::plan::PlanReport rep;
    coweld::Job job = coweld::plan::plan_job(paper(), {}, rep);
    benchmark::DoNotOptimize(job.samples.data());
    state.counters["evaluations"] = static_cast<double>(rep.evaluations);
    state.counters["samples"] = static_cast<double>(rep.samples);
  }
}
BENCHMARK(BM_PlanPaperCell)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_PlacementObjectiveEvaluation(benchmark::State& state) {
  const coweld::plan::PlacementObjective f(paper());
  const coweld::Vec3 p(0.68, -0.99, 0.64);
  for (auto _ : state) benchmark::DoNotOptimize(f(p));
}
BENCHMARK(BM_PlacementObjectiveEvaluation)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
