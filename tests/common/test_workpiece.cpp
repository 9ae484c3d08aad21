// Mass properties of the two-pipe workpiece against closed forms and an independent numerical
// integration, and the default grasp frames.
#include "common/model/workpiece.hpp"

#include <gtest/gtest.h>

#include <stdexcept>

namespace coweld {
namespace {

// Mass, first and second moments of a hollow cylinder by midpoint quadrature over
// (rho, phi, s); the cylinder's axis is `axis`, its centre `centre`.
struct Moments {
  double mass = 0.0;
  Vec3 first = Vec3::Zero();
  Mat3 second = Mat3::Zero();  // integral of rho (|p|^2 I - p p^T) about the origin of o
};

void integrate_cylinder(double ro, double ri, double l, double density, const Vec3& centre,
                        const Mat3& axes, Moments& m) {
  const int nr = 6, nphi = 240, ns = 120;
  const double dr = (ro - ri) / nr, dphi = 2.0 * kPi / nphi, ds = l / ns;
  for (int i = 0; i < nr; ++i) {
    const double rho = ri + (i + 0.5) * dr;
    for (int j = 0; j < nphi; ++j) {
      const double phi = (j + 0.5) * dphi;
      for (int k = 0; k < ns; ++k) {
        const double s = -0.5 * l + (k + 0.5) * ds;
        const Vec3 p = centre + axes * Vec3(rho * std::cos(phi), rho * std::sin(phi), s);
        const double dm = density * rho * dr * dphi * ds;
        m.mass += dm;
        m.first += dm * p;
        m.second += dm * (p.squaredNorm() * Mat3::Identity() - p * p.transpose());
      }
    }
  }
}

TEST(Workpiece, HollowCylinderClosedForm) {
  const double ro = 0.051, ri = 0.048, l = 0.12, rho = 1000.0;
  const MassProperties c = hollow_cylinder(ro, ri, l, rho);
  const double m = rho * kPi * (ro * ro - ri * ri) * l;
  EXPECT_NEAR(c.mass, m, 1e-15);
  EXPECT_NEAR(c.mass, 0.11196, 1e-5);  // by hand: pi * 2.97e-4 m^2 * 0.12 m * 1000 kg/m^3
  EXPECT_NEAR(c.inertia(2, 2), 0.5 * m * (ro * ro + ri * ri), 1e-15);
  EXPECT_NEAR(c.inertia(0, 0), m * (3.0 * (ro * ro + ri * ri) + l * l) / 12.0, 1e-15);
  EXPECT_NEAR(c.inertia(1, 1), c.inertia(0, 0), 1e-18);
  EXPECT_TRUE(c.com.isZero());
  // Thin-wall limit: a ring of radius ro has I_axial = m ro^2.
  const MassProperties thin = hollow_cylinder(ro, ro - 1e-7, l, rho);
  EXPECT_NEAR(thin.inertia(2, 2) / (thin.mass * ro * ro), 1.0, 1e-5);
  // Solid limit: I_axial = m ro^2 / 2.
  const MassProperties solid = hollow_cylinder(ro, 0.0, l, rho);
  EXPECT_NEAR(solid.inertia(2, 2), 0.5 * solid.mass * ro * ro, 1e-15);
}

TEST(Workpiece, PaperPipesMatchNumericalIntegration) {
  const Workpiece w;  // paper values
  const MassProperties mp = mass_properties(w);

  Moments num;
  integrate_cylinder(w.pipe_a.radius, w.pipe_a.radius - w.wall, w.pipe_a.length, w.density,
                     Vec3::Zero(), rot_y(kPi / 2.0), num);
  integrate_cylinder(w.pipe_b.radius, w.pipe_b.radius - w.wall, w.pipe_b.length, w.density,
                     Vec3(0, 0, w.pipe_a.radius + 0.5 * w.pipe_b.length), Mat3::Identity(), num);
  const Vec3 com = num.first / num.mass;
  // Shift the second moment from the origin to the centre of mass.
  const Mat3 inertia = num.second - num.mass * (com.squaredNorm() * Mat3::Identity() - com * com.transpose());

  EXPECT_NEAR(mp.mass, num.mass, 1e-6 * num.mass);
  EXPECT_NEAR(mp.mass, 0.1768, 1e-3);
  EXPECT_LT((mp.com - com).norm(), 1e-6);
  EXPECT_NEAR(mp.com.x(), 0.0, 1e-15);
  EXPECT_NEAR(mp.com.y(), 0.0, 1e-15);
  EXPECT_GT(mp.com.z(), 0.0);  // Rb sits on top
  EXPECT_LT((mp.inertia - inertia).norm(), 2e-4 * inertia.norm()) << mp.inertia << "\n\n" << inertia;
  EXPECT_LT((mp.inertia - mp.inertia.transpose()).norm(), 1e-18);
  // Principal axes are those of o: x and y differ (Ra lies along x).
  EXPECT_NEAR(mp.inertia(0, 1), 0.0, 1e-15);
  // Rb is symmetric about z and sits on the z axis, so only Ra makes Iyy and Ixx differ:
  // Iyy - Ixx = Ra's transverse minus its axial inertia.
  const double ra = w.pipe_a.radius, ria = ra - w.wall, la = w.pipe_a.length;
  const double ma = w.density * kPi * (ra * ra - ria * ria) * la;
  const double diff = ma * (3.0 * (ra * ra + ria * ria) + la * la) / 12.0 - 0.5 * ma * (ra * ra + ria * ria);
  EXPECT_NEAR(mp.inertia(1, 1) - mp.inertia(0, 0), diff, 1e-15);
}

TEST(Workpiece, GraspFrames) {
  const Workpiece w;
  const Pose a_minus = grasp_tcp_in_object(w, Pipe::kA, -1, 0.0);
  EXPECT_LT((a_minus.translation() - Vec3(-0.06, 0, 0)).norm(), 1e-15);
  EXPECT_LT((a_minus.linear().col(2) - Vec3::UnitX()).norm(), 1e-15);  // into the pipe
  EXPECT_LT((a_minus.linear().col(0) - Vec3::UnitZ()).norm(), 1e-15);
  const Pose a_plus = grasp_tcp_in_object(w, Pipe::kA, 1, 0.0);
  EXPECT_LT((a_plus.linear().col(2) + Vec3::UnitX()).norm(), 1e-15);
  const Pose b_plus = grasp_tcp_in_object(w, Pipe::kB, 1, 0.0);
  EXPECT_LT((b_plus.translation() - Vec3(0, 0, 0.051 + 0.08)).norm(), 1e-15);
  EXPECT_LT((b_plus.linear().col(2) + Vec3::UnitZ()).norm(), 1e-15);
  for (const Pose& p : {a_minus, a_plus, b_plus}) {
    EXPECT_LT((p.linear().transpose() * p.linear() - Mat3::Identity()).norm(), 1e-15);
    EXPECT_NEAR(p.linear().determinant(), 1.0, 1e-15);
  }
  // Roll turns about the TCP z axis only.
  const Pose rolled = grasp_tcp_in_object(w, Pipe::kA, -1, deg2rad(30.0));
  EXPECT_LT((rolled.linear().col(2) - a_minus.linear().col(2)).norm(), 1e-15);
  EXPECT_NEAR(rolled.linear().col(0).dot(a_minus.linear().col(0)), std::cos(deg2rad(30.0)), 1e-15);
  EXPECT_THROW(grasp_tcp_in_object(w, Pipe::kB, -1, 0.0), std::invalid_argument);
  EXPECT_THROW(grasp_tcp_in_object(w, Pipe::kA, 0, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace coweld
