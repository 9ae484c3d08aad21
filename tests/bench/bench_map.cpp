// The workspace map and the collision check on the paper cell: map build at 0.02 m and 0.01 m,
// the checker's set-up (collision tree with unknown space filled, coarse grid), one exact
// 3-robot check per sample (all pair classes), the bounded check of the whole paper job, and
// a reachability map.
#include "common/cell_file.hpp"
#include "common/data_paths.hpp"
#include "host/map/cell_check.hpp"
#include "host/map/cell_map.hpp"
#include "host/map/job_check.hpp"
#include "host/map/reachability.hpp"
#include "host/plan/planner.hpp"

#include <benchmark/benchmark.h>

namespace {

using namespace coweld;

const CellModel& paper() {
  static const CellModel cell = load_cell_file(resolve_cell_file("paper"));
  return cell;
}

const Job& paper_job() {
  static const Job job = [] {
    plan::PlanReport rep;
    return plan::plan_job(paper(), {}, rep);
  }();
  return job;
}

const CellMap& paper_map() {
  static const CellMap map = CellMap::from_cell(paper(), 0.02);
  return map;
}

void BM_MapBuild(benchmark::State& state) {
  const double r = static_cast<double>(state.range(0)) * 1e-3;
  for (auto _ : state) {
    CellMap map = CellMap::from_cell(paper(), r);
    benchmark::DoNotOptimize(&map);
    state.counters["leaves"] = static_cast<double>(map.counts().leaves);
  }
}
BENCHMARK(BM_MapBuild)->Arg(20)->Arg(10)->ArgName("mm")->Unit(benchmark::kMillisecond)->Iterations(2);

void BM_CheckerSetUp(benchmark::State& state) {
  for (auto _ : state) {
    CellChecker checker(paper(), paper_map(), paper().collision, check_robots(paper_job(), paper()));
    benchmark::DoNotOptimize(&checker);
  }
}
BENCHMARK(BM_CheckerSetUp)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_CheckOneSampleExact(benchmark::State& state) {
  const Job& job = paper_job();
  const CellChecker checker(paper(), paper_map(), paper().collision, check_robots(job, paper()));
  std::vector<Joints> q(job.robots.size());
  std::size_t k = 0;
  for (auto _ : state) {
    const JobSample& s = job.samples[k];
    for (std::size_t r = 0; r < q.size(); ++r) q[r] = s.robots[r].q;
    SampleClearance c = checker.check(q, to_pose(s.object.pose));
    benchmark::DoNotOptimize(&c);
    k = (k + 97) % job.samples.size();  // spread over the phases
  }
}
BENCHMARK(BM_CheckOneSampleExact)->Unit(benchmark::kMicrosecond);

void BM_CheckPaperJob(benchmark::State& state) {
  const Job& job = paper_job();
  const CellChecker checker(paper(), paper_map(), paper().collision, check_robots(job, paper()));
  for (auto _ : state) {
    JobCheckReport rep = check_job(job, checker, static_cast<std::size_t>(state.range(0)));
    benchmark::DoNotOptimize(&rep);
    state.counters["samples"] = static_cast<double>(rep.checked);
    state.counters["us_per_sample"] = 1e6 * rep.seconds / static_cast<double>(rep.checked);
    state.counters["colliding"] = static_cast<double>(rep.colliding);
  }
}
BENCHMARK(BM_CheckPaperJob)->Arg(1)->Arg(10)->ArgName("every")->Unit(benchmark::kMillisecond)->Iterations(1);

void BM_ReachabilityWelder(benchmark::State& state) {
  for (auto _ : state) {
    ReachabilityMap m = reachability(paper().robots[2], paper().bounds, 0.05);
    benchmark::DoNotOptimize(m.fraction.data());
    state.counters["voxels"] = static_cast<double>(m.size());
    state.counters["reachable_m3"] = m.reachable_volume();
  }
}
BENCHMARK(BM_ReachabilityWelder)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
