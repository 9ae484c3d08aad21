// The workspace map and the collision check on the paper cell: map build at 0.02 m and 0.01 m,
// the checker's set-up (collision tree with unknown space filled, coarse grid), one exact
// 3-robot check per sample (all pair classes), the bounded check of the whole paper job, and
// a reachability map; the point-cloud insertion rate of CellMap::insert_cloud against
// OctoMap's own OcTree::insertPointCloud on the same synthetic scan of a box (100k points).
#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "host/map/cell_check.hpp"
#include "host/map/cell_map.hpp"
#include "host/map/job_check.hpp"
#include "host/map/point_cloud.hpp"
#include "host/map/reachability.hpp"
#include "host/plan/planner.hpp"

#include <benchmark/benchmark.h>
#include <cstdint>
#include <octomap/OcTree.h>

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

// A 0.5 x 0.5 x 0.3 m box in the paper cell seen from 1.2 m up and to the side: 100k end
// points on its three visible faces, rays ~1.0-1.8 m long (50-90 voxels at 0.02 m).
const Vec3 kScanSensor(1.5, 0.0, 1.5);
const PointCloud& box_scan() {
  static const PointCloud cloud = scan_box(Vec3(0.3, -1.0, 0.2), Vec3(0.8, -0.5, 0.5), kScanSensor, 100000);
  return cloud;
}

void BM_InsertCloudCellMap(benchmark::State& state) {
  const PointCloud& cloud = box_scan();
  for (auto _ : state) {
    CellMap map(paper().bounds, kDefaultMapResolution);
    map.insert_cloud(cloud, kScanSensor);
    benchmark::DoNotOptimize(&map);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(cloud.size()));
  state.counters["points"] = static_cast<double>(cloud.size());
}
BENCHMARK(BM_InsertCloudCellMap)->Unit(benchmark::kMillisecond)->MinTime(2.0);

// OctoMap alone: its own Pointcloud (built outside the timing, as a caller that already has
// one would), a fresh tree, insertPointCloud with discretize = range(0) (CellMap uses 1).
void BM_InsertCloudOctomap(benchmark::State& state) {
  const PointCloud& cloud = box_scan();
  octomap::Pointcloud scan;
  for (const Vec3& p : cloud) scan.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
  const octomap::point3d origin(static_cast<float>(kScanSensor.x()), static_cast<float>(kScanSensor.y()),
                                static_cast<float>(kScanSensor.z()));
  const bool discretize = state.range(0) != 0;
  for (auto _ : state) {
    octomap::OcTree tree(kDefaultMapResolution);
    tree.insertPointCloud(scan, origin, -1.0, false, discretize);
    benchmark::DoNotOptimize(&tree);
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(cloud.size()));
}
BENCHMARK(BM_InsertCloudOctomap)->Arg(1)->Arg(0)->ArgName("discretize")->Unit(benchmark::kMillisecond)->MinTime(2.0);

// The reachability filter of the planner on the paper cell: the plan with it off and on
// (evaluations, rejections, grid build time; the plan's time is the benchmark's).
void BM_PlanReachabilityFilter(benchmark::State& state) {
  plan::PlanOptions o;
  o.reachability_filter = state.range(0) != 0;
  for (auto _ : state) {
    plan::PlanReport rep;
    Job job = plan::plan_job(paper(), o, rep);
    benchmark::DoNotOptimize(&job);
    state.counters["evaluations"] = static_cast<double>(rep.evaluations);
    state.counters["filtered"] = static_cast<double>(rep.filtered);
    state.counters["grid_s"] = rep.reachability_seconds;
    state.counters["px"] = rep.initial_position.x();
    state.counters["py"] = rep.initial_position.y();
    state.counters["pz"] = rep.initial_position.z();
    state.counters["objective"] = rep.objective;
  }
}
BENCHMARK(BM_PlanReachabilityFilter)->Arg(0)->Arg(1)->ArgName("filter")->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
