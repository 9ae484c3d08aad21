#include "firmware/state_machine.hpp"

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
      if (a.from == b.from && a.event == b.event && (a.guard == b.guard || a.guard == Guard::always)) {
        return false;
      }
    }
  }
  return true;
}

// Nothing leaves EStop or Fault towards motion except through reset (and EStop -> Fault).
constexpr bool latched_states_need_reset() noexcept {
  for (const TransitionRow& r : kTransitionTable) {
    const bool latched = r.from == State::fault || r.from == State::estop;
    if (!latched || r.event == EventId::reset) continue;
    if (r.to != State::fault && r.to != State::estop) return false;
  }
  return true;
}

static_assert(every_state_accepts(EventId::estop), "E-stop must be accepted in every state");
static_assert(every_state_accepts(EventId::fault), "a fault must be accepted in every state");
static_assert(no_shadowed_rows(), "a row is shadowed by an earlier one");
static_assert(latched_states_need_reset(), "Fault/EStop must only be left by reset");

// A cause for events that arrive without one, so the latched record always names something.
FaultCause cause_of(const Event& e) noexcept {
  FaultCause c = e.cause;
  if (c.present()) return c;
  switch (e.id) {
    case EventId::estop: c.kind = FaultKind::estop_command; break;
    case EventId::enable_timeout: c.kind = FaultKind::enable_timeout; break;
    default: c.kind = FaultKind::software; break;  // a fault event that forgot its cause
  }
  return c;
}

bool carries_cause(EventId e) noexcept {
  return e == EventId::fault || e == EventId::estop || e == EventId::enable_timeout;
}

// Commands that make sense only at rest: rejected with a reason while the robots move.
bool rest_only(EventId e) noexcept {
  return e == EventId::load || e == EventId::start || e == EventId::reset;
}

}  // namespace

const char* to_string(State s) noexcept {
  switch (s) {
    case State::boot: return "Boot";
    case State::idle: return "Idle";
    case State::job_loaded: return "JobLoaded";
    case State::enabling: return "Enabling";
    case State::ready: return "Ready";
    case State::approach: return "Approach";
    case State::grasp: return "Grasp";
    case State::weld: return "Weld";
    case State::release: return "Release";
    case State::retreat: return "Retreat";
    case State::done: return "Done";
    case State::paused: return "Paused";
    case State::stopping: return "Stopping";
    case State::fault: return "Fault";
    case State::estop: return "EStop";
  }
  return "?";
}

const char* to_string(EventId e) noexcept {
  switch (e) {
    case EventId::load: return "load";
    case EventId::start: return "start";
    case EventId::pause: return "pause";
    case EventId::resume: return "resume";
    case EventId::stop: return "stop";
    case EventId::reset: return "reset";
    case EventId::estop: return "estop";
    case EventId::boot_done: return "boot_done";
    case EventId::drives_enabled: return "drives_enabled";
    case EventId::enable_timeout: return "enable_timeout";
    case EventId::phase_done: return "phase_done";
    case EventId::stopped: return "stopped";
    case EventId::fault: return "fault";
    case EventId::estop_released: return "estop_released";
  }
  return "?";
}

const char* to_string(Guard g) noexcept {
  switch (g) {
    case Guard::always: return "always";
    case Guard::job_valid: return "job_valid";
    case Guard::start_allowed: return "start_allowed";
    case Guard::paused_in_approach: return "paused_in_approach";
    case Guard::paused_in_grasp: return "paused_in_grasp";
    case Guard::paused_in_weld: return "paused_in_weld";
    case Guard::paused_in_release: return "paused_in_release";
    case Guard::paused_in_retreat: return "paused_in_retreat";
    case Guard::cleared_with_job: return "cleared_with_job";
    case Guard::cleared_without_job: return "cleared_without_job";
  }
  return "?";
}

const char* to_string(Action a) noexcept {
  switch (a) {
    case Action::none: return "none";
    case Action::activate_job: return "activate_job";
    case Action::power_up_drives: return "power_up_drives";
    case Action::hold_position: return "hold_position";
    case Action::begin_approach: return "begin_approach";
    case Action::begin_grasp: return "begin_grasp";
    case Action::begin_weld: return "begin_weld";
    case Action::begin_release: return "begin_release";
    case Action::begin_retreat: return "begin_retreat";
    case Action::finish_job: return "finish_job";
    case Action::pause_hold: return "pause_hold";
    case Action::resume_phase: return "resume_phase";
    case Action::controlled_stop: return "controlled_stop";
    case Action::disable_drives: return "disable_drives";
    case Action::fault_stop: return "fault_stop";
    case Action::fault_disable: return "fault_disable";
    case Action::latch_fault: return "latch_fault";
    case Action::record_fault: return "record_fault";
    case Action::emergency_stop: return "emergency_stop";
    case Action::clear_fault: return "clear_fault";
  }
  return "?";
}

const char* to_string(StepStatus s) noexcept {
  switch (s) {
    case StepStatus::accepted: return "accepted";
    case StepStatus::rejected_no_transition: return "rejected: not accepted in this state";
    case StepStatus::rejected_guard: return "rejected: guard failed";
    case StepStatus::rejected_busy: return "rejected: robots are moving";
  }
  return "?";
}

bool guard_holds(Guard g, const GuardInputs& in, const MachineContext& ctx) noexcept {
  const bool cleared = in.cause_cleared && !in.fault_active;
  switch (g) {
    case Guard::always: return true;
    case Guard::job_valid: return in.job_valid;
    case Guard::start_allowed:
      return ctx.job_loaded && !ctx.fault_latched && in.drives_ready && in.at_job_start &&
             !in.fault_active;
    case Guard::paused_in_approach: return ctx.paused_phase == State::approach;
    case Guard::paused_in_grasp: return ctx.paused_phase == State::grasp;
    case Guard::paused_in_weld: return ctx.paused_phase == State::weld;
    case Guard::paused_in_release: return ctx.paused_phase == State::release;
    case Guard::paused_in_retreat: return ctx.paused_phase == State::retreat;
    case Guard::cleared_with_job: return cleared && ctx.job_loaded;
    case Guard::cleared_without_job: return cleared && !ctx.job_loaded;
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
    t.status = StepStatus::accepted;
    t.to = r.to;
    t.guard = r.guard;
    t.action = r.action;
    t.row = static_cast<int>(i);
    return t;
  }
  if (matched) {
    t.status = StepStatus::rejected_guard;
  } else if (is_moving(s) && rest_only(e)) {
    t.status = StepStatus::rejected_busy;
  } else {
    t.status = StepStatus::rejected_no_transition;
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
    case Action::activate_job: ctx_.job_loaded = true; break;
    case Action::clear_fault:
      ctx_.fault_latched = false;
      latched_ = FaultCause{};
      break;
    default: break;
  }
  if (t.to == State::paused) ctx_.paused_phase = t.from;
  state_ = t.to;
  return t;
}

std::size_t format_row(const TransitionRow& row, char* buf, std::size_t n) noexcept {
  char guard[40] = "";
  if (row.guard != Guard::always) std::snprintf(guard, sizeof guard, "[%s]", to_string(row.guard));
  char action[40] = "";
  if (row.action != Action::none) std::snprintf(action, sizeof action, " / %s", to_string(row.action));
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
