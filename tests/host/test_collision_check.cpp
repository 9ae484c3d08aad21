// The whole-cell check of one configuration (host/map/cell_check.hpp): closed-form capsule
// pairs against FCL, links against map obstacles with closed-form distances, self collision,
// the workpiece against the torch and the grippers.
#include "host/map/cell_check.hpp"

#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "common/math/opw_kinematics.hpp"
#include "common/files/robot_file.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

namespace coweld {
namespace {

PosedCapsule capsule(const Vec3& p0, const Vec3& p1, double r, const std::string& robot = "a") {
  return PosedCapsule{robot, 1, 0, p0, p1, r};
}

/// Point to axis-aligned box distance (0 inside): the reference for capsules against boxes.
double point_box(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  return (p.cwiseMax(lo).cwiseMin(hi) - p).norm();
}

/// Capsule to box by dense sampling of the segment (1e-5 m steps): independent of FCL and of
/// the closed forms under test, exact to the step.
double capsule_box(const PosedCapsule& c, const Vec3& lo, const Vec3& hi) {
  const int n = std::max(1, static_cast<int>((c.p1 - c.p0).norm() / 1e-5));
  double d = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= n; ++i) d = std::min(d, point_box(c.p0 + (c.p1 - c.p0) * (i / double(n)), lo, hi));
  return std::max(d - c.radius, 0.0);
}

/// Point to segment by projection (independent of segment_distance()).
double point_segment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 d = b - a;
  const double t = d.squaredNorm() > 0 ? std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0) : 0.0;
  return (a + t * d - p).norm();
}

TEST(CapsulePair, ClosedFormMatchesFcl) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0), ur(0.01, 0.3);
  int apart = 0, hits = 0;
  for (int i = 0; i < 500; ++i) {
    PosedCapsule a = capsule({u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}, ur(rng), "a");
    PosedCapsule b = capsule({u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}, ur(rng), "b");
    if (i % 10 == 0) b.p1 = b.p0;                    // a sphere
    if (i % 10 == 1) b.p1 = b.p0 + (a.p1 - a.p0);    // parallel
    const Clearance ref = capsule_clearance(a, b, 0.02);  // FCL
    const Clearance c = capsule_pair(a, b, 0.02);
    if (ref.distance > 1e-6 && c.distance > 1e-6) {
      EXPECT_NEAR(c.distance, ref.distance, 1e-6) << i;
      EXPECT_NEAR((c.point_first - c.point_second).norm(), c.distance, 1e-9) << i;
      ++apart;
    } else if (ref.collision && c.depth > 1e-6) {
      EXPECT_EQ(c.distance, 0.0);
      ++hits;
    }
    if (std::abs(ref.distance - 0.02) > 1e-6) {
      EXPECT_EQ(c.collision, ref.collision) << i;
    }
    EXPECT_EQ(c.first, "a/link1#0");
  }
  EXPECT_GT(apart, 50);
  EXPECT_GT(hits, 50);
  // Capsule against a sphere, closed form.
  const PosedCapsule line = capsule({0, 0, 0}, {1, 0, 0}, 0.1);
  const PosedCapsule ball = capsule({0.3, 0.5, 0.2}, {0.3, 0.5, 0.2}, 0.05);
  EXPECT_NEAR(capsule_pair(line, ball).distance, std::hypot(0.5, 0.2) - 0.15, 1e-12);
  const PosedCapsule beyond = capsule({1.4, 0.3, 0}, {1.4, 0.3, 0}, 0.05);
  EXPECT_NEAR(capsule_pair(line, beyond).distance, 0.5 - 0.15, 1e-12);
  const Clearance inside = capsule_pair(line, capsule({0.5, 0.05, 0}, {0.5, 0.05, 0}, 0.1));
  EXPECT_TRUE(inside.collision);
  EXPECT_NEAR(inside.depth, 0.15, 1e-12);
}

TEST(ToolCapsule, RoundedEndAtTheTcp) {
  RobotModel m = load_robot_file(resolve_robot_file("ier8-720"));
  m.tool.translation() = Vec3(0, 0, 0.30);
  const Joints q = (Joints() << 0.3, -0.2, 0.4, 0.5, 1.2, -0.7).finished();
  Pose base = Pose::Identity();
  base.translation() = Vec3(1, 2, 0.3);
  base.linear() = rot_z(2.0);
  const PosedCapsule t = tool_capsule("r", m, base, q, 0.0125);
  const Vec3 tcp = (base * tool_pose(m, q)).translation();
  const Vec3 flange = (base * flange_pose(m, q)).translation();
  EXPECT_LT((t.p0 - flange).norm(), 1e-12);
  EXPECT_NEAR((t.p1 - tcp).norm(), 0.0125, 1e-12);
  EXPECT_NEAR((t.p1 - t.p0).norm(), 0.30 - 0.0125, 1e-12);
  EXPECT_EQ(t.label(), "r/tool");
}

// --- the checker on small hand-made cells ----------------------------------------------------

CheckRobot er16_at(const std::string& name, const Pose& base, bool grips = false) {
  return CheckRobot{name, load_robot_file(resolve_robot_file("er16-1600")), RobotRole::kTransfer, base, grips};
}

CellModel empty_cell() {
  CellModel cell;
  cell.bounds.min = Vec3(-1.0, -1.0, -0.1);
  cell.bounds.max = Vec3(1.5, 1.0, 1.8);
  return cell;
}

Obstacle box(const Vec3& lo, const Vec3& hi) {
  Obstacle o;
  o.name = "box";
  o.pose.translation() = 0.5 * (lo + hi);
  o.size = hi - lo;
  return o;
}

const Pose kFarObject = Pose(Eigen::Translation3d(50, 50, 50));  // the workpiece out of the way

TEST(CellChecker, LinkInAnObstacleCollidesOneFarAwayDoesNot) {
  CellModel cell = empty_cell();
  const Joints q = Joints::Zero();  // upper arm vertical at x = 0.16, forearm horizontal above
  // A box beside the upper arm, faces on the 0.02 m voxel grid so the map holds it exactly.
  const Vec3 lo(0.38, -0.2, 0.6), hi(0.6, 0.2, 0.9);
  cell.obstacles = {box(lo, hi)};
  const CellMap map = CellMap::from_cell(cell, 0.02);
  CollisionSettings s;
  const CellChecker checker(cell, map, s, {er16_at("robot1", Pose::Identity())});
  const SampleClearance c = checker.check({q}, kFarObject);
  const auto& m = c.closest[static_cast<std::size_t>(PairClass::kMap)];
  EXPECT_FALSE(c.collision());
  // Reference: the closest of all link capsules and the tool to the box, by sampling.
  double ref = std::numeric_limits<double>::infinity();
  for (const auto& k : checker.shapes(0, q)) {
    if (k.link != 0) ref = std::min(ref, capsule_box(k, lo, hi));
  }
  EXPECT_NEAR(m.distance, ref, 1e-4);
  EXPECT_NEAR(m.distance, 0.38 - 0.16 - 0.11, 1e-4);  // the upper arm, r = 0.11
  EXPECT_EQ(m.first, "robot1/link2#3");
  EXPECT_EQ(m.second, "map");

  // The same box moved onto the upper arm: a collision named by the link.
  cell.obstacles = {box(Vec3(0.1, -0.1, 0.6), Vec3(0.3, 0.1, 0.8))};
  const CellMap map2 = CellMap::from_cell(cell, 0.02);
  const CellChecker checker2(cell, map2, s, {er16_at("robot1", Pose::Identity())});
  const SampleClearance hit = checker2.check({q}, kFarObject);
  EXPECT_TRUE(hit.collision());
  EXPECT_EQ(hit.colliding_class(), PairClass::kMap);
  EXPECT_EQ(hit.closest[0].first, "robot1/link2#3");
  EXPECT_EQ(hit.closest[0].distance, 0.0);

  // A margin makes a near miss a collision.
  s.margin = 0.12;
  const CellChecker strict(cell, map, s, {er16_at("robot1", Pose::Identity())});  // the box beside
  EXPECT_TRUE(strict.check({q}, kFarObject).closest[0].collision);
}

TEST(CellChecker, TwoRobotsAndBounds) {
  const CellModel cell = empty_cell();
  const CellMap map = CellMap::from_cell(cell, 0.05);
  Pose b2 = Pose::Identity();
  b2.translation() = Vec3(2.4, 0, 0);
  b2.linear() = rot_z(kPi);
  const CellChecker checker(cell, map, CollisionSettings{}, {er16_at("robot1", Pose::Identity()), er16_at("robot2", b2)});
  // At q = 0 the tools point down at x = 0.91 and 1.49: the closest pair is tool to tool or
  // flange to flange, 0.58 m apart minus the radii; a reference over every shape pair.
  const Joints q = Joints::Zero();
  const auto a = checker.shapes(0, q), b = checker.shapes(1, q);
  double ref = std::numeric_limits<double>::infinity();
  for (const auto& x : a)
    for (const auto& y : b) ref = std::min(ref, capsule_clearance(x, y).distance);  // FCL
  const SampleClearance c = checker.check({q, q}, kFarObject);
  EXPECT_NEAR(c.closest[static_cast<std::size_t>(PairClass::kRobots)].distance, ref, 1e-6);
  EXPECT_FALSE(c.collision());
  // Bounds: a class farther than its bound is not measured (infinity), collisions still are.
  ClassBounds bounds = kExact;
  bounds[static_cast<std::size_t>(PairClass::kMap)] = 0.001;
  const SampleClearance bounded = checker.check({q, q}, kFarObject, bounds);
  EXPECT_TRUE(std::isinf(bounded.closest[static_cast<std::size_t>(PairClass::kMap)].distance));
  EXPECT_THROW(checker.check({q}, kFarObject), std::runtime_error);
}

TEST(CellChecker, FoldedRobotCollidesWithItself) {
  const CellModel cell = empty_cell();
  const CellMap map = CellMap::from_cell(cell, 0.05);
  const CellChecker checker(cell, map, CollisionSettings{}, {er16_at("robot1", Pose::Identity())});
  // The excluded pairs are exactly the adjacent links and those touching at q = 0.
  const auto zero = checker.shapes(0, Joints::Zero());
  const auto& pairs = checker.self_pairs(0);
  for (std::size_t i = 0; i < zero.size(); ++i)
    for (std::size_t j = i + 1; j < zero.size(); ++j) {
      const bool listed = std::find(pairs.begin(), pairs.end(), std::pair<int, int>(int(i), int(j))) != pairs.end();
      const bool expected = std::abs(zero[i].link - zero[j].link) > 1 && capsule_clearance(zero[i], zero[j]).distance > 0.0;
      EXPECT_EQ(listed, expected) << i << " " << j;
    }
  EXPECT_GT(pairs.size(), 5u);
  // Home (forearm level, wrist down) is clear of itself.
  const Joints home = (Joints() << 0, 0, 0, 0, deg2rad(90), 0).finished();
  EXPECT_FALSE(checker.check({home}, kFarObject).closest[static_cast<std::size_t>(PairClass::kSelf)].collision);
  // Folded: the elbow closed to its limit (q3 = 80 deg, the forearm hanging down beside the
  // upper arm, the wrist at shoulder height), the wrist bent so that the gripper points back
  // at the rotating column.
  const Joints folded = (Joints() << 0, 0, deg2rad(80), 0, deg2rad(90), 0).finished();
  const SampleClearance c = checker.check({folded}, kFarObject);
  const Clearance& self = c.closest[static_cast<std::size_t>(PairClass::kSelf)];
  ASSERT_TRUE(self.collision) << self.first << " " << self.second << " " << self.distance;
  // Independently: the named pair overlaps, by the test's own closed form.
  const auto shapes = checker.shapes(0, folded);
  const auto find = [&](const std::string& label) {
    return *std::find_if(shapes.begin(), shapes.end(), [&](const PosedCapsule& k) { return k.label() == label; });
  };
  const PosedCapsule x = find(self.first), y = find(self.second);
  EXPECT_GT(std::abs(x.link - y.link), 1);
  double d = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= 20000; ++i) d = std::min(d, point_segment(x.p0 + (x.p1 - x.p0) * (i / 20000.0), y.p0, y.p1));
  EXPECT_LT(d, x.radius + y.radius);
  EXPECT_NEAR(self.depth, x.radius + y.radius - d, 1e-4);
}

TEST(CellChecker, TorchAgainstThePipes) {
  CellModel cell = empty_cell();
  const CellMap map = CellMap::from_cell(cell, 0.05);
  CheckRobot welder{"robot3", load_robot_file(resolve_robot_file("ier8-720")), RobotRole::kWelding, Pose::Identity(), false};
  welder.model.tool.translation() = Vec3(0, 0, 0.30);
  CollisionSettings s;  // torch radius 12.5 mm, workpiece margin 3 mm
  const CellChecker checker(cell, map, s, {welder});
  const Joints q = (Joints() << 0, 0, 0, 0, deg2rad(90), 0).finished();  // torch pointing down
  const Pose tcp = tool_pose(welder.model, q);
  const Vec3 down = tcp.linear().col(2);
  ASSERT_LT((down - Vec3(0, 0, -1)).norm(), 1e-9);
  // Ra (axis x_o, radius R) lying across under the torch, its top a gap g below the TCP; Rb
  // turned sideways (z_o along y_w) so that Ra's top is the nearest point.
  const double R = cell.workpiece.pipe_a.radius;
  const auto object_at = [&](double g) {
    Pose o = Pose::Identity();
    o.linear() << 1, 0, 0, 0, 0, -1, 0, 1, 0;  // x_o = x_w, z_o = y_w: Rb horizontal
    o.translation() = tcp.translation() + (g + R) * down;
    return o;
  };
  const auto wp = [&](double g) { return checker.check({q}, object_at(g)).closest[static_cast<std::size_t>(PairClass::kWorkpiece)]; };
  // The torch's rounded end is at the TCP: the gap is the distance (Rb is farther).
  const Clearance apart = wp(0.01);
  EXPECT_FALSE(apart.collision);
  EXPECT_NEAR(apart.distance, 0.01, 1e-5);
  EXPECT_EQ(apart.first, "robot3/tool");
  EXPECT_EQ(apart.second, "workpiece/pipe_a");
  const Clearance near = wp(0.002);  // inside the 3 mm margin
  EXPECT_TRUE(near.collision);
  EXPECT_NEAR(near.distance, 0.002, 1e-5);
  const Clearance into = wp(-0.01);
  EXPECT_TRUE(into.collision);
  EXPECT_EQ(into.distance, 0.0);
}

TEST(CellChecker, GripperInsideItsPipeIsNotACollision) {
  CellModel cell = empty_cell();
  const CellMap map = CellMap::from_cell(cell, 0.05);
  const Joints q = (Joints() << 0, 0, 0, 0, deg2rad(90), 0).finished();
  CheckRobot holder = er16_at("robot1", Pose::Identity(), true);
  holder.model.tool.translation() = Vec3(0, 0, 0.15);
  // Ra's -x end face at the gripper TCP, the pipe along the tool axis (down).
  const Pose tcp = tool_pose(holder.model, q);
  Pose o = Pose::Identity();
  o.linear() = tcp.linear() * rot_y(-kPi / 2.0);  // x_o along the tool z
  o.translation() = tcp.translation() + 0.5 * cell.workpiece.pipe_a.length * tcp.linear().col(2);
  ASSERT_LT((o * Vec3(-0.5 * cell.workpiece.pipe_a.length, 0, 0) - tcp.translation()).norm(), 1e-9);
  const CellChecker gripping(cell, map, CollisionSettings{}, {holder});
  const Clearance held = gripping.check({q}, o).closest[static_cast<std::size_t>(PairClass::kWorkpiece)];
  EXPECT_FALSE(held.collision) << held.first << " " << held.second;
  holder.grips = false;  // the same robot not holding it: its gripper touches the pipe
  const CellChecker other(cell, map, CollisionSettings{}, {holder});
  const Clearance touch = other.check({q}, o).closest[static_cast<std::size_t>(PairClass::kWorkpiece)];
  EXPECT_TRUE(touch.collision);
  EXPECT_EQ(touch.first, "robot1/tool");
}

TEST(CellChecker, PipeSolidsCoverTheWorkpiece) {
  const Workpiece w;
  const auto p = CellChecker::pipe_solids(w);
  EXPECT_NEAR(p[0].length, w.pipe_a.length, 1e-15);
  // Rb from the lowest saddle point to its free end face.
  const double z0 = std::sqrt(w.pipe_a.radius * w.pipe_a.radius - w.pipe_b.radius * w.pipe_b.radius);
  EXPECT_NEAR(p[1].centre.translation().z() - 0.5 * p[1].length, z0, 1e-12);
  EXPECT_NEAR(p[1].centre.translation().z() + 0.5 * p[1].length, w.pipe_a.radius + w.pipe_b.length, 1e-12);
  // Ra's axis along x_o.
  EXPECT_LT((p[0].centre.linear().col(2) - Vec3::UnitX()).norm(), 1e-12);
}

}  // namespace
}  // namespace coweld
