#include "host/map/reachability.hpp"

#include "common/math/jacobian.hpp"
#include "common/math/opw_kinematics.hpp"

#include <octomap/ColorOcTree.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <iomanip>
#include <limits>
#include <stdexcept>
#include <string>

namespace coweld {
namespace {

constexpr long kKeyHalf = 32768;  // octomap's key of the voxel just above 0 (16-bit keys)

}  // namespace

std::vector<Mat3> downward_orientations(double tilt) {
  const Mat3 down = rot_x(kPi);  // tool z along -z_w
  std::vector<Mat3> out{down};
  if (tilt != 0.0) {
    for (const double s : {1.0, -1.0}) {
      out.push_back(rot_x(s * tilt) * down);
      out.push_back(rot_y(s * tilt) * down);
    }
  }
  return out;
}

Vec3 ReachabilityMap::centre(std::size_t i) const {
  const auto n = static_cast<std::size_t>(count[0]), m = static_cast<std::size_t>(count[1]);
  const std::array<std::size_t, 3> idx{i % n, (i / n) % m, i / (n * m)};
  Vec3 c;
  for (std::size_t a = 0; a < 3; ++a) {
    c[static_cast<Eigen::Index>(a)] = (static_cast<double>(first[a] + static_cast<long>(idx[a])) + 0.5) * resolution;
  }
  return c;
}

float ReachabilityMap::at(const Vec3& p) const {
  std::array<long, 3> k{};
  for (std::size_t a = 0; a < 3; ++a) {
    k[a] = static_cast<long>(std::floor(p[static_cast<Eigen::Index>(a)] / resolution)) - first[a];
    if (k[a] < 0 || k[a] >= count[a]) return 0.0f;
  }
  return fraction[static_cast<std::size_t>(k[0] + count[0] * (k[1] + count[1] * k[2]))];
}

double ReachabilityMap::reachable_volume() const {
  std::size_t n = 0;
  for (const float f : fraction) n += f > 0.0f;
  return static_cast<double>(n) * resolution * resolution * resolution;
}

double ReachabilityMap::weighted_volume() const {
  double s = 0.0;
  for (const float f : fraction) s += static_cast<double>(f);
  return s * resolution * resolution * resolution;
}

void ReachabilityMap::write_csv(const std::filesystem::path& file) const {
  std::ofstream out(file);
  if (!out) throw std::runtime_error(file.string() + ": cannot write reachability CSV");
  out << "x,y,z,fraction\n" << std::setprecision(9);
  for (std::size_t i = 0; i < size(); ++i) {
    const Vec3 c = centre(i);
    out << c.x() << ',' << c.y() << ',' << c.z() << ',' << fraction[i] << '\n';
  }
  if (!out) throw std::runtime_error(file.string() + ": write failed");
}

void ReachabilityMap::write_ot(const std::filesystem::path& file) const {
  octomap::ColorOcTree tree(resolution);
  const float occ = tree.getClampingThresMaxLog();
  const float free = tree.getClampingThresMinLog();
  for (std::size_t i = 0; i < size(); ++i) {
    const Vec3 c = centre(i);
    const octomap::OcTreeKey key = tree.coordToKey(octomap::point3d(static_cast<float>(c.x()), static_cast<float>(c.y()),
                                                                    static_cast<float>(c.z())));
    const float f = fraction[i];
    octomap::ColorOcTreeNode* n = tree.setNodeValue(key, f > 0.0f ? occ : free, true);
    if (f > 0.0f && n != nullptr) {
      n->setColor(static_cast<std::uint8_t>(std::lround(255.0f * (1.0f - f))),
                  static_cast<std::uint8_t>(std::lround(255.0f * f)), 0);
    }
  }
  tree.updateInnerOccupancy();
  if (!tree.write(file.string())) throw std::runtime_error(file.string() + ": cannot write .ot reachability map");
}

ReachabilityMap reachability(const CellRobot& robot, const CellBounds& bounds, double resolution,
                             const std::vector<Mat3>& orientations) {
  if (!(resolution > 0.0)) throw std::runtime_error("reachability: resolution must be > 0");
  if (orientations.empty()) throw std::runtime_error("reachability: no tool orientations");
  ReachabilityMap m;
  m.resolution = resolution;
  m.orientations = orientations.size();
  for (std::size_t a = 0; a < 3; ++a) {
    const auto i = static_cast<Eigen::Index>(a);
    // Voxel k has its centre at (k + 0.5) r; keep those with the centre inside the bounds.
    const long lo = static_cast<long>(std::ceil(bounds.min[i] / resolution - 0.5 - 1e-9));
    const long hi = static_cast<long>(std::floor(bounds.max[i] / resolution - 0.5 + 1e-9));
    if (hi < lo) throw std::runtime_error("reachability: the bounds hold no voxel centre at this resolution");
    if (lo < -kKeyHalf || hi >= kKeyHalf) throw std::runtime_error("reachability: bounds too large for the key range");
    m.first[a] = lo;
    m.count[a] = hi - lo + 1;
  }
  m.fraction.assign(static_cast<std::size_t>(m.count[0] * m.count[1] * m.count[2]), 0.0f);
  const Pose to_base = robot.base.inverse();
  for (std::size_t i = 0; i < m.size(); ++i) {
    Pose tcp = Pose::Identity();
    tcp.translation() = m.centre(i);
    int hits = 0;
    for (const Mat3& R : orientations) {
      tcp.linear() = R;
      hits += ik_all(robot.model, to_base * tcp).count > 0;
    }
    m.fraction[i] = static_cast<float>(hits) / static_cast<float>(orientations.size());
  }
  return m;
}

}  // namespace coweld

namespace coweld {

namespace {

long key_of(double x, double r) { return static_cast<long>(std::floor(x / r)); }

}  // namespace

int PlacementReachability::first_unreachable(const Vec3& p) const {
  for (std::size_t k = 0; k < offsets.size(); ++k) {
    const Vec3 x = p + offsets[k];
    std::array<long, 3> v{};
    bool inside = true;
    for (std::size_t a = 0; a < 3; ++a) {
      v[a] = key_of(x[static_cast<Eigen::Index>(a)], resolution) - first[a];
      inside = inside && v[a] >= 0 && v[a] < count[a];
    }
    if (!inside) continue;  // p outside the box it was built for: no verdict, let the full evaluation decide
    const auto i = static_cast<std::size_t>(v[0] + count[0] * (v[1] + count[1] * v[2]));
    if (((mask[i] >> k) & 1u) == 0u) return static_cast<int>(k);
  }
  return -1;
}

float PlacementReachability::manipulability_at(const Vec3& x) const {
  std::array<long, 3> v{};
  for (std::size_t a = 0; a < 3; ++a) {
    v[a] = key_of(x[static_cast<Eigen::Index>(a)], resolution) - first[a];
    if (v[a] < 0 || v[a] >= count[a]) return 0.0f;
  }
  return manipulability[static_cast<std::size_t>(v[0] + count[0] * (v[1] + count[1] * v[2]))];
}

PlacementReachability placement_reachability(const RobotModel& model, const Pose& base,
                                             const std::vector<Pose>& tcp_at_origin, const Vec3& box_min,
                                             const Vec3& box_max, double resolution) {
  if (!(resolution > 0.0)) throw std::runtime_error("placement reachability: resolution must be > 0");
  if (tcp_at_origin.empty() || tcp_at_origin.size() > 64) {
    throw std::runtime_error("placement reachability: need 1 to 64 TCP poses, got " +
                             std::to_string(tcp_at_origin.size()));
  }
  if (!(box_min.array() <= box_max.array()).all()) throw std::runtime_error("placement reachability: empty box");
  PlacementReachability m;
  m.resolution = resolution;
  const std::size_t ns = tcp_at_origin.size();
  for (const Pose& t : tcp_at_origin) m.offsets.push_back(t.translation());
  // Per sample, the voxel keys p + offset can fall in, padded by one voxel.
  std::vector<std::array<long, 3>> lo(ns), hi(ns);
  for (std::size_t a = 0; a < 3; ++a) {
    const auto ia = static_cast<Eigen::Index>(a);
    long gmin = std::numeric_limits<long>::max(), gmax = std::numeric_limits<long>::min();
    for (std::size_t k = 0; k < ns; ++k) {
      lo[k][a] = key_of(box_min[ia] + m.offsets[k][ia], resolution) - 1;
      hi[k][a] = key_of(box_max[ia] + m.offsets[k][ia], resolution) + 1;
      gmin = std::min(gmin, lo[k][a]);
      gmax = std::max(gmax, hi[k][a]);
    }
    if (gmin < -kKeyHalf || gmax >= kKeyHalf) throw std::runtime_error("placement reachability: box too large");
    m.first[a] = gmin;
    m.count[a] = gmax - gmin + 1;
  }
  const auto nv = static_cast<std::size_t>(m.count[0] * m.count[1] * m.count[2]);
  const std::uint64_t all = ns == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << ns) - 1u;
  m.mask.assign(nv, all);
  m.manipulability.assign(nv, std::numeric_limits<float>::infinity());
  std::vector<bool> any(nv, false);
  const Pose to_base = base.inverse();
  for (std::size_t k = 0; k < ns; ++k) {
    Pose tcp = tcp_at_origin[k];
    for (long z = lo[k][2]; z <= hi[k][2]; ++z)
      for (long y = lo[k][1]; y <= hi[k][1]; ++y)
        for (long x = lo[k][0]; x <= hi[k][0]; ++x) {
          const auto i = static_cast<std::size_t>((x - m.first[0]) +
                                                  m.count[0] * ((y - m.first[1]) + m.count[1] * (z - m.first[2])));
          tcp.translation() = (Vec3(static_cast<double>(x), static_cast<double>(y), static_cast<double>(z)) +
                               Vec3::Constant(0.5)) * resolution;
          const Pose target = to_base * tcp;
          const IkSolutions sol = ik_all(model, target);
          ++m.solved;
          if (sol.count == 0) {
            m.mask[i] &= ~(std::uint64_t{1} << k);
            continue;
          }
          // The best-conditioned solution at this pose; the voxel keeps its worst sample.
          double best = 0.0;
          for (int s = 0; s < sol.count; ++s) {
            best = std::max(best, manipulability(translational_jacobian(model, sol.q[static_cast<std::size_t>(s)],
                                                                        target.translation())));
          }
          m.manipulability[i] = std::min(m.manipulability[i], static_cast<float>(best));
          any[i] = true;
        }
  }
  for (std::size_t i = 0; i < nv; ++i) {
    if (!any[i]) m.manipulability[i] = 0.0f;
  }
  return m;
}

}  // namespace coweld
