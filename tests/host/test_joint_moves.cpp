// The moves around the weld (host/plan/joint_moves.hpp): the candidate paths, and the search
// that finds a clear one when the straight joint move runs into an obstacle.
#include "host/plan/joint_moves.hpp"

#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "common/math/opw_kinematics.hpp"
#include "host/map/cell_map.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace coweld::plan {
namespace {

TEST(JointMoves, CandidatePathsPassThroughMixedConfigurations) {
  const Joints a = (Joints() << 0, 0, 0, 0, 1.5, 0).finished();
  const Joints b = (Joints() << 1, 0.5, -0.2, 0.3, 1.0, 0.1).finished();
  const auto paths = candidate_paths(a, b);
  ASSERT_EQ(paths.size(), 5u);
  EXPECT_EQ(paths[0].name, "straight");
  EXPECT_TRUE(paths[0].via.empty());
  // J1 first: J1 at b, the rest at a.
  EXPECT_DOUBLE_EQ(paths[1].via.at(0)[0], b[0]);
  EXPECT_DOUBLE_EQ(paths[1].via.at(0)[1], a[1]);
  // A move of J1 alone has nothing to reorder: only the straight path and the ones that differ.
  Joints c = a;
  c[0] = 1.0;
  for (const auto& p : candidate_paths(a, c)) {
    for (const auto& v : p.via) {
      EXPECT_GT((v - a).cwiseAbs().maxCoeff(), 1e-9) << p.name;
      EXPECT_GT((v - c).cwiseAbs().maxCoeff(), 1e-9) << p.name;
    }
  }
}

TEST(JointMoves, PathSamplesEndAtTheGoalWithinTheSpeedLimits) {
  const CellModel cell = load_cell_file(resolve_cell_file("paper"));
  const RobotModel& m = cell.robots[0].model;
  const Joints a = cell.robots[0].home;
  Joints b = a;
  b[0] += 1.2;
  b[1] += 0.5;
  const double dt = 0.005;
  for (const auto& p : candidate_paths(a, b)) {
    const auto s = path_samples(m, a, p, b, dt);
    ASSERT_FALSE(s.empty());
    EXPECT_LT((s.back() - b).cwiseAbs().maxCoeff(), 1e-12) << p.name;
    Joints prev = a;
    for (const auto& q : s) {
      for (int j = 0; j < kAxes; ++j) EXPECT_LE(std::abs(q[j] - prev[j]) / dt, m.limits.max_velocity[j] * 0.5 + 1e-9);
      prev = q;
    }
  }
}

TEST(JointMoves, SearchGoesAroundABoxTheStraightMoveHits) {
  // Robot1 alone: from home, turn J1 by 90 deg and lean the arm forward. A box sits where the
  // wrist is half-way along the straight joint move; turning J1 first (wrist high) passes above
  // it, and the arm then leans forward at the goal's azimuth, away from the box.
  CellModel cell = load_cell_file(resolve_cell_file("paper"));
  cell.robots.resize(1);
  const RobotModel& m = cell.robots[0].model;
  const Joints a = cell.robots[0].home;
  Joints b = a;
  b[0] += kPi / 2.0;
  b[1] += 0.6;
  b[2] += 0.3;
  const Joints mid = 0.5 * (a + b);
  const Vec3 wrist = (cell.robots[0].base * tool_pose(m, mid)).translation();
  cell.obstacles.clear();
  Obstacle box;
  box.name = "box";
  box.shape = ShapeKind::kBox;
  box.pose = translation(wrist);
  box.size = Vec3(0.12, 0.12, 0.12);
  cell.obstacles.push_back(box);
  const CellMap map = CellMap::from_cell(cell);
  const CellChecker checker(cell, map);
  const Pose object = translation(Vec3(-0.4, -0.4, 1.6));  // the workpiece out of the way

  // The straight move hits the box, and the search finds another path.
  std::vector<std::vector<Joints>> straight{{a}};
  for (const auto& q : path_samples(m, a, JointPath{"straight", {}}, b, 0.005)) straight[0].push_back(q);
  const auto hit = first_collision(checker, straight, object);
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->pair_class, PairClass::kMap);

  const MoveResult r = move_search(&checker, {MoveRequest{&m, a, b, {}, false}}, object, 0.005);
  EXPECT_FALSE(r.collision.has_value()) << r.collision->describe();
  ASSERT_EQ(r.path_names.size(), 1u);
  EXPECT_NE(r.path_names[0], "straight");
  EXPECT_GT(r.tried, 1);
  ASSERT_EQ(r.q.size(), 1u);
  EXPECT_EQ(r.q[0].front(), a);
  EXPECT_EQ(r.q[0].back(), b);
  EXPECT_FALSE(first_collision(checker, r.q, object).has_value());  // re-checked independently

  // Reversed (the retreat): the same path backwards, from b to a.
  const MoveResult back = move_search(&checker, {MoveRequest{&m, a, b, {}, true}}, object, 0.005);
  EXPECT_FALSE(back.collision.has_value());
  EXPECT_EQ(back.q[0].front(), b);
  EXPECT_EQ(back.q[0].back(), a);
  // Named as it runs: the forward path backwards ("J1 first" comes back as "J1 last").
  const auto flip = [](const std::string& n) {
    return n == "J1 first" ? "J1 last" : n == "J1 last" ? "J1 first" : n == "wrist first" ? "arm first"
                                       : n == "arm first" ? "wrist first" : n;
  };
  EXPECT_EQ(back.path_names.at(0), flip(r.path_names[0]));
  // And the samples are the forward ones in reverse order.
  ASSERT_EQ(back.q[0].size(), r.q[0].size());
  for (std::size_t k = 0; k < r.q[0].size(); ++k) {
    EXPECT_LT((back.q[0][k] - r.q[0][r.q[0].size() - 1 - k]).cwiseAbs().maxCoeff(), 1e-12) << k;
  }

  // A goal inside the box: nothing can be clear, and the search says so at once.
  Joints inside = mid;
  const MoveResult stuck = move_search(&checker, {MoveRequest{&m, a, inside, {}, false}}, object, 0.005);
  ASSERT_TRUE(stuck.collision.has_value());
  EXPECT_TRUE(stuck.end_collides);
  EXPECT_EQ(stuck.tried, 1);
}

}  // namespace
}  // namespace coweld::plan
