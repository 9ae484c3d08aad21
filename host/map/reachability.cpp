#include "host/map/reachability.hpp"

#include "common/opw_kinematics.hpp"

#include <octomap/ColorOcTree.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <iomanip>
#include <stdexcept>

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
