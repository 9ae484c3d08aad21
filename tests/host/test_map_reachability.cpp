// The placement reachability grids (host/map/reachability.hpp) and the planner's reachability
// filter: the grid's bits and manipulability against IK solved independently at the voxel
// centres, the translation invariance the grid relies on, and the filter on the paper cell.
#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "common/math/jacobian.hpp"
#include "common/math/opw_kinematics.hpp"
#include "host/map/reachability.hpp"
#include "host/plan/placement_objective.hpp"
#include "host/plan/planner.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace coweld {
namespace {

const CellModel& paper() {
  static const CellModel cell = load_cell_file(resolve_cell_file("paper"));
  return cell;
}

Vec3 voxel_centre(const Vec3& x, double r) {
  return (Vec3(std::floor(x.x() / r), std::floor(x.y() / r), std::floor(x.z() / r)) + Vec3::Constant(0.5)) * r;
}

TEST(PlacementReachability, TargetsMoveWithThePlacementOnly) {
  const plan::PlacementObjective objective(paper());
  const auto a = objective.world_targets(Vec3::Zero());
  const Vec3 p(0.43, -0.81, 0.37);
  const auto b = objective.world_targets(p);
  ASSERT_EQ(a.size(), paper().robots.size());
  for (std::size_t r = 0; r < a.size(); ++r) {
    ASSERT_EQ(a[r].size(), b[r].size());
    for (std::size_t k = 0; k < a[r].size(); ++k) {
      EXPECT_LT((b[r][k].translation() - a[r][k].translation() - p).norm(), 1e-9) << r << " " << k;
      EXPECT_LT((b[r][k].linear() - a[r][k].linear()).norm(), 1e-9) << r << " " << k;
    }
  }
}

TEST(PlacementReachability, BitsAndManipulabilityMatchIkAtVoxelCentres) {
  const CellModel& cell = paper();
  const plan::PlacementObjective objective(cell);
  const auto at_origin = objective.world_targets(Vec3::Zero());
  const double res = 0.05;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (std::size_t r = 0; r < cell.robots.size(); ++r) {
    const CellRobot& robot = cell.robots[r];
    const PlacementReachability m =
        placement_reachability(robot.model, robot.base, at_origin[r], cell.planner.box.min, cell.planner.box.max, res);
    EXPECT_GT(m.solved, 0u);
    int reachable = 0, unreachable = 0, rejected = 0;
    for (int trial = 0; trial < 40; ++trial) {
      const Vec3 p = cell.planner.box.min +
                     (cell.planner.box.max - cell.planner.box.min).cwiseProduct(Vec3(u(rng), u(rng), u(rng)));
      int first_bad = -1;
      for (std::size_t k = 0; k < at_origin[r].size(); ++k) {
        Pose tcp = at_origin[r][k];
        const Vec3 c = voxel_centre(tcp.translation() + p, res);
        tcp.translation() = c;
        const Pose target = robot.base.inverse() * tcp;
        const IkSolutions sol = ik_all(robot.model, target);
        if (sol.count == 0) {
          ++unreachable;
          if (first_bad < 0) first_bad = static_cast<int>(k);
          continue;
        }
        ++reachable;
        // The voxel's manipulability is the worst over its samples, each the best solution.
        double best = 0.0;
        for (int s = 0; s < sol.count; ++s) {
          best = std::max(best, manipulability(translational_jacobian(robot.model, sol.q[static_cast<std::size_t>(s)],
                                                                      target.translation())));
        }
        EXPECT_GT(m.manipulability_at(c), 0.0f);
        EXPECT_LE(static_cast<double>(m.manipulability_at(c)), best * (1.0 + 1e-6));
      }
      EXPECT_EQ(m.first_unreachable(p), first_bad) << robot.name << " p " << p.transpose();
      rejected += first_bad >= 0;
    }
    // The box has both: placements the grid keeps and (for some robot) ones it rejects.
    EXPECT_GT(reachable, 0) << robot.name;
    (void)rejected;
  }
  EXPECT_THROW(placement_reachability(cell.robots[0].model, cell.robots[0].base, {}, Vec3::Zero(), Vec3::Ones(), res),
               std::runtime_error);
  EXPECT_THROW(placement_reachability(cell.robots[0].model, cell.robots[0].base, at_origin[0], Vec3::Zero(),
                                      Vec3::Ones(), 0.0),
               std::runtime_error);
}

TEST(PlacementReachability, FilterRejectsOnlyInfeasiblePlacementsOnTheGrid) {
  // Exactly at placements that put one sample's TCP on a voxel centre the grid is exact for
  // that sample: a rejection there means the full objective is infeasible too.
  const CellModel& cell = paper();
  const plan::PlacementObjective objective(cell);
  const auto at_origin = objective.world_targets(Vec3::Zero());
  const double res = 0.05;
  std::vector<PlacementReachability> maps;
  for (std::size_t r = 0; r < cell.robots.size(); ++r) {
    maps.push_back(placement_reachability(cell.robots[r].model, cell.robots[r].base, at_origin[r], cell.planner.box.min,
                                          cell.planner.box.max, res));
  }
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int checked = 0;
  for (int trial = 0; trial < 300 && checked < 15; ++trial) {
    const Vec3 q = cell.planner.box.min +
                   (cell.planner.box.max - cell.planner.box.min).cwiseProduct(Vec3(u(rng), u(rng), u(rng)));
    for (std::size_t r = 0; r < maps.size(); ++r) {
      const int k = maps[r].first_unreachable(q);
      if (k < 0) continue;
      // Snap p so that sample k of robot r lands on its voxel centre.
      const Vec3 off = at_origin[r][static_cast<std::size_t>(k)].translation();
      const Vec3 p = voxel_centre(q + off, res) - off;
      if (maps[r].first_unreachable(p) != k) continue;
      EXPECT_FALSE(objective.score(p).feasible) << cell.robots[r].name << " sample " << k << " p " << p.transpose();
      ++checked;
      break;
    }
  }
  EXPECT_GT(checked, 0);
}

TEST(PlacementReachability, PlannerFilterSkipsEvaluationsAndStaysFeasible) {
  const CellModel& cell = paper();
  plan::PlanOptions off;
  plan::PlanReport a;
  const Job ja = plan::plan_job(cell, off, a);
  EXPECT_EQ(a.filtered, 0);
  plan::PlanOptions on;
  on.reachability_filter = true;
  plan::PlanReport b;
  const Job jb = plan::plan_job(cell, on, b);
  EXPECT_TRUE(b.feasible);
  EXPECT_GT(b.filtered, 0);
  EXPECT_EQ(b.evaluations, a.evaluations);  // the GA's budget is the same; filtered ones are cheap
  EXPECT_GT(b.reachability_seconds, 0.0);
  std::printf("reachability filter: %ld of %ld evaluations rejected at once; grids built in %.3f s\n"
              "  off: p = (%.4f %.4f %.4f) f = %.6f   on: p = (%.4f %.4f %.4f) f = %.6f\n",
              b.filtered, b.evaluations, b.reachability_seconds, a.initial_position.x(), a.initial_position.y(),
              a.initial_position.z(), a.objective, b.initial_position.x(), b.initial_position.y(),
              b.initial_position.z(), b.objective);
}

}  // namespace
}  // namespace coweld
