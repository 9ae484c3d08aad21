#pragma once
// `coweld sim`: runs a job closed-loop on the simulated cell, faster than real time, with the
// same control pipeline the firmware runs (common/control/control_pipeline.hpp), and measures what
// the paper's Figs. 11, 12, 16, 17, 19 and 20 show.
//
// Ground truth for the metrics comes from the plant, never from the controller's own view:
// - internal-force error of transfer robot i: |f of (h_Ir_i - h_Id_i)|, h_Ir the internal part
//   (Eq. 22) of the TRUE grasp wrenches split with the TRUE levers, h_Id = V h_i the desired,
//   h_i on the axes of the PLANNED object frame (what the job commands; the controller cannot
//   know how far the real object is turned by the grasp compliance);
// - external-force error: |f of (sum_i h_Er_i - sum_i h_Ed_i)| (true wrenches, planned h_m);
// - object deviation: |true centre of mass - planned centre of mass|;
// - torch-to-seam error: distance from the torch tip (true TCP + standoff along the torch
//   axis) to the seam point C(theta) on the TRUE object; torch angle error: angle between the
//   true torch axis and the planned one carried by the true object.
// Force and deviation figures are taken over the welding samples after the first second of
// welding; the torch figures over every welding sample.

#include "common/model/cell_model.hpp"
#include "common/job/job.hpp"
#include "common/math/se3.hpp"
#include "common/control/control_pipeline.hpp"

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace coweld::sim {

enum class Controller { kNone, kConstant, kAdaptive };
Controller parse_controller(const std::string& name);
const char* to_string(Controller c) noexcept;

struct SimOptions {
  std::optional<Controller> controller;  ///< overrides the job's mode
  std::optional<std::uint64_t> seed;     ///< overrides the cell's sim seed
  double substep = 1e-4;                 ///< plant integration step (s)
  bool keep_series = false;              ///< keep the per-sample series (for --report)
};

/// One row of the time series (every controller cycle).
struct SimSample {
  double t = 0.0;
  double theta = 0.0;  // NaN outside welding
  bool welding = false;
  bool closed_chain = false;
  std::vector<Vec3> internal_true;     // per transfer robot: true internal force (world)
  std::vector<Vec3> internal_desired;  // per transfer robot: desired internal force (world)
  std::vector<Vec3> internal_error;    // per transfer robot
  Vec3 external_error = Vec3::Zero();
  Vec3 com_planned = Vec3::Zero();
  Vec3 com_true = Vec3::Zero();
  Vec3 com_corrected = Vec3::Zero();   // the controller's T_mr
  std::vector<Vec3> tcp_deviation;     // per transfer robot: true TCP - planned TCP (world)
  Vec3 torch_error = Vec3::Zero();     // torch tip - true seam point (world)
  double torch_angle_error = 0.0;      // rad
  Vec3 disturbance = Vec3::Zero();
  // What the controller measured this cycle, per robot (as on the link's telemetry): joints
  // (encoders) and the tared TCP-frame wrench.
  std::vector<Joints> q_measured;
  std::vector<Vec6> wrench_measured;
};

struct SimMetrics {
  Controller controller = Controller::kAdaptive;
  std::vector<std::string> transfer_names;
  std::vector<double> internal_rms;  // N, per transfer robot
  std::vector<double> internal_max;  // N
  /// The same during the grasp ramp of the internal force (0 -> full over the job's ramp time,
  /// from the grasp): a desired force changing at a rate r, where damping-only constant
  /// impedance lags by about B_I r / k and the adaptive term integrates that away (impedance.hpp).
  std::vector<double> internal_ramp_rms;  // N, per transfer robot
  std::vector<double> internal_ramp_max;  // N
  double external_rms = 0.0;         // N
  double external_max = 0.0;
  double object_deviation_max = 0.0;  // m
  double object_deviation_rms = 0.0;
  double torch_seam_error_max = 0.0;  // m
  double torch_seam_error_rms = 0.0;
  double torch_angle_error_max = 0.0;  // rad
  double simulated_time = 0.0;        // s
  double wall_time = 0.0;             // s
  double realtime_factor = 0.0;
  long cycles = 0;
  long ik_failures = 0;
  long limit_clamps = 0;
};

struct SimResult {
  SimMetrics metrics;
  std::vector<SimSample> series;
};

/// The control pipeline's configuration for a job on a cell (robots matched by name, the
/// controller's nominal bases, the job's gains in the given mode, correction limits).
PipelineConfig pipeline_config(const CellModel& cell, const Job& job, Controller controller);

/// The planned part of a setpoint from a job sample: object pose and centre-of-mass motion,
/// every robot's planned joints. closed_chain and internal_scale are the caller's.
void set_planned_motion(const JobSample& s, PipelineSetpoint& sp) noexcept;

/// Runs `job` on the simulated `cell` (robots matched by name; the job's plan, the cell's sim
/// settings). Throws std::runtime_error when the job and the cell do not match.
SimResult run_sim(const CellModel& cell, const Job& job, const SimOptions& options);

/// CSV time series and gnuplot PNG plots into dir (created). Returns the files written.
std::vector<std::filesystem::path> write_sim_report(const SimResult& result, const std::filesystem::path& dir);

}  // namespace coweld::sim
