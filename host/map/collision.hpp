#pragma once
// Collision and clearance checks with FCL: robots as per-link capsules posed by forward
// kinematics (robot_model.hpp LinkCapsule, link frames from opw_kinematics.hpp link_frames()),
// against the workspace map (cell_map.hpp, via fcl::OcTree) and against each other (every
// capsule pair of two robots). A result names the closest pair and its clearance; a clearance
// below the margin is a collision.
//
// A robot's tool (gripper or torch) is a capsule from the mechanical flange to the TCP with its
// rounded end at the TCP (tool_capsule(), link kToolLink). The workpiece, self collision and the
// per-sample check of a whole job are in cell_check.hpp / job_check.hpp.

#include "common/model/cell_model.hpp"
#include "common/model/robot_model.hpp"
#include "common/math/se3.hpp"
#include "host/map/cell_map.hpp"

#include <array>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace fcl {
template <typename S>
class CollisionObject;
}

namespace coweld {

/// PosedCapsule::link of a tool capsule (fixed to the mechanical flange, after link 6).
inline constexpr int kToolLink = 7;

/// A robot capsule in the world frame.
struct PosedCapsule {
  std::string robot;   // robot name, for results
  int link = 0;        // link frame it is fixed to (0..6), kToolLink for the tool
  int index = 0;       // index in RobotModel::capsules
  Vec3 p0 = Vec3::Zero();
  Vec3 p1 = Vec3::Zero();
  double radius = 0.0;
  /// "robot1/link3#5", "robot3/tool"
  std::string label() const;
};

/// All capsules of a robot at joint values q, base = T_w_b.
std::vector<PosedCapsule> posed_capsules(const std::string& robot, const RobotModel& model,
                                         const Pose& base, const Joints& q);

/// The tool at q: a capsule of `radius` from the mechanical flange towards the TCP whose
/// rounded end reaches the TCP (a sphere at the TCP when the tool is shorter than the radius).
/// index -1.
PosedCapsule tool_capsule(const std::string& robot, const RobotModel& model, const Pose& base,
                          const Joints& q, double radius);
/// The same from the mechanical flange and TCP poses in the world.
PosedCapsule tool_capsule(const std::string& robot, const Pose& flange, const Pose& tcp, double radius);

/// Distance between segments [p0, p1] and [q0, q1] and, when wanted, the closest points (the
/// clamped minimisation of |p(s) - q(t)|^2, Ericson, Real-Time Collision Detection 5.1.9).
double segment_distance(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1,
                        Vec3* closest_p = nullptr, Vec3* closest_q = nullptr) noexcept;

struct Clearance {
  bool collision = false;  // distance < margin
  /// Smallest distance between the surfaces of the closest pair, m; 0 when they intersect.
  double distance = std::numeric_limits<double>::infinity();
  std::string first;    // capsule label, see PosedCapsule::label()
  std::string second;   // capsule label or "map"
  /// How deep the pair overlaps when it does (capsule pairs: radii minus segment distance),
  /// m; 0 when apart or not measured (FCL pairs).
  double depth = 0.0;
  Vec3 point_first = Vec3::Zero();   // nearest points, world frame (valid when distance > 0)
  Vec3 point_second = Vec3::Zero();
};

/// Keeps the closer of two results (the first one on ties).
Clearance closer(const Clearance& a, const Clearance& b);

/// The FCL object of a capsule (a sphere when p0 = p1); include FCL to use it.
fcl::CollisionObject<double> fcl_capsule(const PosedCapsule& c);
/// Any two FCL objects: FCL collide, then FCL distance when apart.
Clearance fcl_clearance(const fcl::CollisionObject<double>& a, const fcl::CollisionObject<double>& b,
                        const std::string& first, const std::string& second, double margin = 0.0);

/// One capsule pair (FCL collide, then FCL distance when apart).
Clearance capsule_clearance(const PosedCapsule& a, const PosedCapsule& b, double margin = 0.0);

/// The same in closed form (segment_distance(), no FCL): a hundred times faster.
Clearance capsule_pair(const PosedCapsule& a, const PosedCapsule& b, double margin = 0.0);

/// Every capsule of robot a against every capsule of robot b.
Clearance robots_clearance(const std::vector<PosedCapsule>& a, const std::vector<PosedCapsule>& b,
                           double margin = 0.0);

struct CollisionOptions {
  double margin = 0.0;             // m; pairs closer than this are collisions
  bool unknown_is_occupied = true; // unknown voxels inside the map bounds block
  /// Check link 0 (the fixed base) against the map: off by default, a base stands on its
  /// pedestal or the floor by design.
  bool base_vs_map = false;
};

/// Capsules against a snapshot of the map (fcl::OcTree of CellMap::collision_tree()).
class MapCollision {
 public:
  MapCollision(const CellMap& map, bool unknown_is_occupied);
  ~MapCollision();
  MapCollision(MapCollision&&) noexcept;
  MapCollision& operator=(MapCollision&&) noexcept;

  Clearance clearance(const std::vector<PosedCapsule>& capsules, double margin = 0.0,
                      bool include_base = false) const;
  Clearance clearance(const PosedCapsule& capsule, double margin = 0.0) const;

  /// As clearance(), but exact only where the distance is below max(bound, margin): farther
  /// capsules cost one FCL collide of the capsule inflated by that much and come back with
  /// distance infinity. Collisions are always found. Used to track minima over many samples.
  Clearance clearance_below(const PosedCapsule& capsule, double bound, double margin = 0.0) const;
  /// Any FCL object (e.g. a workpiece cylinder) against the map, exact below max(bound,
  /// margin) as above. `inflated` is the same shape grown by that amount (nullptr: always
  /// exact).
  Clearance object_clearance_below(const fcl::CollisionObject<double>& object,
                                   const fcl::CollisionObject<double>* inflated,
                                   const std::string& label, double margin = 0.0) const;

  /// True when `inflated` certainly touches no occupied voxel (the coarse grid, then one FCL
  /// collide): the original shape is farther from the map than it was inflated by.
  bool clear_of(const fcl::CollisionObject<double>& inflated) const;

  /// Whether any occupied voxel may lie in the box [lo, hi] (a coarse occupancy grid: false is
  /// certain, true may be wrong).
  bool may_be_occupied(const Vec3& lo, const Vec3& hi) const;

 private:
  std::shared_ptr<fcl::CollisionObject<double>> map_;
  // Coarse grid of cells (edge coarse_size_) flagging those an occupied leaf overlaps, over the
  // box of all occupied leaves: lets most far-away queries skip FCL.
  double coarse_size_ = 0.0;
  Vec3 coarse_origin_ = Vec3::Zero();
  std::array<long, 3> coarse_count_{};
  std::vector<bool> coarse_;
};

/// A whole cell: its robots against the map and against each other.
class CellCollision {
 public:
  CellCollision(const CellModel& cell, const CellMap& map, const CollisionOptions& options = {});

  /// q: one configuration per robot, in cell order. Closest pair over robot-map and all
  /// robot-robot pairs.
  Clearance check(const std::vector<Joints>& q) const;

  const CollisionOptions& options() const { return options_; }

 private:
  std::vector<CellRobot> robots_;
  CollisionOptions options_;
  MapCollision map_;
};

}  // namespace coweld
