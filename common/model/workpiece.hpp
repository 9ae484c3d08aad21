#pragma once
// The workpiece of the paper: two thin-walled pipes, the upper one (Rb, radius r) standing on
// the lower one (Ra, radius R), welded along their saddle-shaped intersection. Plain data plus
// pure functions for its mass properties and the default grasp frames. Host-side (not RT).
//
// Object frame o (paper Section 3.2, Fig. 3): origin at the intersection of the two centre
// lines, x along Ra, z along Rb. Geometry assumed here (the paper gives only radii and lengths):
// - Ra is centred on the origin: x in [-la/2, la/2].
// - Rb rises from the top line of Ra: z in [R, R + lb]; its free end face is at z = R + lb.
// - The radii are outer radii (the seam C(theta) lies on the outer surfaces), the inner radius
//   is radius - wall.
// Simplification for the mass properties: both pipes are plain hollow cylinders. The saddle
// cut is ignored, i.e. the wall of Rb below z = R (down to the saddle curve, at most
// R - sqrt(R^2 - r^2) high, about 13 % of Rb's mass for the paper's pipes) is left out, and Ra
// has no hole under Rb. Frame m (centre of mass) has the axes of o.

#include "common/math/se3.hpp"

namespace coweld {

enum class Pipe { kA, kB };

struct PipeSpec {
  double radius = 0.0;  // outer radius, m
  double length = 0.0;  // m
};

struct Workpiece {
  PipeSpec pipe_a{0.051, 0.12};   // lower pipe Ra (paper values as defaults)
  PipeSpec pipe_b{0.0445, 0.08};  // upper pipe Rb
  double wall = 0.003;            // wall thickness of both pipes, m
  double density = 1000.0;        // kg/m^3
};

struct MassProperties {
  double mass = 0.0;               // kg
  Vec3 com = Vec3::Zero();         // centre of mass, in frame o
  Mat3 inertia = Mat3::Zero();     // about the centre of mass, axes of o, kg m^2
};

/// A hollow cylinder (outer radius ro, inner ri, length l) about its own centre, axis z.
MassProperties hollow_cylinder(double ro, double ri, double l, double density);

/// Mass, centre of mass and inertia of the two pipes (see the simplification above).
MassProperties mass_properties(const Workpiece& w);

/// Centre of a pipe's end face in frame o; end = +1 or -1 along the pipe's axis (x for Ra, z
/// for Rb). Rb's -1 end is the joint with Ra.
Vec3 end_face_centre(const Workpiece& w, Pipe pipe, int end);

/// Default grasp: the gripper TCP frame in o, at the end-face centre, z pointing into the pipe
/// along its axis, x = z_o for Ra (towards Rb) and x = x_o for Rb, then turned by `roll` (rad)
/// about the TCP z axis. Throws std::invalid_argument for Rb's joint end or end not +-1.
Pose grasp_tcp_in_object(const Workpiece& w, Pipe pipe, int end, double roll);

}  // namespace coweld
