#include "common/control/control_pipeline.hpp"

#include "common/math/opw_kinematics.hpp"
#include "common/control/object_pose_estimate.hpp"

#include <algorithm>
#include <cmath>

namespace coweld {

void set_default_correction_limits(CoordinationGains& g) noexcept {
  g.outer_limits.max_offset.head<3>().setConstant(kMaxObjectOffset);
  g.outer_limits.max_rate.head<3>().setConstant(kMaxObjectRate);
  g.inner_limits.max_offset.head<3>().setConstant(kMaxGraspOffset);
  g.inner_limits.max_rate.head<3>().setConstant(kMaxGraspRate);
}


const char* to_string(PipelineStatus s) noexcept {
  switch (s) {
    case PipelineStatus::kOk: return "ok";
    case PipelineStatus::kIkFailed: return "no IK solution for the corrected target";
    case PipelineStatus::kLimitClamped: return "joint target clamped to a limit";
    case PipelineStatus::kGripError: return "grip configuration error";
    case PipelineStatus::kNotConfigured: return "pipeline not configured";
  }
  return "?";
}

bool ControlPipeline::configure(const PipelineConfig& c) noexcept {
  configured_ = false;
  if (c.robot_count < 1 || c.robot_count > kMaxCellRobots || !(c.dt > 0.0)) return false;
  int transfer = 0;
  for (int i = 0; i < c.robot_count; ++i) {
    const PipelineRobot& r = c.robots[static_cast<std::size_t>(i)];
    if (r.model == nullptr) return false;
    if (r.transfer) {
      if (r.transfer_index != transfer) return false;
      ++transfer;
    }
  }
  if (transfer < 1 || transfer > kMaxTransferRobots) return false;
  if (check(c.gains.outer, c.gains.outer_limits) != ImpedanceStatus::kOk) return false;
  if (check(c.gains.inner, c.gains.inner_limits) != ImpedanceStatus::kOk) return false;
  const bool estimate = !c.grasp_stiffness.isZero(0.0);
  if (estimate && !grasp_stiffness_valid(c.grasp_stiffness)) return false;
  config_ = c;
  transfer_count_ = transfer;
  state_ = CoordinationState{};
  estimate_on_ = estimate;
  reference_robot_ = -1;
  for (int i = 0; i < c.robot_count; ++i) {
    const PipelineRobot& r = c.robots[static_cast<std::size_t>(i)];
    if (r.transfer && r.transfer_index == 0) reference_robot_ = i;
  }
  estimate_alpha_ = 1.0 - std::exp(-c.dt / kObjectEstimateFilterTime);
  estimate_delta_ = Pose::Identity();
  engage_progress_ = 0.0;
  configured_ = true;
  return true;
}

void ControlPipeline::reset(const std::array<Joints, kMaxCellRobots>& q) noexcept {
  state_ = CoordinationState{};
  last_cmd_ = q;
  was_closed_ = false;
  relax_progress_ = 0.0;
  estimate_delta_ = Pose::Identity();
  engage_progress_ = 0.0;
}

namespace {

Vec6 rotate_wrench(const Mat3& r, const Vec6& h) noexcept {
  Vec6 out;
  out.head<3>() = r * h.head<3>();
  out.tail<3>() = r * h.tail<3>();
  return out;
}

/// The fraction a (0..1) of the world-frame correction `d`: a * translation, a * rotation
/// angle about the same axis.
Pose scaled_delta(const Pose& d, double a) noexcept {
  Pose out = Pose::Identity();
  out.linear() = exp_so3(a * log_so3(d.linear()));
  out.translation() = a * d.translation();
  return out;
}

}  // namespace

void ControlPipeline::step(const PipelineSetpoint& sp, const PipelineMeasurement& m, PipelineOutput& out) noexcept {
  out.status = PipelineStatus::kOk;
  out.status_robot = -1;
  out.status_axis = -1;
  if (!configured_) {
    out.status = PipelineStatus::kNotConfigured;
    return;
  }
  const PipelineConfig& c = config_;
  const int n = c.robot_count;
  const Pose t_om = translation(c.com_in_object);
  const Pose t_wm_d = sp.t_wo * t_om;

  // Measured wrenches in the world at the contacts, and the grasp set (levers from the
  // centre of mass of the corrected object to each measured TCP).
  std::array<Pose, kMaxCellRobots> tcp_meas{};
  for (int i = 0; i < n; ++i) {
    const PipelineRobot& r = c.robots[static_cast<std::size_t>(i)];
    tcp_meas[static_cast<std::size_t>(i)] = r.base * tool_pose(*r.model, m.q[static_cast<std::size_t>(i)]);
  }

  if (sp.closed_chain) {
    const Pose t_wm_prev = apply_offset(t_wm_d, correction_offset(state_.outer));
    GraspSet g;
    g.count = transfer_count_;
    WrenchStack h_r(6 * transfer_count_);
    InternalStack h_i(6 * (transfer_count_ - 1));
    for (int i = 0; i < n; ++i) {
      const PipelineRobot& r = c.robots[static_cast<std::size_t>(i)];
      if (!r.transfer) continue;
      const Pose& tcp = tcp_meas[static_cast<std::size_t>(i)];
      g.r[static_cast<std::size_t>(r.transfer_index)] = tcp.translation() - t_wm_prev.translation();
      h_r.segment<6>(6 * r.transfer_index) = rotate_wrench(tcp.linear(), m.wrench_tcp[static_cast<std::size_t>(i)]);
    }
    for (int k = 0; k + 1 < transfer_count_; ++k) {
      h_i.segment<6>(6 * k) = sp.internal_scale * rotate_wrench(sp.t_wo.linear(), c.internal_object[static_cast<std::size_t>(k)]);
    }
    BodyMotion motion;
    motion.rotation = t_wm_d.linear();
    motion.linear_acc = sp.com_acceleration.head<3>();
    motion.angular_vel = sp.com_velocity.tail<3>();
    motion.angular_acc = sp.com_acceleration.tail<3>();
    const Vec6 h_m = required_wrench(c.object, motion, c.gravity);
    CoordinationState next;
    if (coordination_step(c.gains, g, h_m, h_i, h_r, c.dt, state_, next, out.terms) != GripStatus::kOk) {
      out.status = PipelineStatus::kGripError;
      return;
    }
    state_ = next;
  } else {
    state_ = CoordinationState{};
  }

  // After the chain opens, the corrections fade out over kReleaseBlendTime (smoothstep, so
  // the robots see no velocity step); the force loops restart from zero at the next grasp.
  double relax = 0.0;
  if (sp.closed_chain) {
    relax_progress_ = 0.0;
    was_closed_ = true;
  } else if (was_closed_) {
    if (relax_progress_ == 0.0) state_ = CoordinationState{};
    relax_progress_ = std::min(1.0, relax_progress_ + c.dt / kReleaseBlendTime);
    const double u = relax_progress_;
    relax = 1.0 - u * u * (3.0 - 2.0 * u);
    if (relax_progress_ >= 1.0) was_closed_ = false;
  }
  // Corrected targets.
  out.outer_offset = correction_offset(state_.outer);
  const Pose t_wm_r = apply_offset(t_wm_d, out.outer_offset);
  out.t_wo_corrected = t_wm_r * t_om.inverse();
  out.t_wo_weld = out.t_wo_corrected;
  if (estimate_on_ && sp.closed_chain) {
    // Where the object is, seen from the reference transfer robot's measured TCP and wrench;
    // only its deviation from T_mr is filtered (it starts at zero when the chain closes).
    const auto ri = static_cast<std::size_t>(reference_robot_);
    const Pose t_wo_est = object_pose_estimate(tcp_meas[ri], m.wrench_tcp[ri], c.grasp_stiffness,
                                               c.robots[ri].grip_in_object);
    low_pass_pose(t_wo_est * out.t_wo_corrected.inverse(), estimate_alpha_, estimate_delta_);
    // Bounded like the object correction: a bad wrench (a tare error, a loose sensor) must not
    // drive the torch away by more than the impedance loops could.
    const double shift = estimate_delta_.translation().norm();
    if (shift > kMaxObjectOffset) estimate_delta_.translation() *= kMaxObjectOffset / shift;
    engage_progress_ = std::min(1.0, engage_progress_ + c.dt / kReleaseBlendTime);
    const double u = engage_progress_;
    out.t_wo_weld = scaled_delta(estimate_delta_, u * u * (3.0 - 2.0 * u)) * out.t_wo_corrected;
  } else {
    estimate_delta_ = Pose::Identity();
    engage_progress_ = 0.0;
  }
  for (int i = 0; i < n; ++i) {
    const auto iu = static_cast<std::size_t>(i);
    const PipelineRobot& r = c.robots[iu];
    const RobotModel& model = *r.model;
    const Joints& plan = sp.q_plan[iu];
    Pose target_w;
    bool corrected = sp.closed_chain;
    const Pose tcp_plan = r.base * tool_pose(model, plan);
    if (r.transfer && sp.closed_chain) {
      const auto ti = static_cast<std::size_t>(r.transfer_index);
      out.inner_offset[ti] = correction_offset(state_.inner[ti]);
      target_w = apply_offset(out.t_wo_corrected * r.grip_in_object, out.inner_offset[ti]);
    } else if (!r.transfer && sp.closed_chain) {
      // Keep the planned torch pose relative to the planned object, on the corrected (or
      // estimated) object.
      target_w = out.t_wo_weld * (sp.t_wo.inverse() * tcp_plan);
    } else if (relax > 0.0) {
      // The chain has just opened: fade the last correction out instead of stepping back.
      target_w = scaled_delta(release_delta_[iu], relax) * tcp_plan;
      corrected = true;
    } else {
      corrected = false;
    }
    if (sp.closed_chain) release_delta_[iu] = target_w * tcp_plan.inverse();
    Joints q = plan;
    if (corrected) {
      Joints sol;
      if (ik_nearest_same_branch(model, r.base.inverse() * target_w, last_cmd_[iu], sol)) {
        q = sol;
      } else {
        q = last_cmd_[iu];
        out.status = PipelineStatus::kIkFailed;
        out.status_robot = i;
      }
    }
    // Limits: position range and speed (one period from the last command).
    for (int j = 0; j < kAxes; ++j) {
      const double step_max = model.limits.max_velocity[j] * c.dt;
      const double lo = std::max(model.limits.lower[j], last_cmd_[iu][j] - step_max);
      const double hi = std::min(model.limits.upper[j], last_cmd_[iu][j] + step_max);
      if (q[j] < lo || q[j] > hi) {
        q[j] = std::clamp(q[j], lo, hi);
        if (out.status == PipelineStatus::kOk) {
          out.status = PipelineStatus::kLimitClamped;
          out.status_robot = i;
          out.status_axis = j;
        }
      }
    }
    out.q_cmd[iu] = q;
    last_cmd_[iu] = q;
  }
}

}  // namespace coweld
