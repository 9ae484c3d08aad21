// One force-coordination control-law cycle for the paper's 2 transfer robots: measured split
// (W_dag W h_r, Eq. 22), desired distribution (W_dag h_m + V h_i), the outer and both inner
// adaptive impedance steps (Eq. 23-24). Reported per cycle; the paper's cycle is 5 ms.
#include "common/control/impedance.hpp"
#include "common/control/object_dynamics.hpp"

#include <benchmark/benchmark.h>

namespace coweld {
namespace {

struct Setup {
  GraspSet grasps;
  CoordinationGains gains;
  Vec6 h_m;
  InternalStack h_i;
  WrenchStack h_r;

  Setup() : h_m(Vec6::Zero()), h_i(6), h_r(12) {
    grasps.count = 2;
    grasps.r[0] = Vec3(-0.12, 0.01, -0.03);
    grasps.r[1] = Vec3(0.02, -0.01, 0.11);
    gains.outer = paper_outer_gains();
    gains.inner = paper_inner_gains();
    gains.outer_limits.max_offset.setConstant(0.01);
    gains.inner_limits.max_rate.setConstant(0.05);
    h_i << 0.0, 0.0, 15.0, 0.0, 0.0, 0.0;
    h_r.setLinSpaced(-6.0, 6.0);
  }
};

void BM_ControlCycle2Robots(benchmark::State& st) {
  Setup s;
  CoordinationState state;
  CoordinationTerms terms;
  RigidBodyInertia body;
  body.mass = 0.33;
  body.inertia_body = Vec3(1e-4, 2e-4, 2e-4).asDiagonal();
  BodyMotion motion;
  motion.angular_vel = Vec3(0.0, 0.0, 0.5);
  for (auto _ : st) {
    s.h_m = required_wrench(body, motion, gravity_z_up());
    benchmark::DoNotOptimize(
        coordination_step(s.gains, s.grasps, s.h_m, s.h_i, s.h_r, 0.005, state, state, terms));
    benchmark::DoNotOptimize(state);
    s.h_r[2] += 1e-6;  // new sample every cycle
    motion.angular_vel[2] += 1e-9;
  }
}
BENCHMARK(BM_ControlCycle2Robots);

// The same cycle without the Eq. 13 wrench (the brief's scope: decomposition + 3 loops).
void BM_DecompositionAndImpedance2Robots(benchmark::State& st) {
  Setup s;
  CoordinationState state;
  CoordinationTerms terms;
  for (auto _ : st) {
    benchmark::DoNotOptimize(
        coordination_step(s.gains, s.grasps, s.h_m, s.h_i, s.h_r, 0.005, state, state, terms));
    benchmark::DoNotOptimize(state);
    s.h_r[2] += 1e-6;
  }
}
BENCHMARK(BM_DecompositionAndImpedance2Robots);

void BM_MeasuredSplit(benchmark::State& st) {
  Setup s;
  WrenchSplit split;
  for (auto _ : st) {
    benchmark::DoNotOptimize(split_measured(s.grasps, s.h_r, split));
    benchmark::DoNotOptimize(split);
    s.h_r[2] += 1e-6;
  }
}
BENCHMARK(BM_MeasuredSplit);

void BM_ImpedanceStep(benchmark::State& st) {
  const ImpedanceGains g = paper_outer_gains();
  const ImpedanceLimits l;
  ImpedanceState s;
  Vec6 f = Vec6::Constant(1.0);
  for (auto _ : st) {
    s = impedance_step(g, l, s, f, 0.005);
    benchmark::DoNotOptimize(s);
    f[0] = -f[0];
  }
}
BENCHMARK(BM_ImpedanceStep);

}  // namespace
}  // namespace coweld

BENCHMARK_MAIN();
