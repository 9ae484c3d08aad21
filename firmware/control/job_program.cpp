#include "firmware/control/job_program.hpp"

#include <algorithm>
#include <cstdio>
#include <limits>

namespace coweld::fw {

ImpedanceMode mode_of(JobControllerMode m) noexcept {
  switch (m) {
    case JobControllerMode::kNone: return ImpedanceMode::kNone;
    case JobControllerMode::kConstant: return ImpedanceMode::kConstant;
    case JobControllerMode::kAdaptive: return ImpedanceMode::kAdaptive;
  }
  return ImpedanceMode::kAdaptive;
}

std::uint64_t phase_end(const JobProgram& p, State phase) noexcept {
  switch (phase) {
    case State::kApproach: return p.grasp_sample;
    case State::kGrasp: return p.arc_on_sample;
    case State::kWeld: return p.arc_off_sample;
    case State::kRelease: return p.release_sample;
    default: return p.last_sample;
  }
}

namespace {

bool fail(char* why, std::size_t n, const char* text) noexcept {
  if (why != nullptr && n > 0) std::snprintf(why, n, "%s", text);
  return false;
}

}  // namespace

bool make_job_program(const JobView& job, std::span<const RobotModel* const> models, ImpedanceMode mode,
                      JobProgram& out, char* why, std::size_t n) noexcept {
  if (!job.valid()) return fail(why, n, "job: not a validated job");
  const std::uint32_t nr = job.robot_count();
  if (nr == 0 || nr > static_cast<std::uint32_t>(kMaxCellRobots)) return fail(why, n, "job: robot count outside 1..8");
  if (models.size() != nr) {
    if (why != nullptr && n > 0) {
      std::snprintf(why, n, "job: %u robots, the controller has %zu", unsigned(nr), models.size());
    }
    return false;
  }
  if (job.sample_count() < 2) return fail(why, n, "job: fewer than two samples");

  JobProgram p;
  p.robot_count = nr;
  p.period = job.header().period;
  p.last_sample = job.sample_count() - 1;
  PipelineConfig& cfg = p.pipeline;
  cfg.robot_count = static_cast<int>(nr);
  const JobObject obj = job.object();
  int transfer = 0;
  std::array<std::uint32_t, kMaxCellRobots> transfer_robot{};
  for (std::uint32_t r = 0; r < nr; ++r) {
    const JobRobotView jr = job.robot(r);
    if (models[r] == nullptr) return fail(why, n, "job: a robot has no controller model");
    PipelineRobot& pr = cfg.robots[r];
    pr.model = models[r];
    pr.base = to_pose(jr.base);
    pr.transfer = jr.role == JobRole::kTransfer;
    if (pr.transfer) {
      if (transfer >= kMaxTransferRobots) return fail(why, n, "job: more transfer robots than the controller supports");
      // T_i_m (tool -> centre of mass) gives T_o_tcp = T_o_m * T_m_i; m has the axes of o.
      Pose t_om = Pose::Identity();
      t_om.translation() = obj.com;
      pr.grip_in_object = t_om * to_pose(jr.grasp).inverse();
      pr.transfer_index = transfer;
      transfer_robot[static_cast<std::size_t>(transfer)] = r;
      p.transfer_mask |= 1u << r;
      ++transfer;
    }
  }
  if (transfer < 2) return fail(why, n, "job: a closed chain needs at least two transfer robots");
  cfg.object.mass = obj.mass;
  cfg.object.inertia_body = obj.inertia;
  cfg.com_in_object = obj.com;
  const JobControl c = job.control();
  const ImpedanceGains outer{c.m, c.b, c.sigma_outer, c.lambda, c.k};
  const ImpedanceGains inner{c.m_i, c.b_i, c.sigma, c.lambda};
  cfg.gains.outer = gains_for_mode(outer, mode);
  cfg.gains.inner = gains_for_mode(inner, mode);
  set_default_correction_limits(cfg.gains);
  for (int k = 0; k + 1 < transfer; ++k) {
    cfg.internal_object[static_cast<std::size_t>(k)] = job.robot(transfer_robot[static_cast<std::size_t>(k)]).desired_internal;
  }
  cfg.dt = p.period;
  cfg.grasp_stiffness = c.grasp_stiffness;  // zero in version 1 jobs: no object-pose estimate
  ControlPipeline probe;  // configure() is the pipeline's own validation
  if (!probe.configure(cfg)) return fail(why, n, "job: the control pipeline rejects its gains or grasps");

  constexpr std::uint64_t kNone = std::numeric_limits<std::uint64_t>::max();
  std::uint64_t grasp = kNone, arc_on = kNone, arc_off = kNone, release = kNone;
  std::uint64_t last_grasp = 0, first_release = kNone;
  for (std::uint32_t e = 0; e < job.event_count(); ++e) {
    const JobEvent ev = job.event(e);
    switch (ev.kind) {
      case JobEventKind::kGrasp:
        grasp = std::min<std::uint64_t>(grasp, ev.sample);
        last_grasp = std::max<std::uint64_t>(last_grasp, ev.sample);
        break;
      case JobEventKind::kArcOn: arc_on = std::min<std::uint64_t>(arc_on, ev.sample); break;
      case JobEventKind::kArcOff: arc_off = arc_off == kNone ? ev.sample : std::max<std::uint64_t>(arc_off, ev.sample); break;
      case JobEventKind::kRelease:
        release = release == kNone ? ev.sample : std::max<std::uint64_t>(release, ev.sample);
        first_release = std::min<std::uint64_t>(first_release, ev.sample);
        break;
      default: break;
    }
  }
  if (grasp == kNone || arc_on == kNone || arc_off == kNone || release == kNone) {
    return fail(why, n, "job: events: grasp, arc_on, arc_off and release are all required");
  }
  if (!(grasp <= arc_on && arc_on <= arc_off && arc_off <= release && release <= p.last_sample)) {
    return fail(why, n, "job: events out of order (need grasp <= arc_on <= arc_off <= release)");
  }
  p.grasp_sample = grasp;
  p.arc_on_sample = arc_on;
  p.arc_off_sample = arc_off;
  p.release_sample = release;
  // As `coweld sim`: the internal force ramps up once every gripper holds (the last grasp)
  // and down before the first one opens.
  p.profile.grasp = job.time(last_grasp) - job.time(0);
  p.profile.weld_start = job.time(arc_on) - job.time(0);
  p.profile.weld_end = job.time(arc_off) - job.time(0);
  p.profile.release = job.time(first_release) - job.time(0);
  p.profile.ramp_time = c.internal_ramp_time;
  p.profile.wave_fraction = c.internal_wave_fraction;
  p.profile.wave_frequency = c.internal_wave_frequency;
  out = p;
  if (why != nullptr && n > 0) why[0] = '\0';
  return true;
}

}  // namespace coweld::fw
