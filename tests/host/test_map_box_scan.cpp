// A synthetic scan of a known box (not aligned with the voxel grid) ray-cast into an empty map:
// the box is found where it is, within the resolution. Reference: the box's geometry (distance
// of each voxel centre to the box surface), independent of OctoMap.
#include "host/map/cell_map.hpp"
#include "host/map/point_cloud.hpp"

#include <gtest/gtest.h>
#include <octomap/OcTree.h>

#include <cmath>

namespace coweld {
namespace {

constexpr double kRes = 0.02;

// Distance from c to the surface of the box [lo, hi] (inside: to the nearest face).
double surface_distance(const Vec3& c, const Vec3& lo, const Vec3& hi) {
  const Vec3 out = (lo - c).cwiseMax(c - hi).cwiseMax(Vec3::Zero());
  if (out.norm() > 0.0) return out.norm();
  return (c - lo).cwiseMin(hi - c).minCoeff();
}

TEST(MapBoxScan, OccupiedVoxelsAreTheSeenFacesOfTheBox) {
  const Vec3 lo(0.313, 0.271, 0.227), hi(0.586, 0.633, 0.469);
  const Vec3 sensor(0.95, 0.05, 0.90);  // sees the +x, -y and +z faces
  const PointCloud cloud = scan_box(lo, hi, sensor, 20000);
  ASSERT_GT(cloud.size(), 15000u);
  for (const Vec3& p : cloud) ASSERT_LT(surface_distance(p, lo, hi), 1e-12);

  CellBounds bounds;
  bounds.min = Vec3::Zero();
  bounds.max = Vec3::Ones();
  CellMap map(bounds, kRes);
  map.insert_cloud(cloud, sensor);

  // Every scanned point is in an occupied voxel.
  std::size_t missed = 0;
  for (const Vec3& p : cloud) missed += map.at(p) != Occupancy::kOccupied;
  EXPECT_EQ(missed, 0u);

  // Every occupied voxel touches the box surface: its centre within half a voxel diagonal.
  const octomap::OcTree& t = map.tree();
  std::size_t occupied = 0;
  for (auto it = t.begin_leafs(), end = t.end_leafs(); it != end; ++it) {
    if (!t.isNodeOccupied(*it)) continue;
    EXPECT_NEAR(it.getSize(), kRes, 1e-9);  // a surface is one voxel thick: nothing to prune
    const double half_diag = 0.5 * std::sqrt(3.0) * it.getSize() + 1e-9;
    const Vec3 c(it.getX(), it.getY(), it.getZ());
    EXPECT_LE(surface_distance(c, lo, hi), half_diag) << c.transpose();
    EXPECT_TRUE(((c.array() >= (lo.array() - kRes)) && (c.array() <= (hi.array() + kRes))).all()) << c.transpose();
    ++occupied;
  }
  // About the seen area in voxels: one voxel layer over the three faces (edges shared).
  const Vec3 s = hi - lo;
  const double faces = s.y() * s.z() + s.x() * s.z() + s.x() * s.y();
  const double layer = faces / (kRes * kRes);
  EXPECT_GT(static_cast<double>(occupied), 0.9 * layer);
  EXPECT_LT(static_cast<double>(occupied), 1.6 * layer);

  // Seen through (free): along the rays to the box's nearest corner. Behind the surface
  // (unknown): the box's centre and the hidden -x face's far side.
  const Vec3 corner(hi.x(), lo.y(), hi.z());
  for (const double f : {0.2, 0.5, 0.8}) EXPECT_EQ(map.at(sensor + f * (corner - sensor)), Occupancy::kFree) << f;
  EXPECT_EQ(map.at(0.5 * (lo + hi)), Occupancy::kUnknown);
  EXPECT_EQ(map.at(Vec3(lo.x() - 0.05, 0.5 * (lo.y() + hi.y()), 0.5 * (lo.z() + hi.z()))), Occupancy::kUnknown);
  // Nothing occupied away from the box.
  EXPECT_EQ(map.count_in_box(Vec3(0.0, 0.7, 0.0), Vec3(1.0, 1.0, 1.0), Occupancy::kOccupied), 0u);
}

TEST(MapBoxScan, ScanBoxRejectsBadInput) {
  EXPECT_THROW(scan_box(Vec3::Ones(), Vec3::Zero(), Vec3(2, 2, 2), 10), std::runtime_error);
  EXPECT_THROW(scan_box(Vec3::Zero(), Vec3::Ones(), Vec3::Constant(0.5), 10), std::runtime_error);
  // A sensor straight above sees the top face only.
  const PointCloud top = scan_box(Vec3::Zero(), Vec3::Ones(), Vec3(0.5, 0.5, 3.0), 100);
  ASSERT_EQ(top.size(), 100u);
  for (const Vec3& p : top) EXPECT_EQ(p.z(), 1.0);
}

}  // namespace
}  // namespace coweld
