// Kinematics speed: our FK, IK (all branches, and nearest) and Jacobian for both shipped
// robots, against Orocos KDL's FK and ChainIkSolverPos_NR_JL on the same chain and poses.
// Poses are FK of uniform random joint vectors within the limits (so all are reachable).
// KDL seeds: "near" = the true q plus uniform noise of +-0.2 rad per joint (clamped to the
// limits), "zero" = the zero vector. success = fraction of calls that return a joint vector
// reproducing the pose (KDL: error code >= 0 and pose within 1e-5; ours: the original q
// among the solutions, checked outside the timed loop).
#include "common/math/jacobian.hpp"
#include "common/math/opw_kinematics.hpp"
#include "tests/support/test_robots.hpp"

#include <benchmark/benchmark.h>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainiksolverpos_nr_jl.hpp>
#include <kdl/chainiksolvervel_pinv.hpp>

#include <random>
#include <string>
#include <vector>

namespace coweld {
namespace {

constexpr int kPoses = 1024;

struct Case {
  RobotModel model;
  std::vector<Joints> q;
  std::vector<Joints> seed_near;
  std::vector<Pose> pose;  // tool (= OPW flange) in base
  KDL::Chain chain;
};

Case make_case(const RobotModel& m, unsigned seed) {
  Case c;
  c.model = m;
  c.chain = test::kdl_chain(test::dh_table(m));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> noise(-0.2, 0.2);
  for (int k = 0; k < kPoses; ++k) {
    const Joints q = test::random_joints(m, rng);
    Joints s = q;
    for (int i = 0; i < 6; ++i) s[i] = std::clamp(q[i] + noise(rng), m.limits.lower[i], m.limits.upper[i]);
    c.q.push_back(q);
    c.seed_near.push_back(s);
    c.pose.push_back(tool_pose(m, q));
  }
  return c;
}

const Case& get_case(int robot) {
  static const Case er16 = make_case(test::er16_1600(), 101);
  static const Case ier8 = make_case(test::ier8_720(), 202);
  return robot == 0 ? er16 : ier8;
}

void BM_FK(benchmark::State& st, int robot) {
  const Case& c = get_case(robot);
  std::size_t k = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(tool_pose(c.model, c.q[k]));
    k = (k + 1) % kPoses;
  }
}

void BM_IK(benchmark::State& st, int robot) {
  const Case& c = get_case(robot);
  std::size_t k = 0;
  long solutions = 0;
  for (auto _ : st) {
    const IkSolutions s = ik_all(c.model, c.pose[k]);
    solutions += s.count;
    benchmark::DoNotOptimize(s);
    k = (k + 1) % kPoses;
  }
  int found = 0;
  for (int i = 0; i < kPoses; ++i) {
    const IkSolutions s = ik_all(c.model, c.pose[static_cast<std::size_t>(i)]);
    for (int j = 0; j < s.count; ++j) {
      if ((s.q[j] - c.q[static_cast<std::size_t>(i)]).cwiseAbs().maxCoeff() < 1e-9) {
        ++found;
        break;
      }
    }
  }
  st.counters["success"] = static_cast<double>(found) / kPoses;
  st.counters["solutions_per_call"] = static_cast<double>(solutions) / static_cast<double>(st.iterations());
}

void BM_IKRaw(benchmark::State& st, int robot) {
  const Case& c = get_case(robot);
  std::size_t k = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(opw_inverse(c.model.opw, c.pose[k]));
    k = (k + 1) % kPoses;
  }
}

void BM_IKNearest(benchmark::State& st, int robot) {
  const Case& c = get_case(robot);
  std::size_t k = 0;
  long ok = 0;
  Joints out;
  for (auto _ : st) {
    ok += ik_nearest(c.model, c.pose[k], c.seed_near[k], out) ? 1 : 0;
    benchmark::DoNotOptimize(out);
    k = (k + 1) % kPoses;
  }
  st.counters["success"] = static_cast<double>(ok) / static_cast<double>(st.iterations());
}

void BM_Jacobian(benchmark::State& st, int robot) {
  const Case& c = get_case(robot);
  std::size_t k = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(geometric_jacobian(c.model, c.q[k]));
    k = (k + 1) % kPoses;
  }
}

KDL::JntArray to_jnt(const Joints& q) {
  KDL::JntArray j(6);
  for (int i = 0; i < 6; ++i) j(i) = q[i];
  return j;
}

void BM_KDL_FK(benchmark::State& st, int robot) {
  const Case& c = get_case(robot);
  KDL::ChainFkSolverPos_recursive fk(c.chain);
  std::vector<KDL::JntArray> qs;
  for (const Joints& q : c.q) qs.push_back(to_jnt(q));
  std::size_t k = 0;
  KDL::Frame f;
  for (auto _ : st) {
    fk.JntToCart(qs[k], f);
    benchmark::DoNotOptimize(f);
    k = (k + 1) % kPoses;
  }
}

void BM_KDL_IK_NR_JL(benchmark::State& st, int robot, bool near_seed) {
  const Case& c = get_case(robot);
  KDL::ChainFkSolverPos_recursive fk(c.chain);
  KDL::ChainIkSolverVel_pinv vel(c.chain);
  const KDL::JntArray lo = to_jnt(c.model.limits.lower);
  const KDL::JntArray hi = to_jnt(c.model.limits.upper);
  KDL::ChainIkSolverPos_NR_JL ik(c.chain, lo, hi, fk, vel, 100, 1e-6);
  std::vector<KDL::Frame> targets;
  std::vector<KDL::JntArray> seeds;
  for (int i = 0; i < kPoses; ++i) {
    KDL::Frame f;
    fk.JntToCart(to_jnt(c.q[static_cast<std::size_t>(i)]), f);
    targets.push_back(f);
    seeds.push_back(near_seed ? to_jnt(c.seed_near[static_cast<std::size_t>(i)]) : to_jnt(Joints::Zero()));
  }
  KDL::JntArray out(6);
  std::size_t k = 0;
  for (auto _ : st) {
    benchmark::DoNotOptimize(ik.CartToJnt(seeds[k], targets[k], out));
    k = (k + 1) % kPoses;
  }
  // Success over the whole pose set, outside the timed loop.
  int ok = 0;
  for (std::size_t i = 0; i < targets.size(); ++i) {
    if (ik.CartToJnt(seeds[i], targets[i], out) < 0) continue;
    KDL::Frame got;
    fk.JntToCart(out, got);
    const KDL::Twist e = KDL::diff(got, targets[i]);
    if (e.vel.Norm() < 1e-5 && e.rot.Norm() < 1e-5) ++ok;
  }
  st.counters["success"] = static_cast<double>(ok) / kPoses;
}

}  // namespace
}  // namespace coweld

int main(int argc, char** argv) {
  using namespace coweld;
  const std::array<std::string, 2> names{"er16_1600", "ier8_720"};
  for (int r = 0; r < 2; ++r) {
    const std::string& n = names[static_cast<std::size_t>(r)];
    benchmark::RegisterBenchmark(("BM_FK_" + n).c_str(), BM_FK, r);
    benchmark::RegisterBenchmark(("BM_IK_" + n).c_str(), BM_IK, r);
    benchmark::RegisterBenchmark(("BM_IKRaw8Branches_" + n).c_str(), BM_IKRaw, r);
    benchmark::RegisterBenchmark(("BM_IKNearest_" + n).c_str(), BM_IKNearest, r);
    benchmark::RegisterBenchmark(("BM_Jacobian_" + n).c_str(), BM_Jacobian, r);
    benchmark::RegisterBenchmark(("BM_KDL_FK_" + n).c_str(), BM_KDL_FK, r);
    benchmark::RegisterBenchmark(("BM_KDL_IK_NR_JL_near_seed_" + n).c_str(), BM_KDL_IK_NR_JL, r, true);
    benchmark::RegisterBenchmark(("BM_KDL_IK_NR_JL_zero_seed_" + n).c_str(), BM_KDL_IK_NR_JL, r, false);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
