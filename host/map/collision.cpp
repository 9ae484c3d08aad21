#include "host/map/collision.hpp"

#include "common/math/opw_kinematics.hpp"

#include <fcl/geometry/octree/octree.h>
#include <fcl/geometry/shape/capsule.h>
#include <fcl/geometry/shape/sphere.h>
#include <fcl/narrowphase/collision.h>
#include <fcl/narrowphase/collision_object.h>
#include <fcl/narrowphase/distance.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace coweld {

using Object = fcl::CollisionObject<double>;

/// fcl::Capsule is centred on its frame along z: put the frame at the segment's midpoint with
/// z along p0 -> p1.
Object fcl_capsule(const PosedCapsule& c) {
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

Clearance fcl_clearance(const Object& a, const Object& b, const std::string& first,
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

std::string PosedCapsule::label() const {
  if (link == kToolLink) return robot + "/tool";
  return robot + "/link" + std::to_string(link) + "#" + std::to_string(index);
}

PosedCapsule tool_capsule(const std::string& robot, const Pose& flange, const Pose& tcp, double radius) {
  const Vec3 a = flange.translation();
  const Vec3 b = tcp.translation();
  const Vec3 axis = b - a;
  const double length = axis.norm();
  PosedCapsule c{robot, kToolLink, -1, b, b, radius};
  // The rounded end reaches the TCP (a nozzle or the jaws end there), the other at the flange.
  if (length > radius) {
    c.p0 = a;
    c.p1 = a + (length - radius) / length * axis;
  }
  return c;
}

PosedCapsule tool_capsule(const std::string& robot, const RobotModel& model, const Pose& base,
                          const Joints& q, double radius) {
  const Pose flange = base * flange_pose(model, q);
  return tool_capsule(robot, flange, flange * model.tool, radius);
}

double segment_distance(const Vec3& p0, const Vec3& p1, const Vec3& q0, const Vec3& q1, Vec3* closest_p,
                        Vec3* closest_q) noexcept {
  constexpr double kEps = 1e-24;
  const Vec3 d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0.0, t = 0.0;
  if (a <= kEps && e <= kEps) {
    // two points
  } else if (a <= kEps) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kEps) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2);
      const double den = a * e - b * b;
      // Parallel segments: any s works, take 0 and let t's clamping fix it up.
      s = den > 1e-14 * a * e ? std::clamp((b * f - c * e) / den, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0.0) {
        t = 0.0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1.0) {
        t = 1.0;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  const Vec3 cp = p0 + s * d1, cq = q0 + t * d2;
  if (closest_p != nullptr) *closest_p = cp;
  if (closest_q != nullptr) *closest_q = cq;
  return (cp - cq).norm();
}

Clearance capsule_pair(const PosedCapsule& a, const PosedCapsule& b, double margin) {
  Clearance r;
  Vec3 ca, cb;
  const double d = segment_distance(a.p0, a.p1, b.p0, b.p1, &ca, &cb);
  const double gap = d - a.radius - b.radius;
  r.first = a.label();
  r.second = b.label();
  r.collision = gap < 0.0 || gap < margin;
  r.distance = std::max(gap, 0.0);
  r.depth = std::max(-gap, 0.0);
  if (gap > 0.0 && d > 0.0) {
    const Vec3 u = (cb - ca) / d;
    r.point_first = ca + a.radius * u;
    r.point_second = cb - b.radius * u;
  }
  return r;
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
  return fcl_clearance(fcl_capsule(a), fcl_capsule(b), a.label(), b.label(), margin);
}

Clearance robots_clearance(const std::vector<PosedCapsule>& a, const std::vector<PosedCapsule>& b,
                           double margin) {
  std::vector<Object> ob;
  ob.reserve(b.size());
  for (const auto& c : b) ob.push_back(fcl_capsule(c));
  Clearance best;
  for (const auto& ca : a) {
    const Object oa = fcl_capsule(ca);
    for (std::size_t j = 0; j < b.size(); ++j) {
      best = closer(best, fcl_clearance(oa, ob[j], ca.label(), b[j].label(), margin));
    }
  }
  return best;
}

MapCollision::MapCollision(const CellMap& map, bool unknown_is_occupied) {
  const std::shared_ptr<const octomap::OcTree> octree = map.collision_tree(unknown_is_occupied);
  // The coarse grid: 8 voxels a cell.
  coarse_size_ = 8.0 * octree->getResolution();
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  std::vector<std::pair<Vec3, Vec3>> boxes;
  for (auto it = octree->begin_leafs(), end = octree->end_leafs(); it != end; ++it) {
    if (!octree->isNodeOccupied(*it)) continue;
    const octomap::point3d c = it.getCoordinate();
    const Vec3 cc(static_cast<double>(c.x()), static_cast<double>(c.y()), static_cast<double>(c.z()));
    const double h = 0.5 * it.getSize();
    boxes.emplace_back(cc.array() - h, cc.array() + h);
    lo = lo.cwiseMin(boxes.back().first);
    hi = hi.cwiseMax(boxes.back().second);
  }
  if (!boxes.empty()) {
    coarse_origin_ = lo;
    for (int i = 0; i < 3; ++i) {
      coarse_count_[static_cast<std::size_t>(i)] = std::max(1L, static_cast<long>(std::ceil((hi[i] - lo[i]) / coarse_size_)));
    }
    coarse_.assign(static_cast<std::size_t>(coarse_count_[0] * coarse_count_[1] * coarse_count_[2]), false);
    for (const auto& [a, b] : boxes) {
      std::array<long, 3> k0{}, k1{};
      for (int i = 0; i < 3; ++i) {
        const auto u = static_cast<std::size_t>(i);
        k0[u] = std::clamp(static_cast<long>(std::floor((a[i] - lo[i]) / coarse_size_)), 0L, coarse_count_[u] - 1);
        k1[u] = std::clamp(static_cast<long>(std::floor((b[i] - lo[i]) / coarse_size_)), 0L, coarse_count_[u] - 1);
      }
      for (long z = k0[2]; z <= k1[2]; ++z)
        for (long y = k0[1]; y <= k1[1]; ++y)
          for (long x = k0[0]; x <= k1[0]; ++x)
            coarse_[static_cast<std::size_t>(x + coarse_count_[0] * (y + coarse_count_[1] * z))] = true;
    }
  }
  auto tree = std::make_shared<fcl::OcTree<double>>(octree);
  map_ = std::make_shared<Object>(tree, Pose::Identity());
  map_->computeAABB();
}

bool MapCollision::may_be_occupied(const Vec3& lo, const Vec3& hi) const {
  if (coarse_.empty()) return false;
  std::array<long, 3> k0{}, k1{};
  for (int i = 0; i < 3; ++i) {
    const auto u = static_cast<std::size_t>(i);
    const double a = (lo[i] - coarse_origin_[i]) / coarse_size_, b = (hi[i] - coarse_origin_[i]) / coarse_size_;
    if (b < 0.0 || a >= static_cast<double>(coarse_count_[u])) return false;
    k0[u] = std::max(0L, static_cast<long>(std::floor(a)));
    k1[u] = std::min(coarse_count_[u] - 1, static_cast<long>(std::floor(b)));
  }
  for (long z = k0[2]; z <= k1[2]; ++z)
    for (long y = k0[1]; y <= k1[1]; ++y)
      for (long x = k0[0]; x <= k1[0]; ++x)
        if (coarse_[static_cast<std::size_t>(x + coarse_count_[0] * (y + coarse_count_[1] * z))]) return true;
  return false;
}

MapCollision::~MapCollision() = default;
MapCollision::MapCollision(MapCollision&&) noexcept = default;
MapCollision& MapCollision::operator=(MapCollision&&) noexcept = default;

Clearance MapCollision::clearance(const PosedCapsule& capsule, double margin) const {
  return fcl_clearance(fcl_capsule(capsule), *map_, capsule.label(), "map", margin);
}

Clearance MapCollision::clearance_below(const PosedCapsule& capsule, double bound, double margin) const {
  const double grow = std::max(bound, margin);
  if (!std::isfinite(grow)) return clearance(capsule, margin);
  PosedCapsule big = capsule;
  big.radius += grow;
  const Object inflated = fcl_capsule(big);
  return object_clearance_below(fcl_capsule(capsule), &inflated, capsule.label(), margin);
}

bool MapCollision::clear_of(const Object& inflated) const {
  const fcl::AABB<double>& box = inflated.getAABB();
  if (!may_be_occupied(box.min_, box.max_)) return true;
  fcl::CollisionRequest<double> creq;
  fcl::CollisionResult<double> cres;
  fcl::collide(&inflated, map_.get(), creq, cres);
  return !cres.isCollision();
}

Clearance MapCollision::object_clearance_below(const Object& object, const Object* inflated,
                                               const std::string& label, double margin) const {
  if (inflated != nullptr && clear_of(*inflated)) {
    Clearance far;
    far.first = label;
    far.second = "map";
    return far;
  }
  return fcl_clearance(object, *map_, label, "map", margin);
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
