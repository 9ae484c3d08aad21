#include "host/map/collision.hpp"

#include "common/opw_kinematics.hpp"

#include <fcl/geometry/octree/octree.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/distance.h>
#include <octomap/OcTree.h>

#include <stdexcept>

namespace coweld {
namespace {

using Object = fcl::CollisionObject<double>;

/// fcl::Capsule is centred on its frame along z: put the frame at the segment's midpoint with
/// z along p0 -> p1.
Object capsule_object(const PosedCapsule& c) {
  const Vec3 axis = c.p1 - c.p0;
  const double length = axis.norm();
  Pose T = Pose::Identity();
  T.translation() = 0.5 * (c.p0 + c.p1);
  if (length < 1e-12) {
    return Object(std::make_shared<fcl::Sphere<double>>(c.radius), T);
  }
  T.linear() = Quat::FromTwoVectors(Vec3::UnitZ(), axis / length).toRotationMatrix();
  return Object(std::make_shared<fcl::Capsule<double>>(c.radius, length), T);
}

Clearance pair_clearance(const Object& a, const Object& b, const std::string& first,
                         const std::string& second, double margin) {
  Clearance r;
  r.first = first;
  r.second = second;
  fcl::CollisionRequest<double> creq;
  fcl::CollisionResult<double> cres;
  fcl::collide(&a, &b, creq, cres);
  if (cres.isCollision()) {
    r.distance = 0.0;
    r.collision = true;
    return r;
  }
  fcl::DistanceRequest<double> dreq(true);
  fcl::DistanceResult<double> dres;
  fcl::distance(&a, &b, dreq, dres);
  r.distance = std::max(dres.min_distance, 0.0);
  r.point_first = dres.nearest_points[0];
  r.point_second = dres.nearest_points[1];
  r.collision = r.distance < margin;
  return r;
}

}  // namespace

std::string PosedCapsule::label() const {
  return robot + "/link" + std::to_string(link) + "#" + std::to_string(index);
}

std::vector<PosedCapsule> posed_capsules(const std::string& robot, const RobotModel& model,
                                         const Pose& base, const Joints& q) {
  const std::array<Pose, 7> frames = link_frames(model.opw, q);
  std::vector<PosedCapsule> out;
  out.reserve(model.capsules.size());
  for (std::size_t i = 0; i < model.capsules.size(); ++i) {
    const LinkCapsule& c = model.capsules[i];
    if (c.link < 0 || c.link > 6) {
      throw std::runtime_error(model.name + ": capsule " + std::to_string(i) + " has link " +
                               std::to_string(c.link) + " (expected 0..6)");
    }
    const Pose T = base * frames[static_cast<std::size_t>(c.link)];
    out.push_back(PosedCapsule{robot, c.link, static_cast<int>(i), T * c.p0, T * c.p1, c.radius});
  }
  return out;
}

Clearance closer(const Clearance& a, const Clearance& b) { return b.distance < a.distance ? b : a; }

Clearance capsule_clearance(const PosedCapsule& a, const PosedCapsule& b, double margin) {
  return pair_clearance(capsule_object(a), capsule_object(b), a.label(), b.label(), margin);
}

Clearance robots_clearance(const std::vector<PosedCapsule>& a, const std::vector<PosedCapsule>& b,
                           double margin) {
  std::vector<Object> ob;
  ob.reserve(b.size());
  for (const auto& c : b) ob.push_back(capsule_object(c));
  Clearance best;
  for (const auto& ca : a) {
    const Object oa = capsule_object(ca);
    for (std::size_t j = 0; j < b.size(); ++j) {
      best = closer(best, pair_clearance(oa, ob[j], ca.label(), b[j].label(), margin));
    }
  }
  return best;
}

MapCollision::MapCollision(const CellMap& map, bool unknown_is_occupied) {
  auto tree = std::make_shared<fcl::OcTree<double>>(map.collision_tree(unknown_is_occupied));
  map_ = std::make_shared<Object>(tree, Pose::Identity());
  map_->computeAABB();
}

MapCollision::~MapCollision() = default;
MapCollision::MapCollision(MapCollision&&) noexcept = default;
MapCollision& MapCollision::operator=(MapCollision&&) noexcept = default;

Clearance MapCollision::clearance(const PosedCapsule& capsule, double margin) const {
  return pair_clearance(capsule_object(capsule), *map_, capsule.label(), "map", margin);
}

Clearance MapCollision::clearance(const std::vector<PosedCapsule>& capsules, double margin,
                                  bool include_base) const {
  Clearance best;
  for (const auto& c : capsules) {
    if (c.link == 0 && !include_base) continue;
    best = closer(best, clearance(c, margin));
  }
  return best;
}

CellCollision::CellCollision(const CellModel& cell, const CellMap& map, const CollisionOptions& options)
    : robots_(cell.robots), options_(options), map_(map, options.unknown_is_occupied) {}

Clearance CellCollision::check(const std::vector<Joints>& q) const {
  if (q.size() != robots_.size()) {
    throw std::runtime_error("collision check: " + std::to_string(q.size()) + " configurations for " +
                             std::to_string(robots_.size()) + " robots");
  }
  std::vector<std::vector<PosedCapsule>> caps;
  caps.reserve(robots_.size());
  for (std::size_t i = 0; i < robots_.size(); ++i) {
    caps.push_back(posed_capsules(robots_[i].name, robots_[i].model, robots_[i].base, q[i]));
  }
  Clearance best;
  for (std::size_t i = 0; i < caps.size(); ++i) {
    best = closer(best, map_.clearance(caps[i], options_.margin, options_.base_vs_map));
    for (std::size_t j = i + 1; j < caps.size(); ++j) {
      best = closer(best, robots_clearance(caps[i], caps[j], options_.margin));
    }
  }
  return best;
}

}  // namespace coweld
