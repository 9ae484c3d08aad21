#include "host/map/cell_map.hpp"

#include <octomap/AbstractOcTree.h>
#include <octomap/OcTree.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <stdexcept>
#include <string>

namespace coweld {
namespace {

// Voxels that merely touch a primitive (zero-volume contact) do not overlap it.
constexpr double kTouch = 1e-9;

/// Key range [lo, hi] per axis of the voxels whose centres lie in [min, max].
struct KeyBox {
  std::array<int, 3> lo{};
  std::array<int, 3> hi{};
  bool empty() const { return lo[0] > hi[0] || lo[1] > hi[1] || lo[2] > hi[2]; }
};

KeyBox key_box(const octomap::OcTree& t, const Vec3& min, const Vec3& max) {
  const double r = t.getResolution();
  const int half = 32768;  // octomap key of the voxel just above 0 on each axis (16-bit keys)
  KeyBox b;
  for (int i = 0; i < 3; ++i) {
    // Voxel k has its centre at (k - half + 0.5) r.
    b.lo[static_cast<std::size_t>(i)] = static_cast<int>(std::ceil(min[i] / r - 0.5 - 1e-9)) + half;
    b.hi[static_cast<std::size_t>(i)] = static_cast<int>(std::floor(max[i] / r - 0.5 + 1e-9)) + half;
    b.lo[static_cast<std::size_t>(i)] = std::max(b.lo[static_cast<std::size_t>(i)], 0);
    b.hi[static_cast<std::size_t>(i)] = std::min(b.hi[static_cast<std::size_t>(i)], 2 * half - 1);
  }
  return b;
}

octomap::OcTreeKey make_key(int x, int y, int z) {
  return octomap::OcTreeKey(static_cast<octomap::key_type>(x), static_cast<octomap::key_type>(y),
                            static_cast<octomap::key_type>(z));
}

Vec3 centre(const octomap::OcTree& t, const octomap::OcTreeKey& k) {
  // In double from the key: octomap's keyToCoord() is float, whose rounding (1e-8 m) would let
  // voxels that only touch a face count as overlapping it.
  const double r = t.getResolution();
  return Vec3((static_cast<double>(k[0]) - 32768.0 + 0.5) * r, (static_cast<double>(k[1]) - 32768.0 + 0.5) * r,
              (static_cast<double>(k[2]) - 32768.0 + 0.5) * r);
}

Occupancy state_of(const octomap::OcTree& t, const octomap::OcTreeNode* n) {
  if (n == nullptr) return Occupancy::kUnknown;
  return t.isNodeOccupied(n) ? Occupancy::kOccupied : Occupancy::kFree;
}

/// Sets every unknown voxel of the key cube [lo, lo + 2^(16 - depth)) that is also in `box`
/// occupied. Known subtrees are skipped whole, so the cost is in the unknown space only.
void fill_unknown(octomap::OcTree& t, const KeyBox& box, const std::array<int, 3>& lo,
                  unsigned depth, float occupied) {
  const int size = 1 << (16 - depth);
  std::array<int, 3> a{}, b{};
  for (std::size_t i = 0; i < 3; ++i) {
    a[i] = std::max(lo[i], box.lo[i]);
    b[i] = std::min(lo[i] + size - 1, box.hi[i]);
    if (a[i] > b[i]) return;
  }
  const octomap::OcTreeNode* n = nullptr;
  if (depth == 0) {
    n = t.getRoot();
  } else {
    // search() stops at a pruned leaf above `depth`: that whole region is known.
    n = t.search(make_key(lo[0], lo[1], lo[2]), depth);
  }
  if (n == nullptr) {
    for (int x = a[0]; x <= b[0]; ++x)
      for (int y = a[1]; y <= b[1]; ++y)
        for (int z = a[2]; z <= b[2]; ++z) t.setNodeValue(make_key(x, y, z), occupied, true);
    return;
  }
  if (!t.nodeHasChildren(n) || depth == 16) return;
  const int child = size / 2;
  for (int c = 0; c < 8; ++c) {
    const std::array<int, 3> clo{lo[0] + ((c & 1) ? child : 0), lo[1] + ((c & 2) ? child : 0),
                                 lo[2] + ((c & 4) ? child : 0)};
    fill_unknown(t, box, clo, depth + 1, occupied);
  }
}

std::string ext_of(const std::filesystem::path& file) {
  std::string e = file.extension().string();
  std::transform(e.begin(), e.end(), e.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

}  // namespace

bool voxel_overlaps(const Obstacle& o, const Vec3& c, double size) {
  const Mat3 R = o.pose.linear();
  const Vec3 local = R.transpose() * (c - o.pose.translation());
  // Half extents of the voxel's bounding box in the obstacle frame (the voxel itself when the
  // frames are aligned).
  const Vec3 h = 0.5 * size * R.cwiseAbs().transpose() * Vec3::Ones();
  if (o.shape == ShapeKind::kBox) {
    const Vec3 half = 0.5 * o.size;
    for (int i = 0; i < 3; ++i) {
      if (std::abs(local[i]) >= half[i] + h[i] - kTouch) return false;
    }
    return true;
  }
  if (std::abs(local.z()) >= 0.5 * o.length + h.z() - kTouch) return false;
  const double dx = std::max(std::abs(local.x()) - h.x(), 0.0);
  const double dy = std::max(std::abs(local.y()) - h.y(), 0.0);
  return std::hypot(dx, dy) < o.radius - kTouch;
}

CellMap::CellMap(const CellBounds& bounds, double resolution)
    : tree_(std::make_shared<octomap::OcTree>(resolution)), bounds_(bounds) {
  if (!(resolution > 0.0)) throw std::runtime_error("map resolution must be > 0, got " + std::to_string(resolution));
  for (int i = 0; i < 3; ++i) {
    if (!(bounds.min[i] < bounds.max[i])) throw std::runtime_error("map bounds: min must be below max on every axis");
  }
}

CellMap::CellMap(std::shared_ptr<octomap::OcTree> tree, const CellBounds& bounds)
    : tree_(std::move(tree)), bounds_(bounds) {}

CellMap::~CellMap() = default;
CellMap::CellMap(const CellMap& other)
    : tree_(std::make_shared<octomap::OcTree>(*other.tree_)), bounds_(other.bounds_) {}
CellMap& CellMap::operator=(const CellMap& other) {
  if (this != &other) {
    tree_ = std::make_shared<octomap::OcTree>(*other.tree_);
    bounds_ = other.bounds_;
  }
  return *this;
}
CellMap::CellMap(CellMap&&) noexcept = default;
CellMap& CellMap::operator=(CellMap&&) noexcept = default;

CellMap CellMap::from_cell(const CellModel& cell, double resolution) {
  CellMap map(cell.bounds, resolution);
  map.mark_known(cell.obstacles);
  return map;
}

void CellMap::mark_known(const std::vector<Obstacle>& obstacles) {
  octomap::OcTree& t = *tree_;
  const KeyBox box = key_box(t, bounds_.min, bounds_.max);
  if (box.empty()) return;
  const float occ = t.getClampingThresMaxLog();
  const float free = t.getClampingThresMinLog();
  const double r = t.getResolution();
  std::vector<const Obstacle*> near;
  for (int x = box.lo[0]; x <= box.hi[0]; ++x) {
    // Obstacles reaching this x slab (a cheap cull: the obstacle's bounding sphere).
    const double cx = centre(t, make_key(x, box.lo[1], box.lo[2])).x();
    near.clear();
    for (const auto& o : obstacles) {
      const double reach = o.shape == ShapeKind::kBox ? 0.5 * o.size.norm()
                                                     : std::hypot(o.radius, 0.5 * o.length);
      if (std::abs(o.pose.translation().x() - cx) < reach + r) near.push_back(&o);
    }
    for (int y = box.lo[1]; y <= box.hi[1]; ++y) {
      for (int z = box.lo[2]; z <= box.hi[2]; ++z) {
        const octomap::OcTreeKey k = make_key(x, y, z);
        const Vec3 c = centre(t, k);
        bool hit = false;
        for (const Obstacle* o : near) {
          if (voxel_overlaps(*o, c, r)) { hit = true; break; }
        }
        t.setNodeValue(k, hit ? occ : free, true);
      }
    }
  }
  t.updateInnerOccupancy();
  t.prune();
}

void CellMap::insert_cloud(const PointCloud& cloud, const Vec3& sensor_origin, double max_range) {
  octomap::Pointcloud scan;
  scan.reserve(cloud.size());
  for (const auto& p : cloud) {
    scan.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
  }
  const octomap::point3d origin(static_cast<float>(sensor_origin.x()), static_cast<float>(sensor_origin.y()),
                                static_cast<float>(sensor_origin.z()));
  // discretize: one ray per end voxel, much faster for dense scans and the same result.
  tree_->insertPointCloud(scan, origin, max_range, false, true);
}

Occupancy CellMap::at(const Vec3& p) const {
  return state_of(*tree_, tree_->search(p.x(), p.y(), p.z()));
}

std::size_t CellMap::count_in_box(const Vec3& lo, const Vec3& hi, Occupancy state) const {
  const octomap::OcTree& t = *tree_;
  const KeyBox box = key_box(t, lo, hi);
  std::size_t n = 0;
  if (box.empty()) return 0;
  for (int x = box.lo[0]; x <= box.hi[0]; ++x)
    for (int y = box.lo[1]; y <= box.hi[1]; ++y)
      for (int z = box.lo[2]; z <= box.hi[2]; ++z) {
        if (state_of(t, t.search(make_key(x, y, z))) == state) ++n;
      }
  return n;
}

void CellMap::write_bt(const std::filesystem::path& file) const {
  if (!tree_->writeBinaryConst(file.string())) throw std::runtime_error(file.string() + ": cannot write .bt map");
}

void CellMap::write_ot(const std::filesystem::path& file) const {
  if (!tree_->write(file.string())) throw std::runtime_error(file.string() + ": cannot write .ot map");
}

CellMap CellMap::read(const std::filesystem::path& file, const CellBounds& bounds) {
  const std::string ext = ext_of(file);
  if (!std::filesystem::exists(file)) throw std::runtime_error(file.string() + ": map file not found");
  if (ext == ".bt") {
    auto t = std::make_shared<octomap::OcTree>(kDefaultMapResolution);
    if (!t->readBinary(file.string())) throw std::runtime_error(file.string() + ": not a readable .bt octree");
    return CellMap(std::move(t), bounds);
  }
  if (ext == ".ot") {
    std::unique_ptr<octomap::AbstractOcTree> a(octomap::AbstractOcTree::read(file.string()));
    auto* t = dynamic_cast<octomap::OcTree*>(a.get());
    if (t == nullptr) throw std::runtime_error(file.string() + ": not a readable .ot OcTree");
    a.release();
    return CellMap(std::shared_ptr<octomap::OcTree>(t), bounds);
  }
  throw std::runtime_error(file.string() + ": unknown map format '" + ext + "' (expected .bt or .ot)");
}

MapCounts CellMap::counts() const {
  MapCounts c;
  const octomap::OcTree& t = *tree_;
  for (auto it = t.begin_leafs(), end = t.end_leafs(); it != end; ++it) {
    const double s = it.getSize();
    ++c.leaves;
    if (t.isNodeOccupied(*it)) {
      ++c.occupied_leaves;
      c.occupied_volume += s * s * s;
    } else {
      ++c.free_leaves;
      c.free_volume += s * s * s;
    }
  }
  c.memory_bytes = t.memoryUsage();
  return c;
}

double CellMap::resolution() const { return tree_->getResolution(); }

namespace {
/// The voxelised bounds as a box of voxel faces.
void voxel_box(const octomap::OcTree& t, const CellBounds& bounds, Vec3& lo, Vec3& hi) {
  const KeyBox b = key_box(t, bounds.min, bounds.max);
  const double r = t.getResolution();
  for (std::size_t i = 0; i < 3; ++i) {
    lo[static_cast<Eigen::Index>(i)] = (b.lo[i] - 32768) * r;
    hi[static_cast<Eigen::Index>(i)] = std::max(b.hi[i] - 32768 + 1, b.lo[i] - 32768) * r;
  }
}
}  // namespace

double CellMap::bounds_volume() const {
  Vec3 lo, hi;
  voxel_box(*tree_, bounds_, lo, hi);
  return (hi - lo).prod();
}

double CellMap::unknown_volume() const {
  Vec3 lo, hi;
  voxel_box(*tree_, bounds_, lo, hi);
  double known = 0.0;
  const octomap::OcTree& t = *tree_;
  for (auto it = t.begin_leafs(), end = t.end_leafs(); it != end; ++it) {
    const double h = 0.5 * it.getSize();
    const octomap::point3d c = it.getCoordinate();
    const Vec3 cc(static_cast<double>(c.x()), static_cast<double>(c.y()), static_cast<double>(c.z()));
    double v = 1.0;
    for (int i = 0; i < 3; ++i) v *= std::max(0.0, std::min(cc[i] + h, hi[i]) - std::max(cc[i] - h, lo[i]));
    known += v;
  }
  return std::max(bounds_volume() - known, 0.0);
}

std::shared_ptr<const octomap::OcTree> CellMap::collision_tree(bool unknown_is_occupied) const {
  // A copy in both cases: the checker keeps a snapshot, later scans do not change it.
  auto copy = std::make_shared<octomap::OcTree>(*tree_);
  if (!unknown_is_occupied) return copy;
  const KeyBox box = key_box(*copy, bounds_.min, bounds_.max);
  if (!box.empty()) {
    fill_unknown(*copy, box, {0, 0, 0}, 0, copy->getClampingThresMaxLog());
    copy->updateInnerOccupancy();
    copy->prune();
  }
  return copy;
}

}  // namespace coweld
