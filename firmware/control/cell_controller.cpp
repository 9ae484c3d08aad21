#include "firmware/control/cell_controller.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace coweld::fw {

namespace {

constexpr int kMaxCommandsPerCycle = 8;
constexpr double kWrenchRateSpan = 0.02;  // s the supervisor's wrench rate is taken over

template <class V>
void put(Values6& out, const V& v) noexcept {
  for (int i = 0; i < 6; ++i) out[static_cast<std::size_t>(i)] = v[i];
}

/// Refuses job limits wider than the controller's own model's (admission, not RT): writes the
/// first such axis into why and returns true, or false when none is wider.
bool wider_limit(const JointLimits& job, const JointLimits& own, char* why, std::size_t n,
                 const char* robot) noexcept {
  constexpr double kTol = 1e-9;  // the job file stores the same doubles; only real widening counts
  for (int a = 0; a < kAxes; ++a) {
    const char* what = nullptr;
    double got = 0.0, allowed = 0.0;
    if (!(job.lower[a] >= own.lower[a] - kTol)) {
      what = "lower limit", got = job.lower[a], allowed = own.lower[a];
    } else if (!(job.upper[a] <= own.upper[a] + kTol)) {
      what = "upper limit", got = job.upper[a], allowed = own.upper[a];
    } else if (!(job.max_velocity[a] <= own.max_velocity[a] * (1 + kTol))) {
      what = "speed limit", got = job.max_velocity[a], allowed = own.max_velocity[a];
    } else if (!(job.max_acceleration[a] <= own.max_acceleration[a] * (1 + kTol))) {
      what = "acceleration limit", got = job.max_acceleration[a], allowed = own.max_acceleration[a];
    }
    if (what != nullptr) {
      if (why != nullptr && n > 0) {
        std::snprintf(why, n,
                      "job robot %s axis %d: %s %.6g is wider than the controller's robot model (%.6g): a job "
                      "may narrow the limits, never widen them",
                      robot, a + 1, what, got, allowed);
      }
      return true;
    }
  }
  return false;
}

bool all_operational(const std::vector<std::unique_ptr<CanopenMaster>>& masters) noexcept {
  for (const auto& m : masters) {
    if (m->phase() != CanopenPhase::kOperational) return false;
  }
  return true;
}

/// A master's latched fault as the supervisor's vocabulary: a silent drive or bus is an E-stop
/// class drive timeout, a bring-up that did not finish an enable timeout, everything else a
/// drive fault. measured = the master's code, limit = its detail (kind, node, object:
/// canopen_fault.hpp pack_detail), which format_fault() prints.
FaultCause cause_of(const CanopenMaster& m, int robot, std::uint64_t cycle) noexcept {
  const CanopenFault& f = m.fault();
  std::int16_t axis = kNoIndex;
  for (std::size_t a = 0; a < m.axis_count(); ++a) {
    if (m.axis(a).node == f.node) axis = static_cast<std::int16_t>(a);
  }
  FaultKind k = FaultKind::kDriveFault;
  switch (f.kind) {
    case CanopenFaultKind::kHeartbeatTimeout:
    case CanopenFaultKind::kPdoTimeout:
    case CanopenFaultKind::kBusOff:
    case CanopenFaultKind::kBusError:
    case CanopenFaultKind::kUnexpectedBoot: k = FaultKind::kDriveTimeout; break;
    case CanopenFaultKind::kStartTimeout:
    case CanopenFaultKind::kTransitionTimeout:
    case CanopenFaultKind::kNoBootup: k = FaultKind::kEnableTimeout; break;
    default: break;
  }
  return make_fault(k, cycle, static_cast<std::int16_t>(robot), axis, kNoIndex, static_cast<double>(f.code),
                    pack_detail(f));
}

}  // namespace

CellController::CellController(const ControllerConfig& config, board::BoardIo& io, JobStore& store)
    : config_(config), io_(io), store_(store) {
  // Eigen's fixed-size types are not zeroed by `{}`: without this, the wrench read before the
  // first sample or the tare before the first grasp is whatever the heap held (a contact-force
  // trip at the first enable, seen once the force limits fit the job).
  for (auto& q : q_meas_) q.setZero();
  for (auto& q : q_cmd_) q.setZero();
  for (auto& cycle : sent_) {
    for (auto& q : cycle) q.setZero();
  }
  for (auto& w : wrench_raw_) w.setZero();
  for (auto& w : tare_sum_) w.setZero();
  for (auto& w : tare_) w.setZero();
}

bool CellController::configure(char* why, std::size_t n) {
  auto fail = [&](const std::string& text) {
    if (why != nullptr && n > 0) std::snprintf(why, n, "controller: %s", text.c_str());
    return false;
  };
  const ControllerConfig& config = config_;
  nr_ = static_cast<int>(config.robots.size());
  if (nr_ < 1 || nr_ > kMaxCellRobots || nr_ > kMaxRobots) return fail("1..8 robots");
  if (!(config.period > 0.0)) return fail("period must be > 0");
  masters_.clear();
  fts_.clear();
  for (int r = 0; r < nr_; ++r) {
    const ControllerRobot& rc = config.robots[static_cast<std::size_t>(r)];
    if (rc.model == nullptr || rc.bus == nullptr) return fail("robot " + rc.name + " has no model or bus");
    auto m = std::make_unique<CanopenMaster>();
    const CanopenStatus st = m->configure(rc.can, *rc.bus);
    if (st != CanopenStatus::kOk) return fail("robot " + rc.name + ": CANopen configuration: " + to_string(st));
    masters_.push_back(std::move(m));
    std::unique_ptr<FtSensorDriver> ft;
    if (rc.has_ft) {
      if (rc.ft_link == nullptr) return fail("robot " + rc.name + ": F/T sensor has no datagram link");
      ft = std::make_unique<FtSensorDriver>();
      FtDriverOptions opt;
      opt.timeout = config.period * 1.5;  // the first cycle without a sample is Held, the second Stale
      // A converter that hung while the stream goes on: 0.1 s of records with six identical
      // counts are refused, so the sensor goes stale and the F/T timeout stops the cell.
      opt.frozen_time = 0.1;
      const FtResult res = ft->open(*rc.ft_link, rc.ft.address.c_str(), rc.ft.port, rc.ft.counts_per_force,
                                    rc.ft.counts_per_torque, rc.ft.rate, opt);
      if (res != FtResult::kOk) {
        return fail("robot " + rc.name + ": F/T sensor " + rc.ft.address + ":" + std::to_string(rc.ft.port) + ": " +
                    to_string(res));
      }
    }
    fts_.push_back(std::move(ft));
  }
  rate_step_ = rate_step_for(config.stop_time, config.period);
  stop_rate_step_ = rate_step_;
  // Safety limits before any job: the models' own.
  SafetyLimits lim;
  lim.robot_count = nr_;
  lim.ft_count = nr_;
  lim.position_margin = config.position_margin;
  lim.ft_timeout_cycles = config.ft_timeout_cycles;
  lim.drive_timeout_cycles = config.drive_timeout_cycles;
  lim.overrun_limit = config.overrun_limit;
  // The wrench rate over 20 ms (4 cycles at 5 ms): the sensor's noise averages out, a blocked
  // object's rise does not.
  lim.wrench_rate_cycles = static_cast<int>(
      std::clamp(std::ceil(kWrenchRateSpan / config.period - 1e-9), 1.0, static_cast<double>(kWrenchRateMaxCycles)));
  for (int r = 0; r < nr_; ++r) {
    set_robot_limits(lim, r, config.robots[static_cast<std::size_t>(r)].model->limits, config.speed_factor,
                     config.following);
    lim.ft_robot[static_cast<std::size_t>(r)] = static_cast<std::int16_t>(r);
  }
  supervisor_.set_limits(lim);
  configured_ = true;
  return true;
}

CellController::~CellController() = default;

bool CellController::start(std::int64_t now_ns, char* why, std::size_t n) {
  if (!configured_) {
    if (why != nullptr && n > 0) std::snprintf(why, n, "controller: start before a successful configure()");
    return false;
  }
  origin_ns_ = now_ns;
  for (auto& m : masters_) m->start(0.0);
  for (std::size_t r = 0; r < fts_.size(); ++r) {
    if (fts_[r] && fts_[r]->start() != FtResult::kOk) {
      if (why != nullptr && n > 0) {
        std::snprintf(why, n, "controller: robot %s: the F/T sensor did not take the start request",
                      config_.robots[r].name.c_str());
      }
      return false;
    }
  }
  return true;
}

bool CellController::admit(std::uint8_t slot, const JobView& view, char* why, std::size_t n) {
  auto fail = [&](const std::string& text) {
    if (why != nullptr && n > 0) std::snprintf(why, n, "%s", text.c_str());
    return false;
  };
  if (slot > 1 || slot != store_.staging_slot()) return fail("job store: no free staging buffer (a load is pending)");
  if (!view.valid()) return fail("job: not validated");
  if (view.robot_count() != static_cast<std::uint32_t>(nr_)) {
    return fail("job has " + std::to_string(view.robot_count()) + " robots, the controller " + std::to_string(nr_));
  }
  const double dp = view.header().period - config_.period;
  if (!(std::abs(dp) <= 1e-9)) {
    // 177 characters and two %g of at most 11 each (0.000123457): at most 199, so the whole
    // text fits the link server's 200-byte reason buffer (firmware/link/link_server.cpp) and,
    // with its "controller: " prefix, the upload ack's 256-byte reason.
    if (why != nullptr && n > 0) {
      std::snprintf(why, n,
                    "job period %g s (from the cell's planner.controller_period) differs from the controller's "
                    "period %g s: re-plan with coweld plan CELL --controller CONFIG, or make the two files agree",
                    view.header().period, config_.period);
    }
    return false;
  }
  for (int r = 0; r < nr_; ++r) {
    const JobRobotView jr = view.robot(static_cast<std::uint32_t>(r));
    const ControllerRobot& cr = config_.robots[static_cast<std::size_t>(r)];
    if (jr.name != cr.name) {
      return fail("job robot " + std::to_string(r + 1) + " is '" + std::string(jr.name) + "', the controller's is '" +
                  cr.name + "'");
    }
    if (jr.model != cr.model->name) {
      return fail("job robot " + cr.name + " is a " + std::string(jr.model) + ", the controller's is a " + cr.model->name);
    }
    if (wider_limit(jr.limits, cr.model->limits, why, n, cr.name.c_str())) return false;
    RobotModel& m = job_models_[slot][static_cast<std::size_t>(r)];
    m = *cr.model;
    m.tool = to_pose(jr.tool);
    job_model_ptrs_[slot][static_cast<std::size_t>(r)] = &m;
  }
  // The program is built here, once; the RT thread takes it with the slot (the store's
  // pending flag publishes both).
  char reason[160] = {};
  if (!make_job_program(view, std::span<const RobotModel* const>(job_model_ptrs_[slot].data(), static_cast<std::size_t>(nr_)),
                        mode_of(view.control().mode), slot_programs_[slot], reason, sizeof reason)) {
    return fail(reason);
  }
  if (!store_.stage(slot, view)) return fail("job store: the view does not point into the staging buffer");
  if (why != nullptr && n > 0) why[0] = '\0';
  return true;
}

bool CellController::post(const Command& c) noexcept {
  if (commands_.try_push(c)) return true;
  ++commands_refused_;
  return false;
}

// ---------------------------------------------------------------------------------------
// the cycle

void CellController::operator()(const CycleInfo& info) noexcept {
  now_ = static_cast<double>(info.wake_ns - origin_ns_) * 1e-9;
  io_.cycle();
  read_inputs(now_);
  handle_commands();
  internal_events(now_);
  control();
  safety(info);
  write_outputs();
  publish(info);
  ++cycles_;
  published_state_.store(machine_.state(), std::memory_order_release);
  published_cycles_.store(cycles_, std::memory_order_release);
}

void CellController::read_inputs(double now) noexcept {
  // Every bus's SYNC before anything is read or computed: each drive's sample instant is then
  // the wake-up's, not the wake-up plus the other buses' processing.
  for (auto& m : masters_) m->send_sync(now);
  for (int r = 0; r < nr_; ++r) {
    CanopenMaster& m = *masters_[static_cast<std::size_t>(r)];
    m.begin_cycle(now);
    std::array<double, kCanopenMaxAxes> q{};
    m.actual_positions(q);
    for (int a = 0; a < kAxes; ++a) {
      q_meas_[static_cast<std::size_t>(r)][a] = q[static_cast<std::size_t>(a)];
      auto& age = drive_age_[static_cast<std::size_t>(r)][static_cast<std::size_t>(a)];
      age = next_age(age, m.axis(static_cast<std::size_t>(a)).fresh);
    }
    FtSensorDriver* ft = fts_[static_cast<std::size_t>(r)].get();
    if (ft != nullptr) {
      const FtReading& rd = ft->poll(now);
      const bool fresh = rd.status == FtStatus::kFresh;
      if (fresh) wrench_raw_[static_cast<std::size_t>(r)] = rd.wrench;
      ft_age_[static_cast<std::size_t>(r)] = next_age(ft_age_[static_cast<std::size_t>(r)], fresh);
    }
  }
}

GuardInputs CellController::guards() const noexcept {
  GuardInputs g;
  g.job_valid = load_slot_ != kNoSlot && store_.staged(load_slot_) != nullptr;
  bool ready = all_operational(masters_);
  bool faulted = false;
  for (const auto& m : masters_) faulted = faulted || m->faulted();
  g.drives_ready = ready && !faulted;
  g.at_job_start = at_job_start();
  g.fault_active = condition_active_;
  g.cause_cleared = !condition_active_ && !io_.estop_input() && io_.collision_inputs() == 0;
  return g;
}

bool CellController::at_job_start() const noexcept {
  if (job_ == nullptr) return false;
  for (int r = 0; r < nr_; ++r) {
    const Joints q0 = job_->robot_sample(0, static_cast<std::uint32_t>(r)).q;
    if (!((q0 - q_meas_[static_cast<std::size_t>(r)]).cwiseAbs().maxCoeff() <= config_.start_tolerance)) return false;
  }
  return true;
}

Transition CellController::fire(const Event& e) noexcept {
  const Transition t = machine_.step(e, guards());
  if (t.accepted()) apply(t);
  return t;
}

void CellController::handle_commands() noexcept {
  Command c;
  for (int i = 0; i < kMaxCommandsPerCycle && commands_.try_pop(c); ++i) {
    Event e = Event::of(EventId::kStop);
    switch (c.kind) {
      case CommandKind::kLoad: e = Event::of(EventId::kLoad); break;
      case CommandKind::kStart: e = Event::of(EventId::kStart); break;
      case CommandKind::kPause: e = Event::of(EventId::kPause); break;
      case CommandKind::kResume: e = Event::of(EventId::kResume); break;
      case CommandKind::kStop: e = Event::of(EventId::kStop); break;
      case CommandKind::kReset: e = Event::of(EventId::kReset); break;
      case CommandKind::kEstop: e = Event::estop_of(make_fault(FaultKind::kEstopCommand, cycles_)); break;
    }
    if (c.kind == CommandKind::kStart && !config_.motion_allowed) {
      // A controller that may not move: the start never reaches the state machine.
      status_value_.last_command_id = c.id;
      status_value_.last_command = c.kind;
      status_value_.last_result = CommandResult::kRejected;
      ++motion_refusals_;
      continue;
    }
    // A staged slot passed admit() on the comms thread: that is the job_valid verdict.
    load_slot_ = c.kind == CommandKind::kLoad ? c.job_slot : kNoSlot;
    const Transition t = fire(e);
    if (c.kind == CommandKind::kLoad && !t.accepted()) store_.refuse(c.job_slot);
    load_slot_ = kNoSlot;
    status_value_.last_command_id = c.id;
    status_value_.last_command = c.kind;
    status_value_.last_result = t.accepted() ? CommandResult::kAccepted
                                : t.status == StepStatus::kRejectedBusy ? CommandResult::kBusy
                                                                        : CommandResult::kRejected;
  }
}

void CellController::internal_events(double now) noexcept {
  // Bus faults first: they decide what else can happen this cycle.
  if (!master_fault_posted_) {
    for (int r = 0; r < nr_; ++r) {
      const CanopenMaster& m = *masters_[static_cast<std::size_t>(r)];
      if (m.faulted()) {
        master_fault_posted_ = true;
        fire(Event::for_cause(cause_of(m, r, cycles_)));
        break;
      }
    }
  }
  switch (machine_.state()) {
    case State::kBoot:
      if (all_operational(masters_)) fire(Event::of(EventId::kBootDone));
      break;
    case State::kEnabling: {
      bool enabled = true;
      for (const auto& m : masters_) enabled = enabled && m->all_enabled();
      if (enabled) {
        fire(Event::of(EventId::kDrivesEnabled));
      } else if (now - enabling_since_ > config_.enable_timeout) {
        Event e{EventId::kEnableTimeout, make_fault(FaultKind::kEnableTimeout, cycles_, kNoIndex, kNoIndex, kNoIndex,
                                                   now - enabling_since_, config_.enable_timeout)};
        fire(e);
      }
      break;
    }
    case State::kReady:
      if (now - ready_since_ >= config_.ready_dwell) fire(Event::of(EventId::kPhaseDone));
      break;
    case State::kApproach:
    case State::kGrasp:
    case State::kWeld:
    case State::kRelease:
    case State::kRetreat:
      if (path_.s >= static_cast<double>(phase_end(program_, machine_.state()))) fire(Event::of(EventId::kPhaseDone));
      break;
    case State::kStopping:
    case State::kFault:
      if (motion_ && stop_requested_ && path_.rate <= 0.0) fire(Event::of(EventId::kStopped));
      break;
    default:
      break;
  }
}

void CellController::stop_along_path() noexcept {
  path_.target_rate = 0.0;
  stop_requested_ = true;
  io_.set_arc(false);
  arc_ = false;
}

double CellController::force_stop_rate_step() const noexcept {
  double step = rate_step_for(config_.force_stop_time, config_.period);
  if (job_ != nullptr) {
    // Each joint decelerates at |qd planned| * step / period: keep it within the joint's limit.
    const auto k = static_cast<std::uint64_t>(path_.s);
    for (int r = 0; r < nr_; ++r) {
      const Joints qd = job_->robot_sample(k, static_cast<std::uint32_t>(r)).qd;
      const JointLimits& lim = config_.robots[static_cast<std::size_t>(r)].model->limits;
      for (int a = 0; a < kAxes; ++a) {
        const double v = std::abs(qd[a]);
        if (v > 0.0) step = std::min(step, lim.max_acceleration[a] * config_.period / v);
      }
    }
  }
  return std::max(step, rate_step_);  // never slower than the ordinary stop
}

void CellController::halt_motion() noexcept {
  drives_on_ = false;
  motion_ = false;
  stop_requested_ = false;
  path_.rate = path_.target_rate = 0.0;
  io_.set_arc(false);
  arc_ = false;
}

void CellController::apply(const Transition& t) noexcept {
  switch (t.action) {
    case Action::kNone:
    case Action::kLatchFault:
    case Action::kRecordFault:
    case Action::kBeginGrasp:
    case Action::kBeginWeld:
    case Action::kBeginRelease:
    case Action::kBeginRetreat:
      break;
    case Action::kActivateJob:
      if (store_.activate(load_slot_)) {
        job_ = store_.active();
        program_ = slot_programs_[load_slot_];
        pipeline_.configure(program_.pipeline);
        SafetyLimits lim = supervisor_.limits();
        const JobControl c = job_->control();
        // The job may narrow the controller's limits, never widen them (admit() refused a job
        // that tried; this keeps the supervisor right even so).
        for (int r = 0; r < nr_; ++r) {
          const JointLimits own = config_.robots[static_cast<std::size_t>(r)].model->limits;
          set_robot_limits(lim, r, narrower_limits(own, job_->robot(static_cast<std::uint32_t>(r)).limits),
                           config_.speed_factor, config_.following);
        }
        lim.internal_force_robots = program_.transfer_mask;
        lim.contact = c.limits.contact;
        lim.external_error = c.limits.external_error;
        lim.wrench_rate = c.limits.wrench_rate;
        for (int r = 0; r < nr_; ++r) lim.robots[static_cast<std::size_t>(r)].internal_error = c.limits.internal_error;
        supervisor_.set_limits(lim);
      }
      break;
    case Action::kPowerUpDrives:
      if (!config_.motion_allowed) {  // never: handle_commands() refuses the start (defence in depth)
        ++motion_refusals_;
        break;
      }
      for (auto& m : masters_) m->enable();
      drives_on_ = true;
      enabling_since_ = now_;
      break;
    case Action::kHoldPosition:
      path_ = PathState{};
      pipeline_.reset(q_meas_);
      supervisor_.reset_history();
      ready_since_ = now_;
      break;
    case Action::kBeginApproach:
      if (job_ != nullptr) {
        const Pose t_wo = to_pose(job_->object_state(0).pose);
        if (!io_.workpiece_at_start(t_wo)) {
          fire(Event::fault_of(make_fault(FaultKind::kSoftware, cycles_)));
          break;
        }
      }
      path_.target_rate = 1.0;
      motion_ = true;
      stop_requested_ = false;
      next_event_ = 0;
      grippers_ = 0;
      fixture_released_ = false;
      tare_n_ = 0;
      for (int r = 0; r < nr_; ++r) {
        tare_sum_[static_cast<std::size_t>(r)].setZero();
        tare_[static_cast<std::size_t>(r)].setZero();
      }
      break;
    case Action::kFinishJob:
      for (auto& m : masters_) m->disable();
      drives_on_ = false;
      motion_ = false;
      io_.set_arc(false);
      arc_ = false;
      break;
    case Action::kPauseHold:
      path_.target_rate = 0.0;
      io_.set_arc(false);
      arc_ = false;
      break;
    case Action::kResumePhase:
      path_.target_rate = 1.0;
      if (machine_.state() == State::kWeld) {
        io_.set_arc(true);
        arc_ = true;
      }
      break;
    case Action::kControlledStop:
    case Action::kFaultStop:
      if (motion_) {
        // A force fault stops faster: the part may be caught, and each cycle along the path
        // squeezes it harder.
        const bool force = t.action == Action::kFaultStop && is_force_fault(machine_.latched_cause().kind);
        stop_rate_step_ = force ? force_stop_rate_step() : rate_step_;
        stop_along_path();
      } else {
        for (auto& m : masters_) m->disable();
        drives_on_ = false;
      }
      break;
    case Action::kDisableDrives:
    case Action::kFaultDisable:
      for (auto& m : masters_) m->disable();
      halt_motion();
      break;
    case Action::kEmergencyStop:
      for (auto& m : masters_) m->quick_stop();
      halt_motion();
      break;
    case Action::kClearFault:
      for (auto& m : masters_) {
        m->fault_reset();
        m->disable();
      }
      supervisor_.reset_history();
      master_fault_posted_ = false;
      break;
  }
}

void CellController::job_events() noexcept {
  if (job_ == nullptr) return;
  const double tt = path_.s * program_.period;
  while (next_event_ < job_->event_count()) {
    const JobEvent ev = job_->event(next_event_);
    if (static_cast<double>(ev.sample) > path_.s) break;
    ++next_event_;
    const int r = ev.robot == kJobNoRobot ? -1 : static_cast<int>(ev.robot);
    switch (ev.kind) {
      case JobEventKind::kGrasp:
        if (r >= 0 && r < nr_) {
          io_.set_gripper(r, true);
          grippers_ |= 1u << r;
        }
        break;
      case JobEventKind::kRelease:
        io_.set_fixture_clamp(true);
        if (r >= 0 && r < nr_) {
          io_.set_gripper(r, false);
          grippers_ &= ~(1u << r);
        }
        break;
      case JobEventKind::kArcOn:
        if (path_.target_rate > 0.0) {
          io_.set_arc(true);
          arc_ = true;
        }
        break;
      case JobEventKind::kArcOff:
        io_.set_arc(false);
        arc_ = false;
        break;
      default:
        break;
    }
  }
  const bool all_closed = (grippers_ & program_.transfer_mask) == program_.transfer_mask;
  if (all_closed && !fixture_released_ && tt >= program_.profile.grasp) {
    io_.set_fixture_clamp(false);
    fixture_released_ = true;
  }
  closed_chain_ = all_closed && tt >= program_.profile.grasp && tt < program_.profile.release;
}

void CellController::control() noexcept {
  const State s = machine_.state();
  if (motion_ && job_ != nullptr) {
    advance_path(path_, static_cast<double>(program_.last_sample), stop_requested_ ? stop_rate_step_ : rate_step_);
    interpolate_setpoint(*job_, path_.s, path_.rate, sp_);
    job_events();
    const double tt = path_.s * program_.period;
    sp_.closed_chain = closed_chain_;
    sp_.internal_scale = internal_force_scale(program_.profile, tt);
    // Tare: the mean unloaded reading over the last tare_time before the grasp is each
    // sensor's offset (as `coweld sim` does).
    const bool taring = tt < program_.profile.grasp && tt >= program_.profile.grasp - config_.tare_time;
    if (taring) {
      ++tare_n_;
      supervisor_.reset_wrench_history();  // the tare moving is not the wrench changing
    }
    for (int r = 0; r < nr_; ++r) {
      const auto i = static_cast<std::size_t>(r);
      if (taring) {
        tare_sum_[i] += wrench_raw_[i];
        tare_[i] = tare_sum_[i] / static_cast<double>(tare_n_);
      }
      meas_.q[i] = q_meas_[i];
      meas_.wrench_tcp[i] = wrench_raw_[i] - tare_[i];
    }
    pipeline_.step(sp_, meas_, out_);
    if (out_.status == PipelineStatus::kIkFailed) ++ik_failures_;
    if (out_.status == PipelineStatus::kLimitClamped) ++limit_clamps_;
    for (int r = 0; r < nr_; ++r) q_cmd_[static_cast<std::size_t>(r)] = out_.q_cmd[static_cast<std::size_t>(r)];
  } else if (s == State::kReady && job_ != nullptr) {
    for (int r = 0; r < nr_; ++r) {
      q_cmd_[static_cast<std::size_t>(r)] = job_->robot_sample(0, static_cast<std::uint32_t>(r)).q;
    }
  } else {
    q_cmd_ = q_meas_;
  }
}

void CellController::safety(const CycleInfo& info) noexcept {
  SafetyInputs in;
  in.cycle = cycles_;
  in.dt = config_.period;
  bool operational = all_operational(masters_);
  for (const auto& m : masters_) {
    for (std::size_t a = 0; a < m->axis_count(); ++a) operational = operational && m->axis(a).tpdo_seen;
  }
  // The joint checks start with the first real positions: the history before them is not a
  // motion (a speed from "no reading yet" to the first reading would trip).
  if (operational && !joints_armed_) supervisor_.reset_history();
  joints_armed_ = operational;
  bool enabled = drives_on_;
  for (const auto& m : masters_) enabled = enabled && m->all_enabled();
  std::uint32_t checks = 0;
  if (operational) checks |= kCheckJointPosition | kCheckJointSpeed | kCheckDriveTimeout;
  if (enabled) checks |= kCheckFollowing | kCheckFtTimeout | kCheckContactForce;
  const double tt = path_.s * program_.period;
  // The force-law errors and the wrench rate while the chain is closed and the grasp's ramp is
  // over (until the release): the gripper's closing and opening are steps, not rates.
  if (closed_chain_ && motion_ && tt >= program_.profile.grasp + program_.profile.ramp_time) {
    checks |= kCheckInternalForce | kCheckExternalForce | kCheckWrenchRate;
  }
  in.checks = checks;
  for (int r = 0; r < nr_; ++r) {
    const auto i = static_cast<std::size_t>(r);
    in.q_measured[i] = q_meas_[i];
    // A CSP drive applies the target of cycle k at SYNC k+1 and samples the position at each
    // SYNC; the sample of SYNC k+2 (the first the target moved) is read in cycle k+3: the
    // measurement answers the target of three cycles ago (canopen_master.hpp, Timing).
    in.q_commanded[i] = sent_[2][i];
    in.qd_commanded[i] = (sent_[2][i] - sent_[3][i]) / config_.period;
    in.drive_age[i] = drive_age_[i];
    if (fts_[i]) {
      in.ft_wrench[i] = wrench_raw_[i] - tare_[i];
      in.ft_age[i] = ft_age_[i];
    }
  }
  for (int r = 0; r < nr_; ++r) {
    const PipelineRobot& pr = program_.pipeline.robots[static_cast<std::size_t>(r)];
    if (pr.transfer && pr.transfer_index >= 0) {
      in.internal_error[static_cast<std::size_t>(r)] = out_.terms.inner_error[static_cast<std::size_t>(pr.transfer_index)];
    }
  }
  in.external_error = out_.terms.outer_error;
  in.estop_input = io_.estop_input();
  in.collision_inputs = io_.collision_inputs();
  const auto cause = supervisor_.check(in, info.overrun_streak > 0);
  // What the following check compared, for the telemetry (publish).
  const SafetyLimits& lim = supervisor_.limits();
  for (int r = 0; r < nr_; ++r) {
    const auto i = static_cast<std::size_t>(r);
    following_error_[i] = 0.0;
    following_ratio_[i] = 0.0;
    for (int a = 0; a < kAxes; ++a) {
      const double e = std::abs(in.q_commanded[i][a] - in.q_measured[i][a]);
      following_error_[i] = std::max(following_error_[i], e);
      if ((checks & kCheckFollowing) != 0) {
        following_ratio_[i] = std::max(following_ratio_[i], e / following_window_at(lim.robots[i], a, in.qd_commanded[i][a]));
      }
    }
  }
  condition_active_ = cause.has_value();
  if (cause) {
    const State s = machine_.state();
    const Reaction re = reaction_for(cause->kind);
    const bool post = re == Reaction::kEstop ? s != State::kEstop : (s != State::kFault && s != State::kEstop);
    if (post) fire(Event::for_cause(*cause));
  }
}

void CellController::write_outputs() noexcept {
  sent_[3] = sent_[2];
  sent_[2] = sent_[1];
  sent_[1] = sent_[0];
  for (int r = 0; r < nr_; ++r) {
    CanopenMaster& m = *masters_[static_cast<std::size_t>(r)];
    if (drives_on_ && m.all_enabled()) {
      std::array<double, kAxes> q{};
      for (int a = 0; a < kAxes; ++a) q[static_cast<std::size_t>(a)] = q_cmd_[static_cast<std::size_t>(r)][a];
      m.set_targets(q);
      sent_[0][static_cast<std::size_t>(r)] = q_cmd_[static_cast<std::size_t>(r)];
    } else {
      sent_[0][static_cast<std::size_t>(r)] = q_meas_[static_cast<std::size_t>(r)];
    }
    m.end_cycle();
  }
}

void CellController::publish(const CycleInfo& info) noexcept {
  TelemetrySample& t = sample_;
  t.cycle = cycles_;
  t.t = now_;
  t.job_time = path_.s * program_.period;
  t.state = machine_.state();
  t.robot_count = static_cast<std::uint8_t>(nr_);
  t.transfer_count = 0;
  for (int r = 0; r < nr_; ++r) {
    const auto i = static_cast<std::size_t>(r);
    put(t.q[i], q_meas_[i]);
    put(t.q_cmd[i], q_cmd_[i]);
    t.following_error[i] = following_error_[i];
    t.following_ratio[i] = following_ratio_[i];
    put(t.wrench[i], wrench_raw_[i] - tare_[i]);
    t.internal_error[i] = Values6{};
    const PipelineRobot& pr = program_.pipeline.robots[i];
    if (pr.transfer && pr.transfer_index >= 0) {
      put(t.internal_error[i], out_.terms.inner_error[static_cast<std::size_t>(pr.transfer_index)]);
      ++t.transfer_count;
    }
  }
  t.closed_chain = closed_chain_;
  t.arc = arc_;
  put(t.external_error, out_.terms.outer_error);
  put(t.object_offset, out_.outer_offset);
  t.latency_ns = static_cast<double>(info.latency_ns);
  if (!telemetry_.try_push(t)) ++telemetry_dropped_;

  ControllerStatus& st = status_value_;
  st.cycle = cycles_;
  st.t = now_;
  st.state = machine_.state();
  st.fault = machine_.latched_cause();
  st.active_slot = store_.active_slot();
  st.job_samples = job_ != nullptr ? job_->sample_count() : 0;
  st.job_time = t.job_time;
  st.job_duration = job_ != nullptr ? static_cast<double>(program_.last_sample) * program_.period : 0.0;
  if (executive_ != nullptr) {
    const CycleStats& cs = executive_->stats();
    st.overruns = cs.overruns();
    st.skipped_cycles = cs.skipped_cycles();
    st.latency_p50_ns = static_cast<double>(cs.latency().percentile_ns(0.5));
    st.latency_p99_ns = static_cast<double>(cs.latency().percentile_ns(0.99));
    st.latency_max_ns = static_cast<double>(cs.latency().max_ns());
    st.compute_max_ns = static_cast<double>(cs.compute().max_ns());
  }
  st.telemetry_dropped = telemetry_dropped_;
  st.commands_refused = commands_refused_.load(std::memory_order_relaxed);
  st.ik_failures = ik_failures_;
  st.limit_clamps = limit_clamps_;
  st.bus_count = static_cast<std::uint8_t>(masters_.size() < st.bus_state.size() ? masters_.size() : st.bus_state.size());
  st.bus_offs = 0;
  st.bus_errors = 0;
  for (std::size_t r = 0; r < masters_.size(); ++r) {
    if (r < st.bus_state.size()) st.bus_state[r] = masters_[r]->bus_state();
    st.bus_offs += masters_[r]->bus_offs();
    st.bus_errors += masters_[r]->bus_errors();
  }
  status_.write(st);
}

}  // namespace coweld::fw
