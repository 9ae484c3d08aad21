// Collision and clearance checks (host/map/collision.hpp): FCL capsules and octree.
#include "host/map/collision.hpp"

#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "common/math/opw_kinematics.hpp"
#include "common/files/robot_file.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <iostream>
#include <cmath>
#include <random>

namespace coweld {
namespace {

PosedCapsule capsule(const Vec3& p0, const Vec3& p1, double r, const std::string& robot = "a") {
  PosedCapsule c;
  c.robot = robot;
  c.link = 1;
  c.p0 = p0;
  c.p1 = p1;
  c.radius = r;
  return c;
}

/// Closed-form segment-segment distance (clamped minimisation of |p(s) - q(t)|^2, the
/// textbook derivation), the reference for FCL's capsule distance.
double segment_distance(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1) {
  const Vec3 d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.dot(d1), e = d2.dot(d2), f = d2.dot(r), c = d1.dot(r), b = d1.dot(d2);
  const double den = a * e - b * b;
  double s = den > 1e-14 ? std::clamp((b * f - c * e) / den, 0.0, 1.0) : 0.0;
  double t = (b * s + f) / e;
  if (t < 0.0) {
    t = 0.0;
    s = std::clamp(-c / a, 0.0, 1.0);
  } else if (t > 1.0) {
    t = 1.0;
    s = std::clamp((b - c) / a, 0.0, 1.0);
  }
  return ((p0 + s * d1) - (q0 + t * d2)).norm();
}

TEST(Collision, CapsulePairsMatchTheClosedForm) {
  // Hand cases: parallel, crossed, end to end.
  EXPECT_NEAR(capsule_clearance(capsule({0, 0, 0}, {0, 0, 1}, 0.1), capsule({0.5, 0, 0.2}, {0.5, 0, 1.5}, 0.1)).distance, 0.3, 1e-6);
  EXPECT_NEAR(capsule_clearance(capsule({0, 0, 0}, {0, 0, 1}, 0.1), capsule({-1, 0.4, 0.5}, {1, 0.4, 0.5}, 0.05)).distance, 0.25, 1e-6);
  EXPECT_NEAR(capsule_clearance(capsule({0, 0, 0}, {0, 0, 1}, 0.1), capsule({0, 0, 1.5}, {0, 0, 2}, 0.2)).distance, 0.2, 1e-6);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0), ur(0.02, 0.3);
  int collisions = 0, apart = 0;
  for (int i = 0; i < 300; ++i) {
    const PosedCapsule a = capsule({u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}, ur(rng), "a");
    const PosedCapsule b = capsule({u(rng), u(rng), u(rng)}, {u(rng), u(rng), u(rng)}, ur(rng), "b");
    const double ref = segment_distance(a.p0, a.p1, b.p0, b.p1) - a.radius - b.radius;
    if (std::abs(ref) < 1e-4) continue;  // grazing: either answer is right
    const Clearance c = capsule_clearance(a, b, 0.05);
    EXPECT_EQ(c.collision, ref < 0.05) << i;
    if (ref < 0.0) {
      EXPECT_EQ(c.distance, 0.0) << i;
      ++collisions;
    } else {
      EXPECT_NEAR(c.distance, ref, 1e-6) << i;
      EXPECT_NEAR((c.point_first - c.point_second).norm(), ref, 1e-5) << i;
      ++apart;
    }
    EXPECT_EQ(c.first, "a/link1#0");
    EXPECT_EQ(c.second, "b/link1#0");
  }
  EXPECT_GT(collisions, 20);
  EXPECT_GT(apart, 20);
}

CellModel one_box_cell() {
  CellModel cell;
  cell.bounds.min = Vec3(0, 0, 0);
  cell.bounds.max = Vec3(1, 1, 1);
  Obstacle o;
  o.name = "box";
  o.pose.translation() = Vec3(0.5, 0.5, 0.5);
  o.size = Vec3(0.2, 0.2, 0.2);  // faces at 0.4 and 0.6, on voxel boundaries
  cell.obstacles.push_back(o);
  return cell;
}

TEST(Collision, CapsuleAgainstMap) {
  const CellModel cell = one_box_cell();
  const CellMap map = CellMap::from_cell(cell, 0.05);
  const MapCollision check(map, true);
  const Clearance inside = check.clearance(capsule({0.5, 0.5, 0.3}, {0.5, 0.5, 0.7}, 0.02));
  EXPECT_TRUE(inside.collision);
  EXPECT_EQ(inside.distance, 0.0);
  EXPECT_EQ(inside.second, "map");
  // Vertical capsule beside the +x face: clearance 0.8 - 0.05 - 0.6 = 0.15.
  const Clearance beside = check.clearance(capsule({0.8, 0.5, 0.45}, {0.8, 0.5, 0.55}, 0.05), 0.1);
  EXPECT_FALSE(beside.collision);
  EXPECT_NEAR(beside.distance, 0.15, 1e-4);
  EXPECT_TRUE(check.clearance(capsule({0.8, 0.5, 0.45}, {0.8, 0.5, 0.55}, 0.05), 0.2).collision);
  // Over the edge: distance to the box edge (x = 0.6, z = 0.6) from the point (0.75, 0.75).
  const Clearance diagonal = check.clearance(capsule({0.75, 0.45, 0.75}, {0.75, 0.55, 0.75}, 0.03));
  EXPECT_NEAR(diagonal.distance, std::hypot(0.15, 0.15) - 0.03, 1e-4);
}

TEST(Collision, UnknownCountsAsOccupiedUnlessConfigured) {
  CellModel cell;
  cell.bounds.min = Vec3(0, 0, 0);
  cell.bounds.max = Vec3(1, 1, 1);
  CellMap map(cell.bounds, 0.05);  // nothing observed yet
  // A scan clears a corridor along x at y = z = 0.5 (end point at the far wall).
  const PointCloud scan{Vec3(0.975, 0.475, 0.475)};
  map.insert_cloud(scan, Vec3(0.025, 0.475, 0.475));
  const PosedCapsule probe = capsule({0.3, 0.2, 0.2}, {0.4, 0.2, 0.2}, 0.02);
  EXPECT_TRUE(MapCollision(map, true).clearance(probe).collision);
  const Clearance free = MapCollision(map, false).clearance(probe);
  EXPECT_FALSE(free.collision);
  // With unknown free only the scan's end voxel [0.95, 1] x [0.45, 0.5]^2 is occupied.
  // Nearest: the voxel's corner (0.95, 0.45, 0.45) and the probe's end p1.
  const double ref = (Vec3(0.95, 0.45, 0.45) - probe.p1).norm() - probe.radius;
  EXPECT_NEAR(free.distance, ref, 1e-4);
  // In the observed free corridor, unknown-as-occupied still reports the unobserved space
  // beside the corridor (one voxel away): clearance below a voxel.
  const Clearance corridor = MapCollision(map, true).clearance(capsule({0.3, 0.475, 0.475}, {0.5, 0.475, 0.475}, 0.01));
  EXPECT_FALSE(corridor.collision);
  EXPECT_NEAR(corridor.distance, 0.025 - 0.01, 1e-4);
}

struct TwoRobots {
  RobotModel er16 = load_robot_file(resolve_robot_file("er16-1600"));
  Pose base2 = Pose::Identity();
  explicit TwoRobots(double x) {
    base2.translation() = Vec3(x, 0, 0);
    base2.linear() = rot_z(kPi);
  }
};

TEST(Collision, TwoEr16FacingEachOther) {
  const Joints q = Joints::Zero();
  {
    // Flanges 1.005 m out: bases 2.0 m apart, the wrists overlap.
    const TwoRobots t(2.0);
    const auto a = posed_capsules("robot1", t.er16, Pose::Identity(), q);
    const auto b = posed_capsules("robot2", t.er16, t.base2, q);
    const Clearance c = robots_clearance(a, b, 0.01);
    EXPECT_TRUE(c.collision);
    EXPECT_EQ(c.distance, 0.0);
    EXPECT_EQ(c.first.rfind("robot1/link", 0), 0u) << c.first;
    EXPECT_EQ(c.second.rfind("robot2/link", 0), 0u) << c.second;
  }
  {
    // 2.4 m apart: the closest pair is the flange capsules on the common x axis, tip to tip.
    const TwoRobots t(2.4);
    const auto a = posed_capsules("robot1", t.er16, Pose::Identity(), q);
    const auto b = posed_capsules("robot2", t.er16, t.base2, q);
    const std::size_t last = a.size() - 1;
    const Vec3 flange1 = link_frames(t.er16.opw, q)[6].translation();
    EXPECT_LT((a[last].p1 - flange1).norm(), 1e-9);
    const double ref = (a[last].p1 - b[last].p1).norm() - a[last].radius - b[last].radius;
    const Clearance c = robots_clearance(a, b, 0.1);
    EXPECT_FALSE(c.collision);
    EXPECT_NEAR(c.distance, ref, 1e-6);
    EXPECT_EQ(c.first, a[last].label());
    EXPECT_EQ(c.second, b[last].label());
    EXPECT_TRUE(robots_clearance(a, b, ref + 0.01).collision);
  }
  {
    // Far apart, arms turned away: clear.
    const TwoRobots t(6.0);
    Joints q1 = Joints::Zero();
    q1[0] = deg2rad(90.0);
    const auto a = posed_capsules("robot1", t.er16, Pose::Identity(), q1);
    const auto b = posed_capsules("robot2", t.er16, t.base2, q1);
    const Clearance c = robots_clearance(a, b, 0.05);
    EXPECT_FALSE(c.collision);
    EXPECT_GT(c.distance, 4.0);
  }
}

TEST(Collision, WholeCellMapAndRobots) {
  CellModel cell = one_box_cell();
  cell.bounds.min = Vec3(-1, -1.5, -0.05);
  cell.bounds.max = Vec3(3, 1.5, 2.0);
  const RobotModel er16 = load_robot_file(resolve_robot_file("er16-1600"));
  // A block where robot1's flange goes when it leans forward, away from both home poses.
  Joints down = Joints::Zero();
  down[1] = deg2rad(60.0);
  cell.obstacles[0].pose.translation() = link_frames(er16.opw, down)[6].translation();
  cell.obstacles[0].size = Vec3(0.1, 0.1, 0.1);
  cell.robots.resize(2);
  cell.robots[0].name = "robot1";
  cell.robots[0].model = er16;
  cell.robots[1].name = "robot2";
  cell.robots[1].model = er16;
  cell.robots[1].base.translation() = Vec3(2.4, 0, 0);
  cell.robots[1].base.linear() = rot_z(kPi);
  const CellMap map = CellMap::from_cell(cell, 0.05);
  CollisionOptions opt;
  opt.margin = 0.02;
  const CellCollision cc(cell, map, opt);
  const Clearance home = cc.check({Joints::Zero(), Joints::Zero()});
  EXPECT_FALSE(home.collision) << home.first << " " << home.second << " " << home.distance;
  // Robot1 leans into the block: a collision with the map.
  const Clearance hit = cc.check({down, Joints::Zero()});
  EXPECT_TRUE(hit.collision);
  EXPECT_EQ(hit.second, "map");
  EXPECT_EQ(hit.first.rfind("robot1/", 0), 0u) << hit.first;
  EXPECT_THROW(cc.check({Joints::Zero()}), std::runtime_error);
}

TEST(Collision, PaperCellAtHomeIsClear) {
  const CellModel cell = load_cell_file(resolve_cell_file("paper"));
  const auto t0 = std::chrono::steady_clock::now();
  const CellMap map = CellMap::from_cell(cell);  // 0.02 m
  const auto t1 = std::chrono::steady_clock::now();
  const CellCollision cc(cell, map, CollisionOptions{});
  const auto t2 = std::chrono::steady_clock::now();
  std::vector<Joints> home;
  for (const auto& r : cell.robots) home.push_back(r.home);
  const Clearance c = cc.check(home);
  const auto t3 = std::chrono::steady_clock::now();
  const MapCounts n = map.counts();
  const auto ms = [](auto a, auto b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  // Figures for the record, not assertions (shared machine).
  std::cout << "paper cell map @0.02 m: " << n.leaves << " leaves (" << n.occupied_leaves << " occupied, "
            << n.free_leaves << " free), occupied " << n.occupied_volume << " m^3, free " << n.free_volume
            << " m^3, " << n.memory_bytes / 1024 << " KiB; build " << ms(t0, t1) << " ms, checker "
            << ms(t1, t2) << " ms, home check " << ms(t2, t3) << " ms; closest " << c.first << " - "
            << c.second << " " << c.distance << " m\n";
  EXPECT_FALSE(c.collision) << c.first << " " << c.second;
  EXPECT_GT(n.occupied_volume, 0.0);
}

}  // namespace
}  // namespace coweld
