#pragma once
// Grip matrix and load distribution of an object held by N transfer robots (paper Eq. 15-19,
// 22, generalised block-wise from the paper's N = 2). RT-safe: every function is noexcept and
// allocation-free.
//
// Conventions. All wrenches are [force; moment] in the world frame. h = [h_1; ...; h_N] stacks
// the wrench h_i that robot i applies to the object, taken at its contact point c_i;
// r_i = c_i - c_m is the world-frame lever from the centre of mass to contact i; S(r) = skew(r).
//   W     = [I 0 I 0 ...; S(r_1) I S(r_2) I ...]                 (6 x 6N)   h_m = W h
//   W_dag = (1/N) [G_1; G_2; ...; G_N],  G_i = [I 0; -S(r_i) I]  (6N x 6)
//   V     = block column k = 1..N-1 holds +G_k at robot k, -G_{k+1} at robot k+1 (6N x 6(N-1))
// W_i G_i = I (a wrench moved to contact i and back), hence W W_dag = I and W V = 0.
// For N = 2 these are exactly the paper's Eq. 18 (with the last block -S(r_2), the paper's +S
// is a typo: only -S gives W W_dag = I) and Eq. 19. For N > 2, internal wrench k is the
// wrench (referred to the centre of mass) that robot k applies and robot k+1 takes back:
// consecutive pairwise differences. V's block-bidiagonal structure with invertible G_i gives
// full column rank 6(N-1) = dim null(W), so V spans every internal wrench.
// Measured split (Eq. 22): h_Er = W_dag W h_r, h_Ir = (I - W_dag W) h_r; P = W_dag W is a
// (non-orthogonal) projector whose null space is range(V).
//
// Size choice: N is a runtime value (it comes from the cell file), so matrices use Eigen's
// fixed-MAXIMUM dynamic sizes, Matrix<double, Dynamic, Dynamic, 0, MaxRows, MaxCols>: the
// storage is an in-object array of the maximum size and Eigen never heap-allocates for them
// (proved by the allocation test). The alternative, a template on N, would make the firmware
// dispatch on N at every call site for no gain at these sizes. The hot path does not form the
// 6N x 6N matrices at all: resultant(), distribute() and split_measured() work block-wise in
// O(N). The explicit matrices are for set-up, inspection and tests.

#include "common/math/se3.hpp"

#include <array>
#include <cstdint>
#include <span>

namespace coweld {

inline constexpr int kMaxTransferRobots = 4;
inline constexpr int kMaxWrenchStack = 6 * kMaxTransferRobots;        // rows of h
inline constexpr int kMaxInternalStack = 6 * (kMaxTransferRobots - 1);  // rows of h_i

/// Stacked per-robot wrenches h (6N).
using WrenchStack = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxWrenchStack, 1>;
/// Stacked internal wrenches h_i (6(N-1)).
using InternalStack = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxInternalStack, 1>;
/// W (6 x 6N).
using GripMatrix = Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxWrenchStack>;
/// W_dag (6N x 6).
using GripPinv = Eigen::Matrix<double, Eigen::Dynamic, 6, 0, kMaxWrenchStack, 6>;
/// V (6N x 6(N-1)).
using InternalBasis =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxWrenchStack, kMaxInternalStack>;
/// 6N x 6N (the projector W_dag W and its complement).
using StackMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxWrenchStack, kMaxWrenchStack>;

enum class GripStatus : std::uint8_t {
  kOk,
  kBadRobotCount,  // count outside [1, kMaxTransferRobots]
  kBadSize,        // an input stack does not have 6 * count (or 6 * (count - 1)) rows
};

const char* to_string(GripStatus s) noexcept;

/// Where the transfer robots hold the object: lever r_i (world frame, centre of mass ->
/// contact i) of each of the first `count` robots.
struct GraspSet {
  int count = 0;
  std::array<Vec3, kMaxTransferRobots> r{};
};

/// kOk when 1 <= count <= kMaxTransferRobots (N = 1 is allowed: W is then invertible and V
/// has no columns).
GripStatus check(const GraspSet& g) noexcept;

/// Grasp set of an object at pose t_w_m (centre-of-mass frame m in world) held at contact
/// frames whose poses in m are t_m_c[i]: r_i = R_w_m * p_m_ci. Fails on a bad count.
GripStatus make_grasp_set(const Pose& t_w_m, std::span<const Pose> t_m_c, GraspSet& out) noexcept;

/// G_i = [I 0; -S(r_i) I]: moves a wrench referred to the centre of mass to contact i.
Mat6 wrench_to_contact(const Vec3& r) noexcept;

/// Explicit matrices; a bad count gives 0-column / 0-row results.
GripMatrix grip_matrix(const GraspSet& g) noexcept;             // W
GripPinv grip_pinv(const GraspSet& g) noexcept;                 // W_dag
InternalBasis internal_basis(const GraspSet& g) noexcept;       // V
StackMatrix external_projector(const GraspSet& g) noexcept;     // W_dag W
StackMatrix internal_projector(const GraspSet& g) noexcept;     // I - W_dag W

/// Block i (6 rows) of a stack.
inline Vec6 block(const WrenchStack& h, int i) noexcept { return h.segment<6>(6 * i); }
/// Sum of the N blocks of a stack (the paper's h_1 + h_2 + ... of wrenches at their contacts).
Vec6 sum_blocks(const WrenchStack& h) noexcept;

/// h_m = W h, block-wise.
GripStatus resultant(const GraspSet& g, const WrenchStack& h, Vec6& h_m) noexcept;

/// Desired distribution (Eq. 17, 21): h_E = W_dag h_m, h_I = V h_i, h = h_E + h_I.
struct WrenchSplit {
  WrenchStack external;  // h_E (or h_Er for a measurement)
  WrenchStack internal;  // h_I (or h_Ir)
};
GripStatus distribute(const GraspSet& g, const Vec6& h_m, const InternalStack& h_i,
                      WrenchSplit& out) noexcept;

/// Measured split (Eq. 22): external = W_dag W h_r, internal = h_r - external.
GripStatus split_measured(const GraspSet& g, const WrenchStack& h_r, WrenchSplit& out) noexcept;

}  // namespace coweld
