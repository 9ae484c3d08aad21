#include "common/model/workpiece.hpp"

#include <stdexcept>

namespace coweld {

MassProperties hollow_cylinder(double ro, double ri, double l, double density) {
  MassProperties mp;
  mp.mass = density * kPi * (ro * ro - ri * ri) * l;
  const double r2 = ro * ro + ri * ri;
  const double axial = 0.5 * mp.mass * r2;
  const double transverse = mp.mass * (3.0 * r2 + l * l) / 12.0;
  mp.inertia = Vec3(transverse, transverse, axial).asDiagonal();
  return mp;
}

MassProperties mass_properties(const Workpiece& w) {
  const double ra = w.pipe_a.radius;
  const double rb = w.pipe_b.radius;
  MassProperties a = hollow_cylinder(ra, ra - w.wall, w.pipe_a.length, w.density);
  MassProperties b = hollow_cylinder(rb, rb - w.wall, w.pipe_b.length, w.density);
  // Ra's axis is x_o: turn its z-axis inertia onto x.
  const Mat3 to_x = rot_y(kPi / 2.0);
  a.inertia = to_x * a.inertia * to_x.transpose();
  a.com = Vec3::Zero();
  b.com = Vec3(0.0, 0.0, ra + 0.5 * w.pipe_b.length);

  MassProperties sum;
  sum.mass = a.mass + b.mass;
  sum.com = (a.mass * a.com + b.mass * b.com) / sum.mass;
  // Parallel axes: I_c = I_own + m (|d|^2 I - d d^T), d from the common centre to each part's.
  for (const MassProperties* part : {&a, &b}) {
    const Vec3 d = part->com - sum.com;
    sum.inertia += part->inertia + part->mass * (d.squaredNorm() * Mat3::Identity() - d * d.transpose());
  }
  return sum;
}

Vec3 end_face_centre(const Workpiece& w, Pipe pipe, int end) {
  if (end != 1 && end != -1) throw std::invalid_argument("pipe end must be +1 or -1");
  if (pipe == Pipe::kA) return Vec3(end * 0.5 * w.pipe_a.length, 0.0, 0.0);
  return end > 0 ? Vec3(0.0, 0.0, w.pipe_a.radius + w.pipe_b.length)
                 : Vec3(0.0, 0.0, w.pipe_a.radius);
}

Pose grasp_tcp_in_object(const Workpiece& w, Pipe pipe, int end, double roll) {
  if (end != 1 && end != -1) throw std::invalid_argument("pipe end must be +1 or -1");
  if (pipe == Pipe::kB && end < 0) {
    throw std::invalid_argument("pipe b's - end is the joint with pipe a: a gripper cannot close there");
  }
  Vec3 z;
  Vec3 x;
  if (pipe == Pipe::kA) {
    z = -static_cast<double>(end) * Vec3::UnitX();
    x = Vec3::UnitZ();
  } else {
    z = -Vec3::UnitZ();
    x = Vec3::UnitX();
  }
  Mat3 r;
  r.col(0) = x;
  r.col(1) = z.cross(x);
  r.col(2) = z;
  return make_pose(r * rot_z(roll), end_face_centre(w, pipe, end));
}

}  // namespace coweld
