#include "firmware/safety/state_machine.hpp"

#include <cstdio>

namespace coweld::fw {

namespace {

// Table invariants, checked when the firmware is compiled rather than when a robot moves.
constexpr bool has_row(State s, EventId e) noexcept {
  for (const TransitionRow& r : kTransitionTable) {
    if (r.from == s && r.event == e) return true;
  }
  return false;
}

constexpr bool every_state_accepts(EventId e) noexcept {
  for (int s = 0; s < kStateCount; ++s) {
    if (!has_row(static_cast<State>(s), e)) return false;
  }
  return true;
}

// Two rows with the same (from, event, guard): the second could never be taken.
constexpr bool no_shadowed_rows() noexcept {
  for (std::size_t i = 0; i < kTransitionCount; ++i) {
    for (std::size_t j = i + 1; j < kTransitionCount; ++j) {
      const TransitionRow& a = kTransitionTable[i];
      const TransitionRow& b = kTransitionTable[j];
      if (a.from == b.from && a.event == b.event && (a.guard == b.guard || a.guard == Guard::kAlways)) {
        return false;
      }
    }
  }
  return true;
}

// Nothing leaves EStop or Fault towards motion except through reset (and EStop -> Fault).
constexpr bool latched_states_need_reset() noexcept {
  for (const TransitionRow& r : kTransitionTable) {
    const bool latched = r.from == State::kFault || r.from == State::kEstop;
    if (!latched || r.event == EventId::kReset) continue;
    if (r.to != State::kFault && r.to != State::kEstop) return false;
  }
  return true;
}

static_assert(every_state_accepts(EventId::kEstop), "E-stop must be accepted in every state");
static_assert(every_state_accepts(EventId::kFault), "a fault must be accepted in every state");
static_assert(no_shadowed_rows(), "a row is shadowed by an earlier one");
static_assert(latched_states_need_reset(), "Fault/EStop must only be left by reset");

// A cause for events that arrive without one, so the latched record always names something.
FaultCause cause_of(const Event& e) noexcept {
  FaultCause c = e.cause;
  if (c.present()) return c;
  switch (e.id) {
    case EventId::kEstop: c.kind = FaultKind::kEstopCommand; break;
    case EventId::kEnableTimeout: c.kind = FaultKind::kEnableTimeout; break;
    default: c.kind = FaultKind::kSoftware; break;  // a fault event that forgot its cause
  }
  return c;
}

bool carries_cause(EventId e) noexcept {
  return e == EventId::kFault || e == EventId::kEstop || e == EventId::kEnableTimeout;
}

// Commands that make sense only at rest: rejected with a reason while the robots move.
bool rest_only(EventId e) noexcept {
  return e == EventId::kLoad || e == EventId::kStart || e == EventId::kReset;
}

}  // namespace

const char* to_string(EventId e) noexcept {
  switch (e) {
    case EventId::kLoad: return "load";
    case EventId::kStart: return "start";
    case EventId::kPause: return "pause";
    case EventId::kResume: return "resume";
    case EventId::kStop: return "stop";
    case EventId::kReset: return "reset";
    case EventId::kEstop: return "estop";
    case EventId::kBootDone: return "boot_done";
    case EventId::kDrivesEnabled: return "drives_enabled";
    case EventId::kEnableTimeout: return "enable_timeout";
    case EventId::kPhaseDone: return "phase_done";
    case EventId::kStopped: return "stopped";
    case EventId::kFault: return "fault";
    case EventId::kEstopReleased: return "estop_released";
  }
  return "?";
}

const char* to_string(Guard g) noexcept {
  switch (g) {
    case Guard::kAlways: return "always";
    case Guard::kJobValid: return "job_valid";
    case Guard::kStartAllowed: return "start_allowed";
    case Guard::kPausedInApproach: return "paused_in_approach";
    case Guard::kPausedInGrasp: return "paused_in_grasp";
    case Guard::kPausedInWeld: return "paused_in_weld";
    case Guard::kPausedInRelease: return "paused_in_release";
    case Guard::kPausedInRetreat: return "paused_in_retreat";
    case Guard::kClearedWithJob: return "cleared_with_job";
    case Guard::kClearedWithoutJob: return "cleared_without_job";
  }
  return "?";
}

const char* to_string(Action a) noexcept {
  switch (a) {
    case Action::kNone: return "none";
    case Action::kActivateJob: return "activate_job";
    case Action::kPowerUpDrives: return "power_up_drives";
    case Action::kHoldPosition: return "hold_position";
    case Action::kBeginApproach: return "begin_approach";
    case Action::kBeginGrasp: return "begin_grasp";
    case Action::kBeginWeld: return "begin_weld";
    case Action::kBeginRelease: return "begin_release";
    case Action::kBeginRetreat: return "begin_retreat";
    case Action::kFinishJob: return "finish_job";
    case Action::kPauseHold: return "pause_hold";
    case Action::kResumePhase: return "resume_phase";
    case Action::kControlledStop: return "controlled_stop";
    case Action::kDisableDrives: return "disable_drives";
    case Action::kFaultStop: return "fault_stop";
    case Action::kFaultDisable: return "fault_disable";
    case Action::kLatchFault: return "latch_fault";
    case Action::kRecordFault: return "record_fault";
    case Action::kEmergencyStop: return "emergency_stop";
    case Action::kClearFault: return "clear_fault";
  }
  return "?";
}

const char* to_string(StepStatus s) noexcept {
  switch (s) {
    case StepStatus::kAccepted: return "accepted";
    case StepStatus::kRejectedNoTransition: return "rejected: not accepted in this state";
    case StepStatus::kRejectedGuard: return "rejected: guard failed";
    case StepStatus::kRejectedBusy: return "rejected: robots are moving";
  }
  return "?";
}

bool guard_holds(Guard g, const GuardInputs& in, const MachineContext& ctx) noexcept {
  const bool cleared = in.cause_cleared && !in.fault_active;
  switch (g) {
    case Guard::kAlways: return true;
    case Guard::kJobValid: return in.job_valid;
    case Guard::kStartAllowed:
      return ctx.job_loaded && !ctx.fault_latched && in.drives_ready && in.at_job_start &&
             !in.fault_active;
    case Guard::kPausedInApproach: return ctx.paused_phase == State::kApproach;
    case Guard::kPausedInGrasp: return ctx.paused_phase == State::kGrasp;
    case Guard::kPausedInWeld: return ctx.paused_phase == State::kWeld;
    case Guard::kPausedInRelease: return ctx.paused_phase == State::kRelease;
    case Guard::kPausedInRetreat: return ctx.paused_phase == State::kRetreat;
    case Guard::kClearedWithJob: return cleared && ctx.job_loaded;
    case Guard::kClearedWithoutJob: return cleared && !ctx.job_loaded;
  }
  return false;  // an out-of-range guard never holds
}

Transition evaluate(State s, const MachineContext& ctx, EventId e, const GuardInputs& in) noexcept {
  Transition t;
  t.from = s;
  t.to = s;
  t.event = e;
  bool matched = false;
  for (std::size_t i = 0; i < kTransitionCount; ++i) {
    const TransitionRow& r = kTransitionTable[i];
    if (r.from != s || r.event != e) continue;
    if (!matched) t.guard = r.guard;  // report the first candidate if none holds
    matched = true;
    if (!guard_holds(r.guard, in, ctx)) continue;
    t.status = StepStatus::kAccepted;
    t.to = r.to;
    t.guard = r.guard;
    t.action = r.action;
    t.row = static_cast<int>(i);
    return t;
  }
  if (matched) {
    t.status = StepStatus::kRejectedGuard;
  } else if (is_moving(s) && rest_only(e)) {
    t.status = StepStatus::kRejectedBusy;
  } else {
    t.status = StepStatus::kRejectedNoTransition;
  }
  return t;
}

Transition StateMachine::step(const Event& e, const GuardInputs& in) noexcept {
  const Transition t = evaluate(state_, ctx_, e.id, in);
  if (!t.accepted()) {
    ++rejected_;
    return t;
  }
  ++accepted_;
  if (carries_cause(e.id)) {
    last_ = cause_of(e);
    if (!ctx_.fault_latched) {
      latched_ = last_;
      ctx_.fault_latched = true;
    }
  }
  switch (t.action) {
    case Action::kActivateJob: ctx_.job_loaded = true; break;
    case Action::kClearFault:
      ctx_.fault_latched = false;
      latched_ = FaultCause{};
      break;
    default: break;
  }
  if (t.to == State::kPaused) ctx_.paused_phase = t.from;
  state_ = t.to;
  return t;
}

std::size_t format_row(const TransitionRow& row, char* buf, std::size_t n) noexcept {
  char guard[40] = "";
  if (row.guard != Guard::kAlways) std::snprintf(guard, sizeof guard, "[%s]", to_string(row.guard));
  char action[40] = "";
  if (row.action != Action::kNone) std::snprintf(action, sizeof action, " / %s", to_string(row.action));
  const int len = std::snprintf(buf, n, "%s --%s%s--> %s%s", to_string(row.from), to_string(row.event),
                                guard, to_string(row.to), action);
  return len < 0 ? 0 : static_cast<std::size_t>(len);
}

std::size_t print_state_machine(char* buf, std::size_t n) noexcept {
  if (n > 0) buf[0] = '\0';
  std::size_t total = 0;
  for (const TransitionRow& row : kTransitionTable) {
    char line[160];  // the longest row is under 100 characters
    const std::size_t len = format_row(row, line, sizeof line);
    // Past the end snprintf writes nothing; before it, it truncates and terminates.
    if (total < n) std::snprintf(buf + total, n - total, "%s\n", line);
    total += len + 1;
  }
  return total;
}

}  // namespace coweld::fw
