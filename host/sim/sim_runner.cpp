#include "host/sim/sim_runner.hpp"

#include "board/sim/cell_plant.hpp"
#include "board/sim/sim_cell_board.hpp"
#include "common/control/grip_matrix.hpp"
#include "common/control/internal_force_profile.hpp"
#include "common/math/opw_kinematics.hpp"
#include "common/control/control_pipeline.hpp"
#include "host/plan/seam.hpp"
#include "host/report/rms_max.hpp"

#include <algorithm>

#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace coweld::sim {

Controller parse_controller(const std::string& name) {
  if (name == "none") return Controller::kNone;
  if (name == "constant") return Controller::kConstant;
  if (name == "adaptive") return Controller::kAdaptive;
  throw std::invalid_argument("unknown controller '" + name + "' (expected none, constant or adaptive)");
}

const char* to_string(Controller c) noexcept {
  switch (c) {
    case Controller::kNone: return "none";
    case Controller::kConstant: return "constant";
    case Controller::kAdaptive: return "adaptive";
  }
  return "?";
}

namespace {

constexpr double kTareTime = 0.2;          // s of unloaded readings averaged before the grasp

Controller from_job(JobControllerMode m) {
  switch (m) {
    case JobControllerMode::kNone: return Controller::kNone;
    case JobControllerMode::kConstant: return Controller::kConstant;
    case JobControllerMode::kAdaptive: return Controller::kAdaptive;
  }
  return Controller::kAdaptive;
}

ImpedanceMode to_mode(Controller c) {
  switch (c) {
    case Controller::kNone: return ImpedanceMode::kNone;
    case Controller::kConstant: return ImpedanceMode::kConstant;
    case Controller::kAdaptive: return ImpedanceMode::kAdaptive;
  }
  return ImpedanceMode::kAdaptive;
}

double event_time(const Job& job, JobEventKind kind, bool last) {
  double t = std::numeric_limits<double>::quiet_NaN();
  for (const auto& e : job.events) {
    if (e.kind != kind) continue;
    const double te = job.samples[e.sample].t;
    if (std::isnan(t) || (last ? te > t : te < t)) t = te;
  }
  return t;
}

Vec6 rotate(const Mat3& r, const Vec6& h) {
  Vec6 o;
  o << r * h.head<3>(), r * h.tail<3>();
  return o;
}

using Accumulator = report::RmsMax;

}  // namespace

PipelineConfig pipeline_config(const CellModel& cell, const Job& job, Controller controller) {
  const std::size_t nr = job.robots.size();
  if (nr > static_cast<std::size_t>(kMaxCellRobots)) throw std::runtime_error("job has too many robots for the controller");
  PipelineConfig cfg;
  cfg.robot_count = static_cast<int>(nr);
  std::vector<std::size_t> transfer;
  for (std::size_t r = 0; r < nr; ++r) {
    const CellRobot* cr = cell.find(job.robots[r].name);
    if (cr == nullptr) throw std::runtime_error("job robot '" + job.robots[r].name + "' is not in cell '" + cell.name + "'");
    PipelineRobot& pr = cfg.robots[r];
    pr.model = &cr->model;
    pr.base = to_pose(job.robots[r].base);
    pr.transfer = job.robots[r].role == JobRole::kTransfer;
    if (pr.transfer) {
      if (!cr->grasp) throw std::runtime_error("transfer robot " + cr->name + " has no grasp in the cell");
      pr.transfer_index = static_cast<int>(transfer.size());
      pr.grip_in_object = cr->grasp->tcp_in_object;
      transfer.push_back(r);
    }
  }
  cfg.object.mass = job.object.mass;
  cfg.object.inertia_body = job.object.inertia;
  cfg.com_in_object = job.object.com;
  const ImpedanceGains outer{job.control.m, job.control.b, job.control.sigma_outer, job.control.lambda, job.control.k};
  const ImpedanceGains inner{job.control.m_i, job.control.b_i, job.control.sigma, job.control.lambda};
  cfg.gains.outer = gains_for_mode(outer, to_mode(controller));
  cfg.gains.inner = gains_for_mode(inner, to_mode(controller));
  set_default_correction_limits(cfg.gains);
  for (std::size_t k = 0; k + 1 < transfer.size(); ++k) cfg.internal_object[k] = job.robots[transfer[k]].desired_internal;
  cfg.dt = job.header.period;
  // From the job, as the firmware (the cell's sim.grasp is the plant's truth, not the
  // controller's calibration).
  cfg.grasp_stiffness = job.control.grasp_stiffness;
  return cfg;
}

void set_planned_motion(const JobSample& s, PipelineSetpoint& sp) noexcept {
  sp.t_wo = to_pose(s.object.pose);
  sp.com_velocity = s.object.velocity;
  sp.com_acceleration = s.object.acceleration;
  for (std::size_t r = 0; r < s.robots.size() && r < sp.q_plan.size(); ++r) sp.q_plan[r] = s.robots[r].q;
}

namespace {

// The stages of run_sim: the setup (robots, plant, phases), then per cycle the events, the
// controller's cycle, the ground truth and its metrics.

/// Setup: the job's own checks, then the cell's robot for each job robot (by name).
std::vector<const CellRobot*> match_robots(const CellModel& cell, const Job& job) {
  if (job.samples.empty()) throw std::runtime_error("job has no samples");
  const std::size_t nr = job.robots.size();
  if (nr > static_cast<std::size_t>(kMaxCellRobots)) throw std::runtime_error("job has too many robots for the controller");
  std::vector<const CellRobot*> cr(nr);
  for (std::size_t r = 0; r < nr; ++r) {
    cr[r] = cell.find(job.robots[r].name);
    if (cr[r] == nullptr) {
      throw std::runtime_error("job robot '" + job.robots[r].name + "' is not in cell '" + cell.name + "'");
    }
  }
  return cr;
}

/// Setup, the plant's robots: real bases with the cell's hidden calibration errors (and in
/// `transfer` the indices of the transfer robots).
std::vector<PlantRobotSetup> plant_robots(const CellModel& cell, const Job& job, const std::vector<const CellRobot*>& cr,
                                          std::vector<std::size_t>& transfer) {
  const std::size_t nr = job.robots.size();
  std::vector<PlantRobotSetup> setups;
  for (std::size_t r = 0; r < nr; ++r) {
    PlantRobotSetup s;
    s.model = cr[r]->model;
    s.real_base = cr[r]->base;
    for (const auto& be : cell.sim.base_errors) {
      if (be.robot == cr[r]->name) s.real_base = s.real_base * be.error;
    }
    s.q0 = job.samples.front().robots[r].q;
    s.has_ft_sensor = job.robots[r].role == JobRole::kTransfer;
    if (s.has_ft_sensor) {
      if (!cr[r]->grasp) throw std::runtime_error("transfer robot " + cr[r]->name + " has no grasp in the cell");
      s.grip_in_object = cr[r]->grasp->tcp_in_object;
      transfer.push_back(r);
    }
    setups.push_back(std::move(s));
  }
  return setups;
}

/// Setup, the phases from the events: grasp, release and weld times, the internal force's
/// ramp and wave.
InternalForceProfile force_profile(const Job& job) {
  InternalForceProfile profile;
  profile.grasp = event_time(job, JobEventKind::kGrasp, true);
  profile.release = event_time(job, JobEventKind::kRelease, false);
  profile.weld_start = event_time(job, JobEventKind::kArcOn, false);
  profile.weld_end = event_time(job, JobEventKind::kArcOff, true);
  profile.ramp_time = job.control.internal_ramp_time;
  profile.wave_fraction = job.control.internal_wave_fraction;
  profile.wave_frequency = job.control.internal_wave_frequency;
  if (std::isnan(profile.grasp) || std::isnan(profile.release) || std::isnan(profile.weld_start)) {
    throw std::runtime_error("job has no grasp, arc_on or release event");
  }
  return profile;
}

/// What run_sim sets up for the cycles: the inputs, the transfer and welding robots, the
/// phases, the controller's configuration, the seam, the plant, the controller, the metrics.
struct SimRun {
  const CellModel& cell;
  const Job& job;
  const SimOptions& opt;
  std::size_t nr;
  std::size_t nt;  // transfer robots
  double dt;
  const std::vector<std::size_t>& transfer;
  const std::vector<std::size_t>& welders;
  const InternalForceProfile& profile;
  const PipelineConfig& cfg;
  const Seam& seam;
  CellPlant& plant;
  ControlPipeline& pipeline;
  SimMetrics& m;
};

/// The cycles of a run: what they carry from one to the next (the controller's I/O, the F/T
/// tare, the next event, the metrics' accumulators), and the stages of one cycle.
struct SimLoop : SimRun {
  explicit SimLoop(const SimRun& run)
      : SimRun(run),
        last_ft(nr, Vec6::Zero()),
        tare(nr, Vec6::Zero()),
        tare_sum(nr, Vec6::Zero()),
        tare_n(nr, 0),
        acc_int(nt),
        acc_ramp(nt) {}

  /// Cycle, first: the events at sample k.
  void apply_events(std::size_t k) {
    // Events at this sample take effect before the cycle.
    while (next_event < job.events.size() && job.events[next_event].sample == k) {
      const JobEvent& e = job.events[next_event++];
      if (e.kind == JobEventKind::kGrasp && e.robot < nr) plant.attach(e.robot);
      if (e.kind == JobEventKind::kRelease && e.robot < nr) {
        plant.set_fixture(true);
        plant.release(e.robot);
      }
    }
  }

  /// Cycle, then: the controller's cycle on sample s (the measurements tared) and the plant's
  /// step.
  void control_cycle(const JobSample& s) {
    bool all_attached = nt > 0;
    for (const auto r : transfer) all_attached = all_attached && plant.attached(static_cast<int>(r));
    if (all_attached && plant.fixture() && s.t >= profile.grasp) plant.set_fixture(false);

    set_planned_motion(s, sp);
    sp.closed_chain = all_attached && s.t >= profile.grasp && s.t < profile.release;
    sp.internal_scale = internal_force_scale(profile, s.t);
    for (std::size_t r = 0; r < nr; ++r) {
      meas.q[r] = plant.encoder(static_cast<int>(r));
      Vec6 ft;
      if (plant.read_ft(static_cast<int>(r), ft) > 0) last_ft[r] = ft;
      // Tare: the mean unloaded reading over the last kTareTime before the grasp is the
      // sensor's offset (the firmware sends the EtherDAQ bias request at the same point).
      if (s.t < profile.grasp && s.t >= profile.grasp - kTareTime) {
        tare_sum[r] += last_ft[r];
        ++tare_n[r];
        tare[r] = tare_sum[r] / static_cast<double>(tare_n[r]);
      }
      meas.wrench_tcp[r] = last_ft[r] - tare[r];
    }
    pipeline.step(sp, meas, out);
    if (out.status == PipelineStatus::kIkFailed) ++m.ik_failures;
    if (out.status == PipelineStatus::kLimitClamped) ++m.limit_clamps;
    for (std::size_t r = 0; r < nr; ++r) plant.command(static_cast<int>(r), out.q_cmd[r]);
    plant.advance(dt);
    ++m.cycles;
  }

  /// Cycle, then: the row of the ground truth after the cycle on sample k (the torch error
  /// goes into its accumulators here).
  SimSample ground_truth(std::size_t k, const JobSample& s) {
    // Ground truth at the end of the cycle against the setpoint of the next sample time.
    const std::size_t kn = std::min(k + 1, job.samples.size() - 1);
    const JobSample& sn = job.samples[kn];
    const Pose t_wo_plan = to_pose(sn.object.pose);
    const Pose t_wo_true = plant.object_pose();
    SimSample row;
    row.t = plant.time();
    row.theta = sn.theta;
    row.welding = std::isfinite(sn.theta);
    row.closed_chain = sp.closed_chain;
    row.com_planned = t_wo_plan * job.object.com;
    row.com_true = plant.object_com_world();
    row.com_corrected = out.t_wo_corrected * job.object.com;
    row.disturbance = plant.disturbance_now();
    if (opt.keep_series) {
      row.q_measured.assign(meas.q.begin(), meas.q.begin() + static_cast<std::ptrdiff_t>(nr));
      row.wrench_measured.assign(meas.wrench_tcp.begin(), meas.wrench_tcp.begin() + static_cast<std::ptrdiff_t>(nr));
    }
    if (sp.closed_chain && nt > 0) {
      GraspSet g;
      g.count = static_cast<int>(nt);
      WrenchStack h(6 * static_cast<int>(nt));
      for (std::size_t a = 0; a < nt; ++a) {
        g.r[a] = plant.grip_pose_world(static_cast<int>(transfer[a])).translation() - row.com_true;
        h.segment<6>(6 * static_cast<int>(a)) = plant.grasp_wrench_world(static_cast<int>(transfer[a]));
      }
      WrenchSplit measured, desired;
      split_measured(g, h, measured);
      InternalStack hi(6 * (static_cast<int>(nt) - 1));
      const double scale = internal_force_scale(profile, row.t);
      for (std::size_t a = 0; a + 1 < nt; ++a) {
        hi.segment<6>(6 * static_cast<int>(a)) = scale * rotate(to_pose(s.object.pose).linear(), cfg.internal_object[a]);
      }
      distribute(g, Vec6::Zero(), hi, desired);  // only V h_i is used from it
      Vec3 ext = sum_blocks(measured.external).head<3>() - sum_blocks(out.terms.desired.external).head<3>();
      row.external_error = ext;
      for (std::size_t a = 0; a < nt; ++a) {
        const Vec3 fi = block(measured.internal, static_cast<int>(a)).head<3>();
        const Vec3 fd = block(desired.internal, static_cast<int>(a)).head<3>();
        row.internal_true.push_back(fi);
        row.internal_desired.push_back(fd);
        row.internal_error.push_back(fi - fd);
      }
    }
    for (const auto r : transfer) {
      const Pose planned = to_pose(job.robots[r].base) * to_pose(sn.robots[r].tool);
      row.tcp_deviation.push_back(plant.tcp_pose_world(static_cast<int>(r)).translation() - planned.translation());
    }
    if (row.welding && !welders.empty()) {
      const std::size_t w = welders.front();
      const Pose tcp = plant.tcp_pose_world(static_cast<int>(w));
      const Vec3 tip = tcp.translation() + cell.process.standoff * tcp.linear().col(2);
      row.torch_error = tip - t_wo_true * seam.point(sn.theta);
      const Pose planned = to_pose(job.robots[w].base) * to_pose(sn.robots[w].tool);
      const Vec3 axis_in_obj = t_wo_plan.linear().transpose() * planned.linear().col(2);
      const Vec3 want = t_wo_true.linear() * axis_in_obj;
      row.torch_angle_error = std::acos(std::clamp(want.dot(tcp.linear().col(2)), -1.0, 1.0));
      acc_torch.add(row.torch_error.norm());
      acc_angle.add(row.torch_angle_error);
    }
    return row;
  }

  /// Cycle, last: the row's force and deviation errors into the accumulators of the grasp
  /// ramp and of the weld after its first second.
  void accumulate(const SimSample& row) {
    if (row.closed_chain && row.t < profile.grasp + profile.ramp_time && !row.internal_error.empty()) {
      for (std::size_t a = 0; a < nt; ++a) acc_ramp[a].add(row.internal_error[a].norm());
    }
    if (row.welding && row.t >= profile.weld_start + 1.0 && !row.internal_error.empty()) {
      for (std::size_t a = 0; a < nt; ++a) acc_int[a].add(row.internal_error[a].norm());
      acc_ext.add(row.external_error.norm());
      acc_dev.add((row.com_true - row.com_planned).norm());
    }
  }

  /// After the last cycle: the force, deviation and torch metrics from the accumulators.
  void finish() {
    for (std::size_t a = 0; a < nt; ++a) {
      m.internal_rms.push_back(acc_int[a].rms());
      m.internal_max.push_back(acc_int[a].max);
      m.internal_ramp_rms.push_back(acc_ramp[a].rms());
      m.internal_ramp_max.push_back(acc_ramp[a].max);
    }
    m.external_rms = acc_ext.rms();
    m.external_max = acc_ext.max;
    m.object_deviation_max = acc_dev.max;
    m.object_deviation_rms = acc_dev.rms();
    m.torch_seam_error_max = acc_torch.max;
    m.torch_seam_error_rms = acc_torch.rms();
    m.torch_angle_error_max = acc_angle.max;
  }

  PipelineSetpoint sp;
  PipelineMeasurement meas;
  PipelineOutput out;
  std::vector<Vec6> last_ft, tare, tare_sum;
  std::vector<long> tare_n;
  std::size_t next_event = 0;
  std::vector<Accumulator> acc_int, acc_ramp;
  Accumulator acc_ext, acc_dev, acc_torch, acc_angle;
};

}  // namespace

SimResult run_sim(const CellModel& cell, const Job& job, const SimOptions& opt) {
  const std::vector<const CellRobot*> cr = match_robots(cell, job);
  const std::size_t nr = job.robots.size();
  const double dt = job.header.period;
  const Controller controller = opt.controller.value_or(from_job(job.control.mode));

  // The plant: real bases carry the hidden calibration errors.
  std::vector<std::size_t> transfer;
  const std::vector<PlantRobotSetup> setups = plant_robots(cell, job, cr, transfer);
  const std::size_t nt = transfer.size();
  PlantConfig pc = plant_config_from_cell(cell, dt, opt.substep);
  pc.encoder_resolution = cell.sim.encoder_resolution;  // no drives here: the plant quantises
  pc.object_mass = job.object.mass;
  pc.object_com = job.object.com;
  pc.object_inertia = job.object.inertia;
  pc.object_pose0 = to_pose(job.samples.front().object.pose);
  pc.seed = opt.seed.value_or(cell.sim.seed);
  CellPlant plant(pc, setups);

  // The controller: nominal bases, the job's gains.
  const PipelineConfig cfg = pipeline_config(cell, job, controller);
  ControlPipeline pipeline;
  if (!pipeline.configure(cfg)) throw std::runtime_error("control pipeline rejected the job's configuration");
  std::array<Joints, kMaxCellRobots> q0{};
  for (std::size_t r = 0; r < nr; ++r) q0[r] = job.samples.front().robots[r].q;
  pipeline.reset(q0);

  // Phases from the events.
  const InternalForceProfile profile = force_profile(job);
  const Seam seam(cell.workpiece.pipe_a.radius, cell.workpiece.pipe_b.radius);

  // Metrics.
  SimResult res;
  SimMetrics& m = res.metrics;
  m.controller = controller;
  for (const auto r : transfer) m.transfer_names.push_back(job.robots[r].name);
  std::vector<std::size_t> welders;
  for (std::size_t r = 0; r < nr; ++r)
    if (job.robots[r].role == JobRole::kWelding) welders.push_back(r);

  SimLoop loop(SimRun{cell, job, opt, nr, nt, dt, transfer, welders, profile, cfg, seam, plant, pipeline, m});
  const auto wall0 = std::chrono::steady_clock::now();
  for (std::size_t k = 0; k < job.samples.size(); ++k) {
    const JobSample& s = job.samples[k];
    loop.apply_events(k);
    loop.control_cycle(s);
    SimSample row = loop.ground_truth(k, s);
    loop.accumulate(row);
    if (opt.keep_series) res.series.push_back(std::move(row));
  }
  const auto wall1 = std::chrono::steady_clock::now();
  loop.finish();
  m.simulated_time = plant.time();
  m.wall_time = std::chrono::duration<double>(wall1 - wall0).count();
  m.realtime_factor = m.wall_time > 0.0 ? m.simulated_time / m.wall_time : 0.0;
  return res;
}

}  // namespace coweld::sim
