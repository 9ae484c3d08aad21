#include "host/calib/base_calibration.hpp"

#include "common/control/object_pose_estimate.hpp"

#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace coweld::calib {
namespace {

constexpr double kPairAngle = 0.5;     // rad (29 deg)
constexpr double kMaxPairAngle = 2.6;  // rad (149 deg)

std::string deg(double rad) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2f deg", rad * 180.0 / kPi);
  return b;
}

/// The rotation closest (Frobenius) to H's correlation: R = V diag(1, 1, det) U^T for H = U S V^T.
Mat3 kabsch(const Mat3& h, Vec3& singular) {
  const Eigen::JacobiSVD<Mat3> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  singular = svd.singularValues();
  Mat3 d = Mat3::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0.0 ? -1.0 : 1.0;
  return svd.matrixV() * d * svd.matrixU().transpose();
}

}  // namespace

BaseCalibration calibrate_base(std::span<const ChainSample> samples, const Vec6& stiffness, const Pose& grip_reference,
                               const Pose& base_other) {
  if (samples.size() < 10) {
    throw std::invalid_argument("base calibration needs at least 10 closed-chain samples, got " +
                                std::to_string(samples.size()));
  }
  if (!grasp_stiffness_valid(stiffness)) {
    throw std::invalid_argument("base calibration needs the grasp stiffness (control.grasp_stiffness, every entry > 0)");
  }
  const std::size_t n = samples.size();
  std::vector<Pose> o(n), m(n);
  for (std::size_t k = 0; k < n; ++k) {
    const ChainSample& s = samples[k];
    o[k] = object_pose_estimate(s.tcp_reference, s.wrench_reference, stiffness, grip_reference);
    m[k] = s.tcp_other * grasp_deflection(s.wrench_other, stiffness);
  }

  // Rotation: each sample paired with the next one the other grip has turned at least
  // kPairAngle from (two pointers along the run), so that every pair carries a clear rotation
  // and none comes near pi, where a rotation vector's sign is ill-defined.
  BaseCalibration out;
  out.samples = n;
  std::vector<Vec3> alpha, beta;
  Mat3 h = Mat3::Zero();
  std::size_t j = 1;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    j = std::max(j, i + 1);
    Vec3 b = log_so3(m[i].linear() * m[j].linear().transpose());
    while (b.norm() < kPairAngle && j + 1 < n) {
      ++j;
      b = log_so3(m[i].linear() * m[j].linear().transpose());
    }
    if (b.norm() < kPairAngle) break;  // the rest of the run turns less than that
    if (b.norm() > kMaxPairAngle) continue;
    const Vec3 a = log_so3(o[i].linear() * o[j].linear().transpose());
    alpha.push_back(a);
    beta.push_back(b);
    h += b * a.transpose();
  }
  const std::size_t pairs = alpha.size();
  if (pairs < 10) {
    throw std::invalid_argument("base calibration: the object turned too little: " + std::to_string(pairs) +
                                " sample pairs turned by " + deg(kPairAngle) + " or more, need 10");
  }
  out.pairs = pairs;
  Mat3 b2 = Mat3::Zero();
  for (const Vec3& b : beta) b2 += b * b.transpose();
  const Eigen::JacobiSVD<Mat3> ex(b2 / static_cast<double>(pairs));
  out.excitation = ex.singularValues().cwiseSqrt();
  if (!(out.excitation[1] >= kMinRotationExcitation)) {
    throw std::invalid_argument("base calibration: the object turned too little about a second direction (" +
                                deg(out.excitation[0]) + " and " + deg(out.excitation[1]) + " RMS between the pairs, need " +
                                deg(kMinRotationExcitation) + " about two): the rotation error is not observable");
  }
  Vec3 unused;
  const Mat3 c = kabsch(h, unused);
  double r2 = 0.0;
  for (std::size_t i = 0; i < pairs; ++i) r2 += (alpha[i] - c * beta[i]).squaredNorm();
  out.rotation_residual_rms = std::sqrt(r2 / static_cast<double>(pairs));

  // Translation: [I  -R_O] [t; g] = p_O - C p_M, normal equations.
  Eigen::Matrix<double, 6, 6> ata = Eigen::Matrix<double, 6, 6>::Zero();
  Vec6 atb = Vec6::Zero();
  for (std::size_t k = 0; k < n; ++k) {
    Eigen::Matrix<double, 3, 6> a;
    a << Mat3::Identity(), -o[k].linear();
    const Vec3 b = o[k].translation() - c * m[k].translation();
    ata += a.transpose() * a;
    atb += a.transpose() * b;
  }
  const Vec6 x = ata.ldlt().solve(atb);
  const Vec3 t = x.head<3>();
  const Vec3 g = x.tail<3>();
  double t2 = 0.0;
  Mat3 rg = Mat3::Zero();
  for (std::size_t k = 0; k < n; ++k) {
    t2 += (c * m[k].translation() + t - o[k].translation() - o[k].linear() * g).squaredNorm();
    rg += (o[k].linear().transpose() * c * m[k].linear()).transpose();  // for the mean grip rotation
  }
  out.translation_residual_rms = std::sqrt(t2 / static_cast<double>(n));
  out.world_correction = make_pose(c, t);
  out.base_error = base_other.inverse() * out.world_correction * base_other;
  out.grip_in_object = make_pose(kabsch(rg, unused), g);
  return out;
}

}  // namespace coweld::calib
