// Map statistics (host/map/cell_map.hpp counts(), bounds_volume(), unknown_volume()) against
// closed-form volumes of the primitives within the voxel discretisation, and the reachability
// map (host/map/reachability.hpp) against the robot's reach.
#include "host/map/cell_map.hpp"
#include "host/map/reachability.hpp"

#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "common/math/opw_kinematics.hpp"

#include <gtest/gtest.h>
#include <octomap/ColorOcTree.h>
#include <octomap/AbstractOcTree.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>

#include <unistd.h>

namespace coweld {
namespace {

Obstacle box(const Vec3& centre, const Vec3& size) {
  Obstacle o;
  o.name = "box";
  o.pose.translation() = centre;
  o.size = size;
  return o;
}

Obstacle cylinder(const Vec3& centre, double radius, double length) {
  Obstacle o;
  o.name = "cyl";
  o.shape = ShapeKind::kCylinder;
  o.pose.translation() = centre;
  o.radius = radius;
  o.length = length;
  return o;
}

/// Voxels of edge r that an interval [a, b] overlaps (open overlap), times r.
double covered(double a, double b, double r) { return (std::ceil(b / r - 1e-9) - std::floor(a / r + 1e-9)) * r; }

TEST(MapStats, BoxVolumesOnAndOffTheGrid) {
  CellModel cell;
  cell.bounds.min = Vec3(-0.5, -0.5, 0.0);
  cell.bounds.max = Vec3(0.5, 0.5, 0.6);
  const double r = 0.02;
  // On the grid: exact. Off it by 0.005 on each face: every cut voxel is occupied.
  cell.obstacles = {box(Vec3(-0.2, 0.0, 0.2), Vec3(0.12, 0.2, 0.16)), box(Vec3(0.205, 0.013, 0.3), Vec3(0.11, 0.07, 0.13))};
  const CellMap map = CellMap::from_cell(cell, r);
  const MapCounts n = map.counts();
  const double on = 0.12 * 0.2 * 0.16;
  const double off = covered(0.15, 0.26, r) * covered(-0.022, 0.048, r) * covered(0.235, 0.365, r);
  EXPECT_NEAR(n.occupied_volume, on + off, 1e-9);
  EXPECT_NEAR(map.bounds_volume(), 1.0 * 1.0 * 0.6, 1e-9);
  EXPECT_NEAR(n.free_volume, map.bounds_volume() - n.occupied_volume, 1e-9);
  EXPECT_NEAR(map.unknown_volume(), 0.0, 1e-6);  // the primitives' map knows the whole box
}

TEST(MapStats, CylinderVolumeWithinTheDiscretisation) {
  CellModel cell;
  cell.bounds.min = Vec3(-0.4, -0.4, 0.0);
  cell.bounds.max = Vec3(0.4, 0.4, 0.5);
  const double R = 0.13, L = 0.3;
  cell.obstacles = {cylinder(Vec3(0.011, -0.007, 0.2), R, L)};
  for (const double r : {0.02, 0.01}) {
    const CellMap map = CellMap::from_cell(cell, r);
    const double v = map.counts().occupied_volume;
    // Every voxel overlapping the cylinder is occupied: at least its volume, at most that of
    // the cylinder grown by a voxel diagonal.
    const double d = std::sqrt(3.0) * r;
    EXPECT_GE(v, kPi * R * R * L);
    EXPECT_LE(v, kPi * (R + d) * (R + d) * (L + 2 * d));
    // Closer: a voxel overlaps the disk when its centre lies in the disk grown by the voxel
    // square (area pi R^2 + 4 r R + r^2, the Minkowski sum); along the axis every voxel the
    // ends cut (the ends at z = 0.05 and 0.35 lie on the 0.01 grid, not on the 0.02 one).
    const double along = r == 0.01 ? L : L + r;
    const double expected = (kPi * R * R + 4.0 * r * R + r * r) * along;
    EXPECT_NEAR(v, expected, 0.02 * expected) << r;
  }
}

TEST(MapStats, UnknownVolumeOfAPartialScan) {
  CellBounds b;
  b.min = Vec3(0, 0, 0);
  b.max = Vec3(1, 1, 1);
  CellMap map(b, 0.05);
  EXPECT_NEAR(map.unknown_volume(), 1.0, 1e-9);
  // One ray along x at y = z = 0.475: 19 free voxels and an occupied end voxel.
  map.insert_cloud({Vec3(0.975, 0.475, 0.475)}, Vec3(0.025, 0.475, 0.475));
  const MapCounts n = map.counts();
  const double v = 0.05 * 0.05 * 0.05;
  EXPECT_NEAR(n.occupied_volume, v, 1e-12);
  EXPECT_NEAR(n.free_volume, 19 * v, 1e-12);
  EXPECT_NEAR(map.unknown_volume(), 1.0 - 20 * v, 1e-9);
}

TEST(MapStats, PaperCellPedestal) {
  const CellModel cell = load_cell_file(resolve_cell_file("paper"));
  ASSERT_EQ(cell.obstacles.size(), 1u);
  const Obstacle& p = cell.obstacles[0];
  const double r = 0.02;
  const CellMap map = CellMap::from_cell(cell, r);
  const Vec3 lo = p.pose.translation() - 0.5 * p.size, hi = p.pose.translation() + 0.5 * p.size;
  const double ref = covered(lo.x(), hi.x(), r) * covered(lo.y(), hi.y(), r) * covered(lo.z(), hi.z(), r);
  EXPECT_NEAR(map.counts().occupied_volume, ref, 1e-9);
  EXPECT_GE(ref, p.size.prod());
  // The bounds on the voxel grid: centres inside, per axis.
  double box = 1.0;
  for (int i = 0; i < 3; ++i) {
    const double n = std::floor(cell.bounds.max[i] / r - 0.5 + 1e-9) - std::ceil(cell.bounds.min[i] / r - 0.5 - 1e-9) + 1;
    box *= n * r;
  }
  EXPECT_NEAR(map.bounds_volume(), box, 1e-9);
  EXPECT_NEAR(map.unknown_volume(), 0.0, 1e-6);
  EXPECT_NEAR(map.counts().free_volume + map.counts().occupied_volume, box, 1e-6);
}

TEST(Reachability, FractionFollowsTheReach) {
  const CellModel cell = load_cell_file(resolve_cell_file("paper"));
  const CellRobot& robot = cell.robots[2];  // robot3, iER8-720 on its pedestal
  CellBounds b;
  b.min = robot.base.translation() + Vec3(-1.2, -1.2, -0.3);
  b.max = robot.base.translation() + Vec3(1.2, 1.2, 1.3);
  const ReachabilityMap m = reachability(robot, b, 0.1);
  ASSERT_EQ(m.size(), static_cast<std::size_t>(m.count[0] * m.count[1] * m.count[2]));
  EXPECT_EQ(m.orientations, 5u);
  // Each voxel's fraction is the share of the 5 orientations that IK solves (recomputed), and
  // nothing is reachable beyond the arm's reach from the shoulder plus the tool length.
  const auto orient = downward_orientations();
  const double reach = robot.model.opw.c2 + std::hypot(robot.model.opw.c3, robot.model.opw.a2) + robot.model.opw.c4 +
                       robot.model.tool.translation().norm();
  std::size_t reachable = 0;
  for (std::size_t i = 0; i < m.size(); i += 7) {
    const Vec3 c = m.centre(i);
    int hits = 0;
    for (const Mat3& R : orient) {
      Pose t = Pose::Identity();
      t.linear() = R;
      t.translation() = c;
      hits += ik_all(robot.model, robot.base.inverse() * t).count > 0;
    }
    EXPECT_FLOAT_EQ(m.fraction[i], static_cast<float>(hits) / 5.0f);
    EXPECT_FLOAT_EQ(m.at(c), m.fraction[i]);
    const Vec3 shoulder = robot.base * Vec3(robot.model.opw.a1, 0, robot.model.opw.c1);
    if ((c - shoulder).norm() > reach + 1e-9) {
      EXPECT_EQ(m.fraction[i], 0.0f) << c.transpose();
    }
    reachable += m.fraction[i] > 0.0f;
  }
  EXPECT_GT(reachable, 10u);
  EXPECT_GT(m.reachable_volume(), m.weighted_volume() - 1e-12);
  EXPECT_GT(m.weighted_volume(), 0.0);
  EXPECT_LT(m.reachable_volume(), 4.0 / 3.0 * kPi * std::pow(reach + 0.1, 3));

  // Files: the CSV has a line per voxel, the .ot reads back as a ColorOcTree.
  const auto dir = std::filesystem::temp_directory_path();
  const auto csv = dir / ("coweld_test_reach_" + std::to_string(::getpid()) + ".csv");
  const auto ot = dir / ("coweld_test_reach_" + std::to_string(::getpid()) + ".ot");
  m.write_csv(csv);
  m.write_ot(ot);
  std::ifstream in(csv);
  std::size_t lines = 0;
  for (std::string l; std::getline(in, l);) ++lines;
  EXPECT_EQ(lines, m.size() + 1);
  std::unique_ptr<octomap::AbstractOcTree> t(octomap::AbstractOcTree::read(ot.string()));
  auto* color = dynamic_cast<octomap::ColorOcTree*>(t.get());
  ASSERT_NE(color, nullptr);
  std::size_t occupied = 0;
  for (auto it = color->begin_leafs(); it != color->end_leafs(); ++it) {
    if (color->isNodeOccupied(*it)) occupied += static_cast<std::size_t>(std::lround(std::pow(it.getSize() / 0.1, 3)));
  }
  std::size_t all = 0;
  for (const float f : m.fraction) all += f > 0.0f;
  EXPECT_EQ(occupied, all);
  std::filesystem::remove(csv);
  std::filesystem::remove(ot);
  EXPECT_THROW(reachability(robot, b, 0.0), std::runtime_error);
}

}  // namespace
}  // namespace coweld
