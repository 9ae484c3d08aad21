#pragma once
// The workspace map: an OctoMap occupancy octree of the cell, from its primitives and scans.
//
// A map built from the cell file's primitives knows the whole cell box: every voxel whose
// centre lies in the bounds is marked free, except those that overlap an obstacle (occupied).
// Scans (point clouds) are added by ray casting from the sensor origin, so only space a scan
// left unobserved is unknown. Collision checks (collision.hpp) count unknown voxels inside the
// bounds as occupied unless told otherwise; space outside the bounds is never checked.
//
// Host side: throws std::runtime_error on bad input or I/O failure.

#include "common/model/cell_model.hpp"
#include "common/math/se3.hpp"
#include "host/map/point_cloud.hpp"

#include <cstddef>
#include <filesystem>
#include <memory>

namespace octomap {
class OcTree;
}

namespace coweld {

inline constexpr double kDefaultMapResolution = 0.02;  // m

enum class Occupancy { kUnknown, kFree, kOccupied };

struct MapCounts {
  std::size_t leaves = 0;           // octree leaves (after pruning, any size)
  std::size_t occupied_leaves = 0;
  std::size_t free_leaves = 0;
  double occupied_volume = 0.0;     // m^3
  double free_volume = 0.0;         // m^3
  std::size_t memory_bytes = 0;     // octomap's estimate of the tree's memory
};

class CellMap {
 public:
  /// An empty map (everything unknown) over the given bounds.
  explicit CellMap(const CellBounds& bounds, double resolution = kDefaultMapResolution);
  ~CellMap();
  CellMap(const CellMap& other);             // deep copy
  CellMap& operator=(const CellMap& other);
  CellMap(CellMap&&) noexcept;
  CellMap& operator=(CellMap&&) noexcept;

  /// The map of a cell file: bounds free, obstacles occupied.
  static CellMap from_cell(const CellModel& cell, double resolution = kDefaultMapResolution);

  /// Marks every voxel with its centre in the bounds free, then every voxel overlapping an
  /// obstacle occupied (certain: clamped log-odds, so one scan does not flip them).
  void mark_known(const std::vector<Obstacle>& obstacles);

  /// Ray-casts a scan: voxels along each ray from sensor_origin are observed free, the end
  /// points occupied (OctoMap's sensor model, hit 0.7 / miss 0.4). Points and origin in the
  /// world frame; max_range < 0: no limit.
  void insert_cloud(const PointCloud& cloud, const Vec3& sensor_origin, double max_range = -1.0);

  Occupancy at(const Vec3& p) const;
  /// Number of resolution-size voxels with their centre in [lo, hi] that are in each state.
  std::size_t count_in_box(const Vec3& lo, const Vec3& hi, Occupancy state) const;

  /// .bt: maximum-likelihood binary (occupied/free, 2 bits a node); .ot: full probabilities.
  void write_bt(const std::filesystem::path& file) const;
  void write_ot(const std::filesystem::path& file) const;
  /// Reads a .bt or .ot file (by extension); the bounds are not stored in either format.
  static CellMap read(const std::filesystem::path& file, const CellBounds& bounds);

  MapCounts counts() const;
  /// Volume of the voxels with their centre in the bounds (the map's box on its voxel grid).
  double bounds_volume() const;
  /// The part of bounds_volume() no leaf covers: space neither the primitives nor a scan
  /// observed.
  double unknown_volume() const;
  double resolution() const;
  const CellBounds& bounds() const { return bounds_; }
  const octomap::OcTree& tree() const { return *tree_; }

  /// The tree for collision checks: this one, or (unknown_is_occupied) a copy in which every
  /// unknown voxel inside the bounds is occupied.
  std::shared_ptr<const octomap::OcTree> collision_tree(bool unknown_is_occupied) const;

 private:
  CellMap(std::shared_ptr<octomap::OcTree> tree, const CellBounds& bounds);
  std::shared_ptr<octomap::OcTree> tree_;
  CellBounds bounds_;
};

/// Whether an axis-aligned voxel (centre c, edge `size`) overlaps the obstacle. Exact for boxes
/// and cylinders whose axes are aligned with the world axes, conservative (may report overlap
/// within half a voxel diagonal) for rotated ones.
bool voxel_overlaps(const Obstacle& obstacle, const Vec3& c, double size);

}  // namespace coweld
