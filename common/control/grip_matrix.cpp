#include "common/control/grip_matrix.hpp"

namespace coweld {
namespace {

bool count_ok(int n) noexcept { return n >= 1 && n <= kMaxTransferRobots; }

}  // namespace

const char* to_string(GripStatus s) noexcept {
  switch (s) {
    case GripStatus::kOk:
      return "ok";
    case GripStatus::kBadRobotCount:
      return "transfer robot count outside [1, kMaxTransferRobots]";
    case GripStatus::kBadSize:
      return "wrench stack size does not match the transfer robot count";
  }
  return "unknown grip status";
}

GripStatus check(const GraspSet& g) noexcept {
  return count_ok(g.count) ? GripStatus::kOk : GripStatus::kBadRobotCount;
}

GripStatus make_grasp_set(const Pose& t_w_m, std::span<const Pose> t_m_c, GraspSet& out) noexcept {
  if (t_m_c.size() < 1 || t_m_c.size() > static_cast<std::size_t>(kMaxTransferRobots)) {
    return GripStatus::kBadRobotCount;
  }
  out.count = static_cast<int>(t_m_c.size());
  for (int i = 0; i < out.count; ++i) {
    out.r[static_cast<std::size_t>(i)] =
        t_w_m.linear() * t_m_c[static_cast<std::size_t>(i)].translation();
  }
  return GripStatus::kOk;
}

Mat6 wrench_to_contact(const Vec3& r) noexcept {
  Mat6 g = Mat6::Identity();
  g.bottomLeftCorner<3, 3>() = -skew(r);
  return g;
}

GripMatrix grip_matrix(const GraspSet& g) noexcept {
  GripMatrix w;
  if (!count_ok(g.count)) {
    w.resize(6, 0);
    return w;
  }
  w.setZero(6, 6 * g.count);
  for (int i = 0; i < g.count; ++i) {
    w.block<3, 3>(0, 6 * i).setIdentity();
    w.block<3, 3>(3, 6 * i) = skew(g.r[static_cast<std::size_t>(i)]);
    w.block<3, 3>(3, 6 * i + 3).setIdentity();
  }
  return w;
}

GripPinv grip_pinv(const GraspSet& g) noexcept {
  GripPinv p;
  if (!count_ok(g.count)) {
    p.resize(0, 6);
    return p;
  }
  p.resize(6 * g.count, 6);
  const double inv_n = 1.0 / static_cast<double>(g.count);
  for (int i = 0; i < g.count; ++i) {
    p.block<6, 6>(6 * i, 0) = inv_n * wrench_to_contact(g.r[static_cast<std::size_t>(i)]);
  }
  return p;
}

InternalBasis internal_basis(const GraspSet& g) noexcept {
  InternalBasis v;
  if (!count_ok(g.count)) {
    v.resize(0, 0);
    return v;
  }
  v.setZero(6 * g.count, 6 * (g.count - 1));
  for (int k = 0; k + 1 < g.count; ++k) {
    v.block<6, 6>(6 * k, 6 * k) = wrench_to_contact(g.r[static_cast<std::size_t>(k)]);
    v.block<6, 6>(6 * (k + 1), 6 * k) = -wrench_to_contact(g.r[static_cast<std::size_t>(k + 1)]);
  }
  return v;
}

StackMatrix external_projector(const GraspSet& g) noexcept {
  StackMatrix p;
  if (!count_ok(g.count)) {
    p.resize(0, 0);
    return p;
  }
  // Block (i, j) of W_dag W is (1/N) G_i W_j; built block-wise so no 6N x 6 x 6N product
  // temporaries are needed.
  const int n = g.count;
  p.resize(6 * n, 6 * n);
  const double inv_n = 1.0 / static_cast<double>(n);
  for (int i = 0; i < n; ++i) {
    const Mat6 gi = wrench_to_contact(g.r[static_cast<std::size_t>(i)]);
    for (int j = 0; j < n; ++j) {
      // W_j = G_j^{-1} = [I 0; S(r_j) I].
      const Mat6 wj = wrench_to_contact(-g.r[static_cast<std::size_t>(j)]);
      p.block<6, 6>(6 * i, 6 * j) = inv_n * (gi * wj);
    }
  }
  return p;
}

StackMatrix internal_projector(const GraspSet& g) noexcept {
  StackMatrix p = external_projector(g);
  p = -p;
  p.diagonal().array() += 1.0;
  return p;
}

Vec6 sum_blocks(const WrenchStack& h) noexcept {
  Vec6 s = Vec6::Zero();
  for (Eigen::Index i = 0; i + 6 <= h.size(); i += 6) s += h.segment<6>(i);
  return s;
}

GripStatus resultant(const GraspSet& g, const WrenchStack& h, Vec6& h_m) noexcept {
  if (!count_ok(g.count)) return GripStatus::kBadRobotCount;
  if (h.size() != 6 * g.count) return GripStatus::kBadSize;
  Vec3 f = Vec3::Zero();
  Vec3 n = Vec3::Zero();
  for (int i = 0; i < g.count; ++i) {
    const Vec3 fi = h.segment<3>(6 * i);
    f += fi;
    n += h.segment<3>(6 * i + 3) + g.r[static_cast<std::size_t>(i)].cross(fi);
  }
  h_m.head<3>() = f;
  h_m.tail<3>() = n;
  return GripStatus::kOk;
}

namespace {

// h_E = W_dag h_m into `out`: block i = (1/N) [f; n - r_i x f].
void distribute_external(const GraspSet& g, const Vec6& h_m, WrenchStack& out) noexcept {
  out.resize(6 * g.count);
  const double inv_n = 1.0 / static_cast<double>(g.count);
  const Vec3 f = h_m.head<3>();
  const Vec3 n = h_m.tail<3>();
  for (int i = 0; i < g.count; ++i) {
    out.segment<3>(6 * i) = inv_n * f;
    out.segment<3>(6 * i + 3) = inv_n * (n - g.r[static_cast<std::size_t>(i)].cross(f));
  }
}

}  // namespace

GripStatus distribute(const GraspSet& g, const Vec6& h_m, const InternalStack& h_i,
                      WrenchSplit& out) noexcept {
  if (!count_ok(g.count)) return GripStatus::kBadRobotCount;
  if (h_i.size() != 6 * (g.count - 1)) return GripStatus::kBadSize;
  distribute_external(g, h_m, out.external);
  // h_I = V h_i: robot k gets +G_k h_i,k and -G_k h_i,k-1.
  out.internal.setZero(6 * g.count);
  for (int k = 0; k + 1 < g.count; ++k) {
    const Vec3 f = h_i.segment<3>(6 * k);
    const Vec3 n = h_i.segment<3>(6 * k + 3);
    const Vec3& ra = g.r[static_cast<std::size_t>(k)];
    const Vec3& rb = g.r[static_cast<std::size_t>(k + 1)];
    out.internal.segment<3>(6 * k) += f;
    out.internal.segment<3>(6 * k + 3) += n - ra.cross(f);
    out.internal.segment<3>(6 * (k + 1)) -= f;
    out.internal.segment<3>(6 * (k + 1) + 3) -= n - rb.cross(f);
  }
  return GripStatus::kOk;
}

GripStatus split_measured(const GraspSet& g, const WrenchStack& h_r, WrenchSplit& out) noexcept {
  Vec6 h_m;
  const GripStatus s = resultant(g, h_r, h_m);
  if (s != GripStatus::kOk) return s;
  distribute_external(g, h_m, out.external);
  out.internal = h_r - out.external;
  return GripStatus::kOk;
}

}  // namespace coweld
