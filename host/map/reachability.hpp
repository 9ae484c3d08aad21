#pragma once
// A reachability map of one robot over the cell box: TCP positions on a voxel grid (centres
// on OctoMap's key grid, as in cell_map.hpp), each tried with a small set of tool orientations
// through the analytic IK (opw_kinematics.hpp ik_all(), joint limits applied). The value of a
// voxel is the fraction of the orientations that have an IK solution there.
//
// Host side: throws std::runtime_error on bad input or I/O failure.

#include "common/model/cell_model.hpp"
#include "common/math/se3.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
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

namespace coweld {

/// The reachability of one robot for the TCP poses a placement search needs (the initial-position
/// search's "discard infeasible regions early"). A placement p of the object moves every
/// required world TCP pose by p only (the object's motion relative to p does not depend on
/// p), so sample k needs the position p + offset[k] with the fixed orientation R[k]. The grid
/// is over world TCP positions (voxel keys as above); voxel v holds a bit per sample k: IK at
/// (centre of v, R[k]) has a solution within the joint limits, and the worst translational
/// manipulability (common/math/jacobian.hpp) of those solutions. Only the voxels that p in the
/// search box can ask about (padded by one voxel) are solved; the others stay "reachable".
/// Voxel centres stand for the whole voxel: a coarse grid may reject a p near the border of
/// the feasible region (planner.hpp PlanOptions::reachability_filter says so).
struct PlacementReachability {
  double resolution = 0.05;
  std::array<long, 3> first{};
  std::array<long, 3> count{};
  std::vector<Vec3> offsets;            // world TCP position at p = 0, per sample
  std::vector<std::uint64_t> mask;      // per voxel, bit k: sample k reachable
  std::vector<float> manipulability;    // per voxel, worst over its reachable samples (0: none)
  std::size_t solved = 0;               // (voxel, sample) IK queries made while building

  /// The first sample whose TCP position at placement p falls in a voxel unreachable for it,
  /// or -1 when every sample's voxel is reachable.
  int first_unreachable(const Vec3& p) const;
  /// Manipulability of the voxel holding world TCP position x (0 outside the grid).
  float manipulability_at(const Vec3& x) const;
};

/// The map for `model` at base `base` (world) and world TCP poses `tcp_at_origin` (one per
/// sample, placement p = 0; at most 64) for placements p in [box_min, box_max].
PlacementReachability placement_reachability(const RobotModel& model, const Pose& base,
                                             const std::vector<Pose>& tcp_at_origin, const Vec3& box_min,
                                             const Vec3& box_max, double resolution);

}  // namespace coweld
