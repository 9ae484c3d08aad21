#pragma once
// A reachability map of one robot over the cell box: TCP positions on a voxel grid (centres
// on OctoMap's key grid, as in cell_map.hpp), each tried with a small set of tool orientations
// through the analytic IK (opw_kinematics.hpp ik_all(), joint limits applied). The value of a
// voxel is the fraction of the orientations that have an IK solution there.
//
// Host side: throws std::runtime_error on bad input or I/O failure.

#include "common/cell_model.hpp"
#include "common/se3.hpp"

#include <array>
#include <cstddef>
#include <filesystem>
#include <vector>

namespace coweld {

/// Tool orientations in the world: z pointing down, and tilted from it by `tilt` about the
/// world x and y axes both ways (5 in all; tilt = 0: one).
std::vector<Mat3> downward_orientations(double tilt = deg2rad(30.0));

struct ReachabilityMap {
  double resolution = 0.05;              // m, voxel edge
  std::array<long, 3> first{};           // key of the first voxel per axis: centre (k + 0.5) r
  std::array<long, 3> count{};           // voxels per axis
  std::vector<float> fraction;           // x fastest, then y, then z
  std::size_t orientations = 0;

  std::size_t size() const { return fraction.size(); }
  Vec3 centre(std::size_t i) const;
  float at(const Vec3& p) const;         // 0 outside the grid
  /// Volume of the voxels with any reachable orientation, and weighted by the fraction.
  double reachable_volume() const;
  double weighted_volume() const;
  /// CSV "x,y,z,fraction" (every voxel).
  void write_csv(const std::filesystem::path& file) const;
  /// OctoMap ColorOcTree (.ot): reachable voxels occupied, coloured red (few orientations)
  /// to green (all), unreachable ones free.
  void write_ot(const std::filesystem::path& file) const;
};

/// The map of `robot` (its base and tool from the cell) over `bounds` at `resolution`.
ReachabilityMap reachability(const CellRobot& robot, const CellBounds& bounds, double resolution,
                             const std::vector<Mat3>& orientations = downward_orientations());

}  // namespace coweld
