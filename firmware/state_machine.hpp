#pragma once
// The controller's state machine (DESIGN "State machine (minimum)"): an explicit table of
// {from, event, guard, to, action} rows, searched in order. step() is called by the RT thread
// once per event: noexcept, no allocation, no locks. The table is data so it can be printed
// (coweld-fw --print-state-machine) and tested row by row.
//
// Job flow:  Boot -> Idle -> JobLoaded -> Enabling -> Ready -> Approach -> Grasp -> Weld ->
//            Release -> Retreat -> Done, plus Paused, Stopping, Fault, EStop.
//
// Semantics the executive relies on:
//  - load: posted by the comms thread for a job it has assembled and validated whole in the
//    staging buffer; guard job_valid is that verdict (so job_valid / job_invalid are the two
//    outcomes of one load, not separate events). Accepted in Idle, JobLoaded, Done; while
//    the robots move it is rejected with StepStatus::rejected_busy and the job that runs is
//    never touched.
//  - start: JobLoaded/Done -> Enabling (CiA 402 power-up), guarded by start_allowed.
//    drives_enabled -> Ready (holding at the job's first sample); the executive posts
//    phase_done when the Ready dwell (brakes released, position settled) is over -> Approach.
//  - phase_done: the executive posts it when the samples of the current phase are used up
//    (approach, grasp ramp, weld, release, retreat). The action names what to begin next.
//  - pause: from a job phase -> Paused, which holds position with the closed chain kept and
//    force control active (arc off while paused in Weld). resume goes back to the phase
//    paused in: one row per phase, guard paused_in_<phase> (the machine remembers it).
//  - stop: from a moving state (a job phase or Paused) -> Stopping, a controlled stop along
//    the path; stopped -> JobLoaded with drives off. From Enabling/Ready -> JobLoaded. In the
//    rest states stop is accepted as a no-op, so an operator's stop is never "rejected".
//  - fault(cause): from every state -> Fault (EStop stays EStop, the cause is recorded). The
//    action depends on where it came from: from a moving state fault_stop = controlled stop
//    along the path, then hold (the executive posts stopped when standing, -> disable_drives);
//    from Enabling/Ready fault_disable = drives off; at rest latch_fault only.
//    Which causes are faults and which are E-stops: reaction_for() in fault.hpp.
//  - estop: from every state -> EStop (quick stop, drive power off, arc off).
//    estop_released: EStop -> Fault, still latched: only reset restarts anything.
//  - reset: from Fault/EStop when the cause has cleared -> JobLoaded if a job is loaded,
//    else Idle.
// Unknown (state, event) pairs and failed guards are rejected with a status, never UB, and
// counted; the state does not change.

#include "firmware/fault.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace coweld::fw {

enum class State : std::uint8_t {
  boot,
  idle,
  job_loaded,
  enabling,  // CiA 402 power-up of every drive
  ready,     // drives enabled, holding at the job's first sample
  approach,
  grasp,     // ramp the internal force
  weld,      // closed chain, arc on, force control
  release,   // arc off, ramp the internal force down, open the grippers
  retreat,
  done,
  paused,    // holding position, closed chain kept, force control active
  stopping,  // controlled stop along the path
  fault,     // latched, needs reset
  estop,     // latched, needs reset
};
inline constexpr int kStateCount = static_cast<int>(State::estop) + 1;

enum class EventId : std::uint8_t {
  // commands
  load,
  start,
  pause,
  resume,
  stop,
  reset,
  estop,
  // internal events
  boot_done,
  drives_enabled,
  enable_timeout,
  phase_done,
  stopped,
  fault,
  estop_released,
};
inline constexpr int kEventCount = static_cast<int>(EventId::estop_released) + 1;

enum class Guard : std::uint8_t {
  always,
  job_valid,       // the staged job passed whole-job validation
  start_allowed,   // job loaded, drives ready, at the job's start, no fault latched or active
  paused_in_approach,
  paused_in_grasp,
  paused_in_weld,
  paused_in_release,
  paused_in_retreat,
  cleared_with_job,     // cause cleared, no fault active, a job is loaded
  cleared_without_job,  // cause cleared, no fault active, no job loaded
};
inline constexpr int kGuardCount = static_cast<int>(Guard::cleared_without_job) + 1;

/// What the executive does on the transition (entry work of the new state).
enum class Action : std::uint8_t {
  none,
  activate_job,     // swap the staged job in (atomic generation swap)
  power_up_drives,  // start the CiA 402 power-up sequence
  hold_position,    // drives enabled: hold at the job's first sample
  begin_approach,
  begin_grasp,      // close grippers, ramp internal force to h_Id
  begin_weld,       // closed chain, arc on, force control
  begin_release,    // arc off, ramp internal force down, open grippers
  begin_retreat,
  finish_job,       // stand still, drives off, report done
  pause_hold,       // hold position, keep closed chain and force control, arc off
  resume_phase,     // continue the phase paused in (arc back on in Weld)
  controlled_stop,  // decelerate along the path, arc off
  disable_drives,   // drives off, brakes on
  fault_stop,       // controlled stop along the path then hold (fault from a moving state)
  fault_disable,    // drives off (fault while enabling or ready)
  latch_fault,      // at rest: only record the cause
  record_fault,     // already latched: record a further cause
  emergency_stop,   // quick stop, drive power off (STO), arc off
  clear_fault,      // forget the latched cause
};
inline constexpr int kActionCount = static_cast<int>(Action::clear_fault) + 1;

struct TransitionRow {
  State from;
  EventId event;
  Guard guard;
  State to;
  Action action;
};

// The table. Rows are searched in order; the first row whose (from, event) matches and whose
// guard holds is taken.
// clang-format off
inline constexpr std::array kTransitionTable = std::to_array<TransitionRow>({
  // start-up
  {State::boot,       EventId::boot_done,      Guard::always,        State::idle,       Action::none},
  // loading a job
  {State::idle,       EventId::load,           Guard::job_valid,     State::job_loaded, Action::activate_job},
  {State::job_loaded, EventId::load,           Guard::job_valid,     State::job_loaded, Action::activate_job},
  {State::done,       EventId::load,           Guard::job_valid,     State::job_loaded, Action::activate_job},
  // power-up
  {State::job_loaded, EventId::start,          Guard::start_allowed, State::enabling,   Action::power_up_drives},
  {State::done,       EventId::start,          Guard::start_allowed, State::enabling,   Action::power_up_drives},
  {State::enabling,   EventId::drives_enabled, Guard::always,        State::ready,      Action::hold_position},
  {State::enabling,   EventId::enable_timeout, Guard::always,        State::fault,      Action::fault_disable},
  // the job's phases
  {State::ready,      EventId::phase_done,     Guard::always,        State::approach,   Action::begin_approach},
  {State::approach,   EventId::phase_done,     Guard::always,        State::grasp,      Action::begin_grasp},
  {State::grasp,      EventId::phase_done,     Guard::always,        State::weld,       Action::begin_weld},
  {State::weld,       EventId::phase_done,     Guard::always,        State::release,    Action::begin_release},
  {State::release,    EventId::phase_done,     Guard::always,        State::retreat,    Action::begin_retreat},
  {State::retreat,    EventId::phase_done,     Guard::always,        State::done,       Action::finish_job},
  // pause and resume
  {State::approach,   EventId::pause,          Guard::always,        State::paused,     Action::pause_hold},
  {State::grasp,      EventId::pause,          Guard::always,        State::paused,     Action::pause_hold},
  {State::weld,       EventId::pause,          Guard::always,        State::paused,     Action::pause_hold},
  {State::release,    EventId::pause,          Guard::always,        State::paused,     Action::pause_hold},
  {State::retreat,    EventId::pause,          Guard::always,        State::paused,     Action::pause_hold},
  {State::paused,     EventId::resume,         Guard::paused_in_approach, State::approach, Action::resume_phase},
  {State::paused,     EventId::resume,         Guard::paused_in_grasp,    State::grasp,    Action::resume_phase},
  {State::paused,     EventId::resume,         Guard::paused_in_weld,     State::weld,     Action::resume_phase},
  {State::paused,     EventId::resume,         Guard::paused_in_release,  State::release,  Action::resume_phase},
  {State::paused,     EventId::resume,         Guard::paused_in_retreat,  State::retreat,  Action::resume_phase},
  // stop
  {State::enabling,   EventId::stop,           Guard::always,        State::job_loaded, Action::disable_drives},
  {State::ready,      EventId::stop,           Guard::always,        State::job_loaded, Action::disable_drives},
  {State::approach,   EventId::stop,           Guard::always,        State::stopping,   Action::controlled_stop},
  {State::grasp,      EventId::stop,           Guard::always,        State::stopping,   Action::controlled_stop},
  {State::weld,       EventId::stop,           Guard::always,        State::stopping,   Action::controlled_stop},
  {State::release,    EventId::stop,           Guard::always,        State::stopping,   Action::controlled_stop},
  {State::retreat,    EventId::stop,           Guard::always,        State::stopping,   Action::controlled_stop},
  {State::paused,     EventId::stop,           Guard::always,        State::stopping,   Action::controlled_stop},
  {State::stopping,   EventId::stopped,        Guard::always,        State::job_loaded, Action::disable_drives},
  {State::idle,       EventId::stop,           Guard::always,        State::idle,       Action::none},
  {State::job_loaded, EventId::stop,           Guard::always,        State::job_loaded, Action::none},
  {State::done,       EventId::stop,           Guard::always,        State::done,       Action::none},
  {State::stopping,   EventId::stop,           Guard::always,        State::stopping,   Action::none},
  {State::fault,      EventId::stop,           Guard::always,        State::fault,      Action::none},
  {State::estop,      EventId::stop,           Guard::always,        State::estop,      Action::none},
  // faults
  {State::boot,       EventId::fault,          Guard::always,        State::fault,      Action::latch_fault},
  {State::idle,       EventId::fault,          Guard::always,        State::fault,      Action::latch_fault},
  {State::job_loaded, EventId::fault,          Guard::always,        State::fault,      Action::latch_fault},
  {State::done,       EventId::fault,          Guard::always,        State::fault,      Action::latch_fault},
  {State::enabling,   EventId::fault,          Guard::always,        State::fault,      Action::fault_disable},
  {State::ready,      EventId::fault,          Guard::always,        State::fault,      Action::fault_disable},
  {State::approach,   EventId::fault,          Guard::always,        State::fault,      Action::fault_stop},
  {State::grasp,      EventId::fault,          Guard::always,        State::fault,      Action::fault_stop},
  {State::weld,       EventId::fault,          Guard::always,        State::fault,      Action::fault_stop},
  {State::release,    EventId::fault,          Guard::always,        State::fault,      Action::fault_stop},
  {State::retreat,    EventId::fault,          Guard::always,        State::fault,      Action::fault_stop},
  {State::paused,     EventId::fault,          Guard::always,        State::fault,      Action::fault_stop},
  {State::stopping,   EventId::fault,          Guard::always,        State::fault,      Action::fault_stop},
  {State::fault,      EventId::fault,          Guard::always,        State::fault,      Action::record_fault},
  {State::fault,      EventId::stopped,        Guard::always,        State::fault,      Action::disable_drives},
  {State::estop,      EventId::fault,          Guard::always,        State::estop,      Action::record_fault},
  // E-stop: from every state
  {State::boot,       EventId::estop,          Guard::always,        State::estop,      Action::emergency_stop},
  {State::idle,       EventId::estop,          Guard::always,        State::estop,      Action::emergency_stop},
  {State::job_loaded, EventId::estop,          Guard::always,        State::estop,      Action::emergency_stop},
  {State::enabling,   EventId::estop,          Guard::always,        State::estop,      Action::emergency_stop},
  {State::ready,      EventId::estop,          Guard::always,        State::estop,      Action::emergency_stop},
  {State::approach,   EventId::estop,          Guard::always,        State::estop,      Action::emergency_stop},
  {State::grasp,      EventId::estop,          Guard::always,        State::estop,      Action::emergency_stop},
  {State::weld,       EventId::estop,          Guard::always,        State::estop,      Action::emergency_stop},
  {State::release,    EventId::estop,          Guard::always,        State::estop,      Action::emergency_stop},
  {State::retreat,    EventId::estop,          Guard::always,        State::estop,      Action::emergency_stop},
  {State::done,       EventId::estop,          Guard::always,        State::estop,      Action::emergency_stop},
  {State::paused,     EventId::estop,          Guard::always,        State::estop,      Action::emergency_stop},
  {State::stopping,   EventId::estop,          Guard::always,        State::estop,      Action::emergency_stop},
  {State::fault,      EventId::estop,          Guard::always,        State::estop,      Action::emergency_stop},
  {State::estop,      EventId::estop,          Guard::always,        State::estop,      Action::emergency_stop},
  {State::estop,      EventId::estop_released, Guard::always,        State::fault,      Action::none},
  // reset
  {State::fault,      EventId::reset,          Guard::cleared_with_job,    State::job_loaded, Action::clear_fault},
  {State::fault,      EventId::reset,          Guard::cleared_without_job, State::idle,       Action::clear_fault},
  {State::estop,      EventId::reset,          Guard::cleared_with_job,    State::job_loaded, Action::clear_fault},
  {State::estop,      EventId::reset,          Guard::cleared_without_job, State::idle,       Action::clear_fault},
});
// clang-format on

inline constexpr std::size_t kTransitionCount = kTransitionTable.size();

/// External facts the guards read; the executive fills them each cycle.
struct GuardInputs {
  bool job_valid = false;      // the staged job passed whole-job validation (comms side)
  bool drives_ready = false;   // every drive of the job answers, no drive fault, can power up
  bool at_job_start = false;   // measured joints within tolerance of the job's first sample
  bool fault_active = false;   // the safety supervisor reports a condition this cycle
  bool cause_cleared = false;  // the latched cause is gone (E-stop released, sensor back, ...)
};

/// What the machine itself remembers that guards read.
struct MachineContext {
  bool job_loaded = false;
  bool fault_latched = false;
  State paused_phase = State::approach;  // the phase Paused returns to
};

enum class StepStatus : std::uint8_t {
  accepted,
  rejected_no_transition,  // the table has no row for (state, event)
  rejected_guard,          // rows exist but no guard held (`guard` names the first one)
  rejected_busy,           // load/start/reset while the robots move
};

struct Transition {
  StepStatus status = StepStatus::rejected_no_transition;
  State from = State::boot;
  State to = State::boot;  // == from when rejected
  EventId event = EventId::boot_done;
  Guard guard = Guard::always;  // the row's guard; when rejected_guard, the first that failed
  Action action = Action::none;
  int row = -1;  // index into kTransitionTable, -1 when rejected without a row

  constexpr bool accepted() const noexcept { return status == StepStatus::accepted; }
};

struct Event {
  EventId id = EventId::boot_done;
  FaultCause cause{};  // for fault / estop / enable_timeout: what happened (may be empty)

  static constexpr Event of(EventId id) noexcept { return Event{id, FaultCause{}}; }
  static constexpr Event fault_of(const FaultCause& c) noexcept { return Event{EventId::fault, c}; }
  static constexpr Event estop_of(const FaultCause& c) noexcept { return Event{EventId::estop, c}; }
  /// The event the executive posts for a supervisor's cause (reaction_for() decides).
  static constexpr Event for_cause(const FaultCause& c) noexcept {
    return reaction_for(c.kind) == Reaction::estop ? estop_of(c) : fault_of(c);
  }
};

const char* to_string(State s) noexcept;
const char* to_string(EventId e) noexcept;
const char* to_string(Guard g) noexcept;
const char* to_string(Action a) noexcept;
const char* to_string(StepStatus s) noexcept;

/// Robots move (or hold a path position with drives on) in these states.
constexpr bool is_moving(State s) noexcept {
  switch (s) {
    case State::approach:
    case State::grasp:
    case State::weld:
    case State::release:
    case State::retreat:
    case State::paused:
    case State::stopping: return true;
    default: return false;
  }
}

/// Does `g` hold for these inputs and this machine memory? Pure.
bool guard_holds(Guard g, const GuardInputs& in, const MachineContext& ctx) noexcept;

/// The transition the table gives for `e` in `s`, without changing anything. Pure.
Transition evaluate(State s, const MachineContext& ctx, EventId e, const GuardInputs& in) noexcept;

class StateMachine {
 public:
  constexpr StateMachine() noexcept = default;
  /// Start in `initial` (tests; the firmware starts in Boot).
  explicit constexpr StateMachine(State initial, MachineContext ctx = {}) noexcept
      : state_(initial), ctx_(ctx) {}

  /// Apply one event. On acceptance the state, the remembered pause phase, the job-loaded
  /// flag and the latched cause are updated; on rejection nothing but the counters changes.
  Transition step(const Event& e, const GuardInputs& in) noexcept;

  State state() const noexcept { return state_; }
  const MachineContext& context() const noexcept { return ctx_; }
  /// The first cause since the last reset (kind none when nothing is latched).
  const FaultCause& latched_cause() const noexcept { return latched_; }
  /// The most recent cause received (may differ from the latched one).
  const FaultCause& last_cause() const noexcept { return last_; }
  std::uint64_t accepted_count() const noexcept { return accepted_; }
  std::uint64_t rejected_count() const noexcept { return rejected_; }

 private:
  State state_ = State::boot;
  MachineContext ctx_{};
  FaultCause latched_{};
  FaultCause last_{};
  std::uint64_t accepted_ = 0;
  std::uint64_t rejected_ = 0;
};

/// The table. Same data as kTransitionTable, for callers that iterate.
constexpr std::span<const TransitionRow> transition_table() noexcept { return kTransitionTable; }

/// "Idle --load[job_valid]--> JobLoaded / activate_job" (the guard bracket is omitted for
/// Guard::always, the action for Action::none). Writes at most n bytes including the NUL;
/// returns the length the full text needs (like snprintf).
std::size_t format_row(const TransitionRow& row, char* buf, std::size_t n) noexcept;

/// Every row, one per line, each ended by '\n'. Same truncation rule as format_row; call with
/// n = 0 to learn the size.
std::size_t print_state_machine(char* buf, std::size_t n) noexcept;

}  // namespace coweld::fw
