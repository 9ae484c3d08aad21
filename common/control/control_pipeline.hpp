#pragma once
// One control cycle of the cell (paper Fig. 6/7), shared by the simulator and the firmware:
//   measured joints and wrist wrenches + the job's setpoint at time t
//   -> measured wrenches in the world, split into external and internal parts (Eq. 22)
//   -> desired wrenches: Newton-Euler of the planned object motion (Eq. 13) distributed by
//      W_dag, internal wrench V h_i (Eq. 17)
//   -> outer impedance loop (object correction T_mr) and one inner loop per transfer robot
//      (grasp correction), Eq. 23-24
//   -> corrected Cartesian targets: transfer robots from T_mr through their grasps, each moved
//      by its inner correction; welding robots keep their planned pose relative to the object,
//      i.e. follow T_mr (paper Fig. 6), or, when the configuration gives the grasp stiffness,
//      follow the object's estimated pose (object_pose_estimate.hpp) instead: T_mr is where
//      the controller wants the object, not where it is (an unknown base error of a transfer
//      robot and the grasp deflection under load move the real one by ~1-2 mm)
//   -> IK nearest the previous command on the same branch -> joint targets within limits.
// Real-time: step() is noexcept, allocates nothing and takes bounded time; configure() runs
// once at start-up.

#include "common/control/grip_matrix.hpp"
#include "common/control/impedance.hpp"
#include "common/control/object_dynamics.hpp"
#include "common/model/robot_model.hpp"
#include "common/math/se3.hpp"

#include <array>
#include <cstdint>

namespace coweld {

inline constexpr int kMaxCellRobots = 8;

// Limits of the impedance corrections: a welding cell must never let the force loops wander
// off with the object (the paper gives no values: ours). Used by the firmware and `coweld sim`.
inline constexpr double kMaxObjectOffset = 0.02;  // m
inline constexpr double kMaxObjectRate = 0.05;    // m/s
inline constexpr double kMaxGraspOffset = 0.01;   // m
inline constexpr double kMaxGraspRate = 0.05;     // m/s
/// After the release, the corrections fade out over this time (no step back to the plan).
inline constexpr double kReleaseBlendTime = 0.5;  // s
/// Time constant of the low-pass on the object-pose estimate's deviation from T_mr. The
/// estimate's noise is small (0.2 N of F/T noise on a 5 kN/m grasp is 0.04 mm; the torque
/// noise, 0.01 N m on 50 N m/rad, ~0.02 mm at the seam), so this only smooths it. Only the
/// deviation is filtered, not the planned motion, so its lag costs ~time constant x the
/// deviation's rate: the disturbance varies at 0.1 Hz, 20 ms lag of a 1 mm deviation at that
/// rate is ~0.01 mm. When the chain closes the deviation is blended in over kReleaseBlendTime
/// (smoothstep, as the release), so the welder's target leaves T_mr without a step.
inline constexpr double kObjectEstimateFilterTime = 0.02;  // s

/// Sets the translational correction limits above (rotations stay unlimited).
void set_default_correction_limits(CoordinationGains& g) noexcept;

struct PipelineRobot {
  const RobotModel* model = nullptr;  // opw, limits, tool (lives as long as the pipeline)
  Pose base = Pose::Identity();       // T_w_b as the controller knows it (calibrated)
  bool transfer = false;
  Pose grip_in_object = Pose::Identity();  // T_o_tcp, transfer robots
  int transfer_index = -1;                 // index among the transfer robots
};

struct PipelineConfig {
  int robot_count = 0;
  std::array<PipelineRobot, kMaxCellRobots> robots{};
  RigidBodyInertia object;
  Vec3 com_in_object = Vec3::Zero();  // centre of mass in frame o
  Vec3 gravity = gravity_z_up();
  CoordinationGains gains;
  /// Internal wrenches h_i (pair k = transfer robots k, k+1), object axes, at full scale.
  std::array<Vec6, kMaxTransferRobots - 1> internal_object{};
  double dt = 0.005;
  /// Grasp stiffness of the reference transfer robot (transfer index 0, whose base defines the
  /// world and is therefore trusted), per TCP axis [N/m x3, N m/rad x3]: a calibration value.
  /// All zero: no estimate, the welding robots follow T_mr. Otherwise every entry > 0.
  Vec6 grasp_stiffness = Vec6::Zero();
};

/// The job's setpoint at this cycle.
struct PipelineSetpoint {
  Pose t_wo = Pose::Identity();          // desired object pose T_md (frame o)
  Vec6 com_velocity = Vec6::Zero();      // [c_dot; omega], world
  Vec6 com_acceleration = Vec6::Zero();  // [c_ddot; omega_dot], world
  std::array<Joints, kMaxCellRobots> q_plan{};
  /// Force control on (closed chain): from the grasp until the release.
  bool closed_chain = false;
  /// Scale of the desired internal wrench: the grasp ramp 0 -> 1, the release ramp 1 -> 0,
  /// and any planned variation while welding.
  double internal_scale = 0.0;
};

struct PipelineMeasurement {
  std::array<Joints, kMaxCellRobots> q{};
  /// Wrist wrench of each transfer robot in its TCP frame, [f; n], the wrench the robot
  /// applies to the object (index = robot index).
  std::array<Vec6, kMaxCellRobots> wrench_tcp{};
};

enum class PipelineStatus : std::uint8_t {
  kOk,
  kIkFailed,         // a corrected target has no IK solution on the branch: command held
  kLimitClamped,     // a joint target was clamped to its position or speed limit
  kGripError,        // grasp set or stack sizes wrong (configuration error)
  kNotConfigured,
};
const char* to_string(PipelineStatus s) noexcept;

struct PipelineOutput {
  std::array<Joints, kMaxCellRobots> q_cmd{};
  PipelineStatus status = PipelineStatus::kOk;
  int status_robot = -1;  // which robot the status concerns
  int status_axis = -1;
  CoordinationTerms terms;               // desired and measured splits, loop errors
  Pose t_wo_corrected = Pose::Identity();  // T_mr as frame o
  /// The welding robots' object frame: T_mr, or T_mr moved by the filtered deviation of the
  /// object-pose estimate while the chain is closed (PipelineConfig::grasp_stiffness).
  Pose t_wo_weld = Pose::Identity();
  Vec6 outer_offset = Vec6::Zero();        // applied to the centre of mass, world
  std::array<Vec6, kMaxTransferRobots> inner_offset{};  // applied to the TCPs, world
};

class ControlPipeline {
 public:
  /// Start-up: validates and stores the configuration. Returns false (and stays
  /// unconfigured) on a bad configuration.
  bool configure(const PipelineConfig& config) noexcept;

  /// Start of a job or after a stop: the impedance states are cleared and the commands start
  /// from q (normally the measured joints).
  void reset(const std::array<Joints, kMaxCellRobots>& q) noexcept;

  /// One cycle.
  void step(const PipelineSetpoint& sp, const PipelineMeasurement& m, PipelineOutput& out) noexcept;

  const CoordinationState& state() const noexcept { return state_; }
  const PipelineConfig& config() const noexcept { return config_; }

 private:
  PipelineConfig config_;
  bool configured_ = false;
  int transfer_count_ = 0;
  CoordinationState state_;
  std::array<Joints, kMaxCellRobots> last_cmd_{};
  // The correction of each robot's target at the last closed-chain cycle (world frame, left
  // of the planned TCP), faded out after the chain opens.
  std::array<Pose, kMaxCellRobots> release_delta_{};
  bool was_closed_ = false;
  double relax_progress_ = 0.0;
  // Object-pose estimate: on when the configuration gives the grasp stiffness; the filtered
  // deviation T_w_o_est * T_mr^-1 (world, left), identity whenever the chain opens.
  bool estimate_on_ = false;
  int reference_robot_ = -1;
  double estimate_alpha_ = 1.0;
  Pose estimate_delta_ = Pose::Identity();
  double engage_progress_ = 0.0;  // 0 -> 1 over kReleaseBlendTime after the chain closes
};

}  // namespace coweld
