#pragma once
// Collision and clearance checks with FCL: robots as per-link capsules posed by forward
// kinematics (robot_model.hpp LinkCapsule, link frames from opw_kinematics.hpp link_frames()),
// against the workspace map (cell_map.hpp, via fcl::OcTree) and against each other (every
// capsule pair of two robots). A result names the closest pair and its clearance; a clearance
// below the margin is a collision.
//
// Not modelled here: the tool/gripper and the workpiece (no geometry in the model yet) and a
// robot's own link pairs (self collision).

#include "common/cell_model.hpp"
#include "common/robot_model.hpp"
#include "common/se3.hpp"
#include "host/map/cell_map.hpp"

#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace fcl {
template <typename S>
class CollisionObject;
}

namespace coweld {

/// A robot capsule in the world frame.
struct PosedCapsule {
  std::string robot;   // robot name, for results
  int link = 0;        // link frame it is fixed to (0..6)
  int index = 0;       // index in RobotModel::capsules
  Vec3 p0 = Vec3::Zero();
  Vec3 p1 = Vec3::Zero();
  double radius = 0.0;
  /// "robot1/link3#5"
  std::string label() const;
};

/// All capsules of a robot at joint values q, base = T_w_b.
std::vector<PosedCapsule> posed_capsules(const std::string& robot, const RobotModel& model,
                                         const Pose& base, const Joints& q);

struct Clearance {
  bool collision = false;  // distance < margin
  /// Smallest distance between the surfaces of the closest pair, m; 0 when they intersect.
  double distance = std::numeric_limits<double>::infinity();
  std::string first;    // capsule label, see PosedCapsule::label()
  std::string second;   // capsule label or "map"
  Vec3 point_first = Vec3::Zero();   // nearest points, world frame (valid when distance > 0)
  Vec3 point_second = Vec3::Zero();
};

/// Keeps the closer of two results (the first one on ties).
Clearance closer(const Clearance& a, const Clearance& b);

/// One capsule pair (FCL collide, then FCL distance when apart).
Clearance capsule_clearance(const PosedCapsule& a, const PosedCapsule& b, double margin = 0.0);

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

 private:
  std::shared_ptr<fcl::CollisionObject<double>> map_;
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
