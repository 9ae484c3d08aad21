#include "host/plan/placement_measures.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

namespace coweld::plan {
namespace {

// J J^T of a 6-axis arm's translational Jacobian is symmetric positive semi-definite; an LDLT
// whose pivots fall below this (relative to the largest) is treated as singular.
constexpr double kRelativePivot = 1e-12;

bool factor(const Mat36& j, Eigen::LDLT<Mat3>& ldlt) {
  const Mat3 jjt = j * j.transpose();
  ldlt.compute(jjt);
  if (ldlt.info() != Eigen::Success) return false;
  const Vec3 d = ldlt.vectorD();
  const double dmax = d.cwiseAbs().maxCoeff();
  return dmax > 0.0 && d.minCoeff() > kRelativePivot * dmax;
}

}  // namespace

bool common_velocity_matrix(std::span<const Mat36> jacobians, Mat3& jvc) {
  Mat3 sum = Mat3::Zero();
  Eigen::LDLT<Mat3> ldlt;
  for (const Mat36& j : jacobians) {
    if (!factor(j, ldlt)) return false;
    sum += ldlt.solve(Mat3::Identity());
  }
  jvc = 0.5 * (sum + sum.transpose());
  return true;
}

double directional_manipulability(std::span<const Mat36> jacobians, const Vec3& u) {
  double quad = 0.0;
  Eigen::LDLT<Mat3> ldlt;
  for (const Mat36& j : jacobians) {
    if (!factor(j, ldlt)) return 0.0;
    quad += u.dot(ldlt.solve(u));
  }
  return quad > 0.0 ? 1.0 / quad : 0.0;
}

double worst_direction_manipulability(std::span<const Mat36> jacobians) {
  Mat3 jvc;
  if (!common_velocity_matrix(jacobians, jvc)) return 0.0;
  const Eigen::SelfAdjointEigenSolver<Mat3> es(jvc, Eigen::EigenvaluesOnly);
  const double lmax = es.eigenvalues().maxCoeff();
  return lmax > 0.0 ? 1.0 / lmax : 0.0;
}

double joint_exercise(std::span<const Joints> trajectory, const Joints& weights) {
  double sum = 0.0;
  for (std::size_t k = 1; k < trajectory.size(); ++k) {
    const Joints d = trajectory[k] - trajectory[k - 1];
    sum += weights.dot(d.cwiseProduct(d));
  }
  return sum;
}

}  // namespace coweld::plan
