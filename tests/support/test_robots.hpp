#pragma once
// The two shipped robots (data/robots/) built in code for the kinematics tests and
// benchmarks, independent of the robot files, plus an independent modified-DH reference
// chain of each (T_i = Rx(alpha_i) Tx(a_i) Rz(theta_i + s_i q_i) Tz(d_i), whose flange is the
// OPW flange turned by Rz(pi)) and the same chain as an Orocos KDL chain.

#include "common/model/robot_model.hpp"
#include "common/math/se3.hpp"

#include <kdl/chain.hpp>
#include <kdl/frames.hpp>
#include <kdl/joint.hpp>
#include <kdl/segment.hpp>

#include <array>
#include <random>

namespace coweld::test {

inline RobotModel er16_1600() {
  RobotModel m;
  m.name = "er16-1600";
  m.opw.a1 = 0.160;
  m.opw.a2 = -0.130;
  m.opw.b = 0.0;
  m.opw.c1 = 0.412;
  m.opw.c2 = 0.680;
  m.opw.c3 = 0.750;
  m.opw.c4 = 0.095;
  m.opw.offsets = {0.0, 0.0, -kPi / 2.0, 0.0, 0.0, 0.0};
  m.opw.sign_corrections = {-1, 1, 1, -1, 1, -1};
  const std::array<double, 6> lo{-180, -60, -170, -360, -130, -360};
  const std::array<double, 6> hi{180, 140, 80, 360, 130, 360};
  const std::array<double, 6> vel{235, 235, 285, 480, 410, 705};  // iER12-1510's figures
  for (int i = 0; i < 6; ++i) {
    m.limits.lower[i] = deg2rad(lo[i]);
    m.limits.upper[i] = deg2rad(hi[i]);
    m.limits.max_velocity[i] = deg2rad(vel[i]);
  }
  return m;
}

inline RobotModel ier8_720() {
  RobotModel m;
  m.name = "ier8-720-mi";
  m.opw.a1 = 0.040;
  m.opw.a2 = -0.040;
  m.opw.b = 0.0;
  m.opw.c1 = 0.391;
  m.opw.c2 = 0.340;
  m.opw.c3 = 0.345;
  m.opw.c4 = 0.080;
  m.opw.offsets = {0.0, 0.0, -kPi / 2.0, 0.0, 0.0, 0.0};
  m.opw.sign_corrections = {-1, 1, 1, -1, 1, -1};
  const std::array<double, 6> lo{-170, -80, -190, -190, -120, -360};
  const std::array<double, 6> hi{170, 135, 65, 190, 120, 360};
  const std::array<double, 6> vel{335, 330, 405, 500, 450, 705};
  const std::array<double, 6> acc{1740, 870, 1350, 2200, 2937, 2400};
  for (int i = 0; i < 6; ++i) {
    m.limits.lower[i] = deg2rad(lo[i]);
    m.limits.upper[i] = deg2rad(hi[i]);
    m.limits.max_velocity[i] = deg2rad(vel[i]);
    m.limits.max_acceleration[i] = deg2rad(acc[i]);
  }
  return m;
}

/// Modified DH table (Craig): metres and radians.
struct DhTable {
  std::array<double, 6> alpha, a, d, theta;
  std::array<int, 6> sign;
};

/// Gives the ER16's literal table (below); the iER8's follows from its OPW figures the same way
/// (a = [0, a1, c2, -a2, 0, 0], d = [c1, 0, 0, c3, 0, c4]).
inline DhTable dh_table(const RobotModel& m) {
  const OpwParameters& p = m.opw;
  DhTable t;
  t.alpha = {0.0, -kPi / 2, 0.0, -kPi / 2, kPi / 2, -kPi / 2};
  t.a = {0.0, p.a1, p.c2, -p.a2, 0.0, 0.0};
  t.d = {p.c1, 0.0, 0.0, p.c3, 0.0, p.c4};
  t.theta = {0.0, -kPi / 2, 0.0, 0.0, 0.0, 0.0};
  t.sign = p.sign_corrections;
  return t;
}

/// The literal, independently written ER16 table in mm and degrees, converted (checks dh_table()).
inline DhTable er16_dh_from_spec() {
  DhTable t;
  const std::array<double, 6> alpha{0, -90, 0, -90, 90, -90};
  const std::array<double, 6> a{0, 160, 680, 130, 0, 0};
  const std::array<double, 6> d{412, 0, 0, 750, 0, 95};
  const std::array<double, 6> theta{0, -90, 0, 0, 0, 0};
  for (int i = 0; i < 6; ++i) {
    t.alpha[i] = deg2rad(alpha[i]);
    t.a[i] = a[i] / 1000.0;
    t.d[i] = d[i] / 1000.0;
    t.theta[i] = deg2rad(theta[i]);
  }
  t.sign = {-1, 1, 1, -1, 1, -1};
  return t;
}

/// DH frames 0..6 in the base (frame i carries joint i's z axis); [6] is the DH flange.
inline std::array<Pose, 7> dh_frames(const DhTable& t, const Joints& q) {
  std::array<Pose, 7> f;
  f[0] = Pose::Identity();
  for (int i = 0; i < 6; ++i) {
    f[i + 1] = f[i] * rotation(rot_x(t.alpha[i])) * translation(Vec3(t.a[i], 0, 0)) *
               rotation(rot_z(t.theta[i] + t.sign[i] * q[i])) * translation(Vec3(0, 0, t.d[i]));
  }
  return f;
}

/// The DH flange, turned back by Rz(pi) onto the OPW flange.
inline Pose dh_opw_flange(const DhTable& t, const Joints& q) {
  return dh_frames(t, q)[6] * rotation(rot_z(kPi));
}

/// The same chain in KDL: joint i a RotZ with scale s_i, then the fixed part
/// Rz(theta_i) Tz(d_i) Rx(alpha_i+1) Tx(a_i+1); its tip is the DH flange. (KDL 1.5's
/// Joint::pose() ignores the joint offset, so theta_i lives in the fixed frame.)
inline KDL::Chain kdl_chain(const DhTable& t) {
  KDL::Chain c;
  c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::Fixed), KDL::Frame::DH_Craig1989(t.a[0], t.alpha[0], 0, 0)));
  for (int i = 0; i < 6; ++i) {
    KDL::Frame tip = KDL::Frame(KDL::Rotation::RotZ(t.theta[i])) * KDL::Frame(KDL::Vector(0, 0, t.d[i]));
    if (i + 1 < 6) tip = tip * KDL::Frame::DH_Craig1989(t.a[i + 1], t.alpha[i + 1], 0, 0);
    c.addSegment(KDL::Segment(KDL::Joint(KDL::Joint::RotZ, t.sign[i]), tip));
  }
  return c;
}

inline Pose from_kdl(const KDL::Frame& f) {
  Pose p = Pose::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) p.linear()(r, c) = f.M(r, c);
    p.translation()[r] = f.p[r];
  }
  return p;
}

inline KDL::Frame to_kdl(const Pose& p) {
  const Mat3& r = p.linear();
  return KDL::Frame(KDL::Rotation(r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0), r(2, 1), r(2, 2)),
                    KDL::Vector(p.translation().x(), p.translation().y(), p.translation().z()));
}

/// Uniform joint vector within the limits.
inline Joints random_joints(const RobotModel& m, std::mt19937_64& rng) {
  Joints q;
  for (int i = 0; i < 6; ++i) {
    std::uniform_real_distribution<double> u(m.limits.lower[i], m.limits.upper[i]);
    q[i] = u(rng);
  }
  return q;
}

/// Position error (m) plus rotation angle error (rad) between two poses.
inline double pose_distance(const Pose& a, const Pose& b) {
  return (a.translation() - b.translation()).norm() + rotation_angle_between(a.linear(), b.linear());
}

}  // namespace coweld::test
