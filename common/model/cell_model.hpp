#pragma once
// A welding cell as loaded from a cell file (data/cells/*.yaml, see cell_file.hpp): robots with
// their models, base poses, tools and grasps, the workpiece, the welding process, planner,
// controller and simulator settings. Plain data; everything is SI (m, rad, s, N, kg) whatever
// unit the file used. Defaults are the paper's values (ours where it has none) and apply to
// optional keys only.
//
// Frames: world w = base of the robot named in `world_frame` (the paper: robot1); b_i the
// base of robot i (base = T_w_bi); o the object frame (workpiece.hpp); m the object's centre
// of mass (axes of o). Poses are T_a_b, "b in a", as in se3.hpp.

#include "common/model/robot_model.hpp"
#include "common/math/se3.hpp"
#include "common/model/workpiece.hpp"

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace coweld {

enum class RobotRole { kTransfer, kWelding };

/// How a transfer robot holds the workpiece.
struct Grasp {
  Pipe pipe = Pipe::kA;
  int end = -1;        // +1 / -1: the end face on the + or - side of the pipe's axis
  double roll = 0.0;   // rad, about the TCP z axis (the pipe axis), see grasp_tcp_in_object()
  bool explicit_pose = false;  // tcp_in_object was given in the file instead of pipe/end/roll
  /// The gripper TCP in the object frame o, T_o_tcp (always filled: from the file when
  /// explicit, else grasp_tcp_in_object(workpiece, pipe, end, roll)). The paper's T_m^i (the
  /// centre of mass seen from the TCP) is tcp_in_object.inverse() * translation(com).
  Pose tcp_in_object = Pose::Identity();
};

/// A UDP force/torque sensor (optional; hardware cells).
struct FtSensorAddress {
  std::string address;
  int port = 0;
};

struct CellRobot {
  std::string name;               // "robot1", ...
  std::string model_name;         // as written in the cell file (name or path)
  std::filesystem::path model_file;  // the robot file it resolved to
  /// The loaded robot file, with model.tool replaced by the cell's tool (gripper or torch,
  /// flange -> TCP) when the cell gives one.
  RobotModel model;
  RobotRole role = RobotRole::kTransfer;
  Pose base = Pose::Identity();   // T_w_b
  Joints home = Joints::Zero();   // rad, within the model's joint limits
  std::optional<Grasp> grasp;     // transfer robots only (required for them)
  std::string can_bus;            // SocketCAN interface, e.g. "can0"; empty when not set
  std::optional<FtSensorAddress> ft_sensor;
};

enum class OrientationStrategy { kFixedTravel, kMinRotation };
enum class PositionMode { kOriginFixed, kSeamFixed };
enum class TimeLaw { kUniformTheta, kConstantTravelSpeed };

struct SeamSegment {
  double theta0 = 0.0;         // rad
  double theta1 = 2.0 * kPi;   // rad, theta0 < theta1 <= theta0 + 2 pi
};

struct ProcessSettings {
  double travel_speed = 0.005;        // m/s along the seam (file: travel_speed_mm_s)
  /// Torch tilt from the fillet bisector about the seam tangent (0: along the bisector).
  double work_angle = 0.0;            // rad
  /// Torch tilt from the bisector towards the travel direction (> 0: pushing).
  double travel_angle = deg2rad(10.0);  // rad
  /// Distance from the seam point back along the torch axis to the torch TCP (contact tip
  /// to work distance when the TCP is the contact tip), m.
  double standoff = 0.015;
  OrientationStrategy orientation = OrientationStrategy::kFixedTravel;
  PositionMode position_mode = PositionMode::kOriginFixed;
  TimeLaw time_law = TimeLaw::kConstantTravelSpeed;
  /// Smooth start and stop of the seam point's path speed (both time laws).
  double max_travel_acceleration = 0.02;  // m/s^2 (file: max_travel_acceleration_mm_s2)
  double max_travel_jerk = 0.2;           // m/s^3 (file: max_travel_jerk_mm_s3)
  std::vector<SeamSegment> segments{SeamSegment{}};
  /// World triad the seam frame {t, b x t, b} is mapped onto (host/plan/boat_posture.hpp):
  /// unit, horizontal, e_travel x e_side = z_w.
  Vec3 e_travel = Vec3::UnitY();
  Vec3 e_side = -Vec3::UnitX();
};

struct GaSettings {
  int population = 40;
  int generations = 60;
  double crossover = 0.8;     // probability per pair
  double mutation = 0.1;      // probability per gene
  std::uint64_t seed = 1;
};

struct SearchBox {
  Vec3 min{0.3, -1.0, 0.2};   // m, world frame, position p of frame o
  Vec3 max{0.8, -0.5, 0.7};
};

struct FmGrid {
  double alpha_min = deg2rad(-20.0);  // rad, torch rotation about y
  double alpha_max = deg2rad(20.0);
  int alpha_count = 5;
  double beta_min = deg2rad(-90.0);   // rad, torch rotation about z
  double beta_max = deg2rad(90.0);
  int beta_count = 7;
};

enum class Aggregate { kMean, kMin };

struct PlannerSettings {
  GaSettings ga;
  SearchBox box;
  double k_dm = 0.5;
  double k_fm = 0.3;
  double k_gje = 0.2;
  FmGrid fm;
  Aggregate datbdmm_aggregate = Aggregate::kMin;  // over the trajectory samples
  int evaluation_samples = 36;                   // seam samples per objective evaluation
  Joints gje_weights = (Joints() << 1.0, 1.0, 1.0, 0.3, 0.3, 0.3).finished();
  /// Poses closer than this to a singularity (|q5| for the wrist, the elbow's stretch angle)
  /// count as singular.
  double singularity_margin = deg2rad(5.0);  // rad
  double controller_period = 0.005;          // s, job sample period
};

enum class ControllerKind { kAdaptive, kConstant, kNone };

struct ControlSettings {
  Vec6 M = (Vec6() << 1, 1, 1, 0, 0, 0).finished();       // outer loop, kg / kg m^2
  Vec6 B = (Vec6() << 65, 65, 65, 0, 0, 0).finished();    // N s/m / N m s/rad
  Vec6 M_I = (Vec6() << 1, 1, 1, 0, 0, 0).finished();     // inner loop
  Vec6 B_I = (Vec6() << 90, 90, 90, 0, 0, 0).finished();
  double sigma = 0.01;     // adaptation gain of the inner loops, per sampling period lambda
  /// Outer loop: adaptation gain and stiffness (not in the paper, whose outer law is the
  /// inner one with sigma and K = 0). The object hangs free between the grasps, so the
  /// robots have no authority over the external force at low frequency: a damper-only outer
  /// loop integrates every force error (sensor noise, small model errors, the disturbance)
  /// into a drift of the object, and adaptation integrates it twice. Measured on the paper
  /// scenario: 30-36 mm of drift in 60 s, up to the correction limit. A spring K back to the
  /// plan and sigma_outer = 0 bound it (yield = force / K).
  double sigma_outer = 0.01;
  Vec6 K = Vec6::Zero();   // N/m, N m/rad
  double lambda = 0.005;   // s, the period sigma refers to
  Vec6 desired_internal_wrench = (Vec6() << 0, 0, 15, 0, 0, 0).finished();  // N, N m
  double internal_ramp_time = 1.0;   // s, grasp ramp of the internal wrench from 0
  /// Optional variation of the desired internal wrench while welding: amplitude * sin(2 pi f t).
  Vec6 internal_wave_amplitude = Vec6::Zero();
  double internal_wave_frequency = 0.2;  // Hz
  ControllerKind controller = ControllerKind::kAdaptive;
  /// Optional (file: grasp_stiffness): the grasp stiffness the controller is calibrated with,
  /// per TCP axis [kx ky kz] N/m, [krx kry krz] N m/rad, every entry > 0. With it the welding
  /// robots follow the object's pose estimated from the first transfer robot's measured pose and
  /// wrench (control_pipeline.hpp); all zero (absent): they follow the corrected pose T_mr.
  Vec6 grasp_stiffness = Vec6::Zero();
};

struct GraspCompliance {
  double stiffness = 5e3;             // N/m
  double rotational_stiffness = 50.0;  // N m/rad
  double damping = 50.0;              // N s/m
  double rotational_damping = 0.5;    // N m s/rad
};

struct FtSensorModel {
  double rate = 1000.0;                                          // Hz
  Vec6 noise = (Vec6() << 0.2, 0.2, 0.2, 0.01, 0.01, 0.01).finished();  // std dev, N / N m
  Vec6 bias = Vec6::Zero();                                      // N / N m
};

/// The error between a robot's real base and the one in the cell (controller does not know it).
struct BaseError {
  std::string robot;
  Pose error = Pose::Identity();  // real base = base * error
};

/// External force on the object, world frame: a step plus a slowly varying sine.
struct Disturbance {
  Vec3 step_force = Vec3::Zero();      // N
  double step_time = 0.0;              // s
  Vec3 wave_amplitude = Vec3::Zero();  // N
  double wave_frequency = 0.0;         // Hz
  double wave_start = 0.0;             // s
};

struct SimSettings {
  double time_step = 0.001;            // s, plant integration step
  GraspCompliance grasp;
  FtSensorModel ft;
  double encoder_resolution = deg2rad(360.0 / 1048576.0);  // rad per count at the joint
  double servo_bandwidth = 20.0;       // Hz, second-order joint position servo
  double servo_damping = 0.9;          // damping ratio
  std::vector<BaseError> base_errors;
  Disturbance disturbance;
  std::uint64_t seed = 1;
};

enum class ShapeKind { kBox, kCylinder };

/// A static obstacle (tables, pedestals, fences) for the collision map.
struct Obstacle {
  std::string name;
  ShapeKind shape = ShapeKind::kBox;
  Pose pose = Pose::Identity();  // T_w_shape; the shape is centred on its frame
  Vec3 size = Vec3::Zero();      // box: full extents, m
  double radius = 0.0;           // cylinder (axis z)
  double length = 0.0;
};

struct CellBounds {
  Vec3 min{-1.0, -2.5, -0.05};
  Vec3 max{2.0, 1.0, 2.0};
};

/// Collision-check settings (cell file key `collision`, optional; host/map/cell_check.hpp).
struct CollisionSettings {
  /// Map voxels inside the bounds that no primitive or scan observed count as occupied
  /// (host/map/cell_map.hpp); file: unknown: occupied | free.
  bool unknown_is_occupied = true;
  double margin = 0.0;              // m; links and tools closer than this to the map or another
                                    // robot (or to themselves) collide
  double workpiece_margin = 0.003;  // m; the same against the two pipes
  /// Tools as capsules from the mechanical flange to the TCP (rounded end at the TCP).
  double gripper_radius = 0.05;     // m, transfer robots
  double torch_radius = 0.0125;     // m, welding robots (a 25 mm nozzle)
};

struct CellModel {
  std::string format;        // "coweld-cell/1"
  std::string name;
  std::string description;
  std::string source_file;
  std::string world_frame = "robot1";  // the robot whose base is the world frame
  std::vector<CellRobot> robots;
  Workpiece workpiece;
  ProcessSettings process;
  PlannerSettings planner;
  ControlSettings control;
  SimSettings sim;
  CellBounds bounds;                   // the whole cell box (collision map extent)
  std::vector<Obstacle> obstacles;
  CollisionSettings collision;

  /// Indices into robots with the given role, in file order.
  std::vector<std::size_t> indices(RobotRole role) const {
    std::vector<std::size_t> out;
    for (std::size_t i = 0; i < robots.size(); ++i) {
      if (robots[i].role == role) out.push_back(i);
    }
    return out;
  }
  const CellRobot* find(const std::string& robot_name) const {
    for (const auto& r : robots) {
      if (r.name == robot_name) return &r;
    }
    return nullptr;
  }
};

}  // namespace coweld
