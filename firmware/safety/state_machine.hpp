#pragma once
// The controller's state machine (states: common/link/cell_state.hpp): an explicit table of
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
//    the robots move it is rejected with StepStatus::kRejectedBusy and the job that runs is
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

#include "common/link/cell_state.hpp"
#include "common/link/fault.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace coweld::fw {


enum class EventId : std::uint8_t {
  // commands
  kLoad,
  kStart,
  kPause,
  kResume,
  kStop,
  kReset,
  kEstop,
  // internal events
  kBootDone,
  kDrivesEnabled,
  kEnableTimeout,
  kPhaseDone,
  kStopped,
  kFault,
  kEstopReleased,
};
inline constexpr int kEventCount = static_cast<int>(EventId::kEstopReleased) + 1;

enum class Guard : std::uint8_t {
  kAlways,
  kJobValid,       // the staged job passed whole-job validation
  kStartAllowed,   // job loaded, drives ready, at the job's start, no fault latched or active
  kPausedInApproach,
  kPausedInGrasp,
  kPausedInWeld,
  kPausedInRelease,
  kPausedInRetreat,
  kClearedWithJob,     // cause cleared, no fault active, a job is loaded
  kClearedWithoutJob,  // cause cleared, no fault active, no job loaded
};
inline constexpr int kGuardCount = static_cast<int>(Guard::kClearedWithoutJob) + 1;

/// What the executive does on the transition (entry work of the new state).
enum class Action : std::uint8_t {
  kNone,
  kActivateJob,     // swap the staged job in (atomic generation swap)
  kPowerUpDrives,  // start the CiA 402 power-up sequence
  kHoldPosition,    // drives enabled: hold at the job's first sample
  kBeginApproach,
  kBeginGrasp,      // close grippers, ramp internal force to h_Id
  kBeginWeld,       // closed chain, arc on, force control
  kBeginRelease,    // arc off, ramp internal force down, open grippers
  kBeginRetreat,
  kFinishJob,       // stand still, drives off, report done
  kPauseHold,       // hold position, keep closed chain and force control, arc off
  kResumePhase,     // continue the phase paused in (arc back on in Weld)
  kControlledStop,  // decelerate along the path, arc off
  kDisableDrives,   // drives off, brakes on
  kFaultStop,       // controlled stop along the path then hold (fault from a moving state)
  kFaultDisable,    // drives off (fault while enabling or ready)
  kLatchFault,      // at rest: only record the cause
  kRecordFault,     // already latched: record a further cause
  kEmergencyStop,   // quick stop, drive power off (STO), arc off
  kClearFault,      // forget the latched cause
};
inline constexpr int kActionCount = static_cast<int>(Action::kClearFault) + 1;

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
  {State::kBoot,       EventId::kBootDone,      Guard::kAlways,        State::kIdle,       Action::kNone},
  // loading a job
  {State::kIdle,       EventId::kLoad,           Guard::kJobValid,     State::kJobLoaded, Action::kActivateJob},
  {State::kJobLoaded, EventId::kLoad,           Guard::kJobValid,     State::kJobLoaded, Action::kActivateJob},
  {State::kDone,       EventId::kLoad,           Guard::kJobValid,     State::kJobLoaded, Action::kActivateJob},
  // power-up
  {State::kJobLoaded, EventId::kStart,          Guard::kStartAllowed, State::kEnabling,   Action::kPowerUpDrives},
  {State::kDone,       EventId::kStart,          Guard::kStartAllowed, State::kEnabling,   Action::kPowerUpDrives},
  {State::kEnabling,   EventId::kDrivesEnabled, Guard::kAlways,        State::kReady,      Action::kHoldPosition},
  {State::kEnabling,   EventId::kEnableTimeout, Guard::kAlways,        State::kFault,      Action::kFaultDisable},
  // the job's phases
  {State::kReady,      EventId::kPhaseDone,     Guard::kAlways,        State::kApproach,   Action::kBeginApproach},
  {State::kApproach,   EventId::kPhaseDone,     Guard::kAlways,        State::kGrasp,      Action::kBeginGrasp},
  {State::kGrasp,      EventId::kPhaseDone,     Guard::kAlways,        State::kWeld,       Action::kBeginWeld},
  {State::kWeld,       EventId::kPhaseDone,     Guard::kAlways,        State::kRelease,    Action::kBeginRelease},
  {State::kRelease,    EventId::kPhaseDone,     Guard::kAlways,        State::kRetreat,    Action::kBeginRetreat},
  {State::kRetreat,    EventId::kPhaseDone,     Guard::kAlways,        State::kDone,       Action::kFinishJob},
  // pause and resume
  {State::kApproach,   EventId::kPause,          Guard::kAlways,        State::kPaused,     Action::kPauseHold},
  {State::kGrasp,      EventId::kPause,          Guard::kAlways,        State::kPaused,     Action::kPauseHold},
  {State::kWeld,       EventId::kPause,          Guard::kAlways,        State::kPaused,     Action::kPauseHold},
  {State::kRelease,    EventId::kPause,          Guard::kAlways,        State::kPaused,     Action::kPauseHold},
  {State::kRetreat,    EventId::kPause,          Guard::kAlways,        State::kPaused,     Action::kPauseHold},
  {State::kPaused,     EventId::kResume,         Guard::kPausedInApproach, State::kApproach, Action::kResumePhase},
  {State::kPaused,     EventId::kResume,         Guard::kPausedInGrasp,    State::kGrasp,    Action::kResumePhase},
  {State::kPaused,     EventId::kResume,         Guard::kPausedInWeld,     State::kWeld,     Action::kResumePhase},
  {State::kPaused,     EventId::kResume,         Guard::kPausedInRelease,  State::kRelease,  Action::kResumePhase},
  {State::kPaused,     EventId::kResume,         Guard::kPausedInRetreat,  State::kRetreat,  Action::kResumePhase},
  // stop
  {State::kEnabling,   EventId::kStop,           Guard::kAlways,        State::kJobLoaded, Action::kDisableDrives},
  {State::kReady,      EventId::kStop,           Guard::kAlways,        State::kJobLoaded, Action::kDisableDrives},
  {State::kApproach,   EventId::kStop,           Guard::kAlways,        State::kStopping,   Action::kControlledStop},
  {State::kGrasp,      EventId::kStop,           Guard::kAlways,        State::kStopping,   Action::kControlledStop},
  {State::kWeld,       EventId::kStop,           Guard::kAlways,        State::kStopping,   Action::kControlledStop},
  {State::kRelease,    EventId::kStop,           Guard::kAlways,        State::kStopping,   Action::kControlledStop},
  {State::kRetreat,    EventId::kStop,           Guard::kAlways,        State::kStopping,   Action::kControlledStop},
  {State::kPaused,     EventId::kStop,           Guard::kAlways,        State::kStopping,   Action::kControlledStop},
  {State::kStopping,   EventId::kStopped,        Guard::kAlways,        State::kJobLoaded, Action::kDisableDrives},
  {State::kIdle,       EventId::kStop,           Guard::kAlways,        State::kIdle,       Action::kNone},
  {State::kJobLoaded, EventId::kStop,           Guard::kAlways,        State::kJobLoaded, Action::kNone},
  {State::kDone,       EventId::kStop,           Guard::kAlways,        State::kDone,       Action::kNone},
  {State::kStopping,   EventId::kStop,           Guard::kAlways,        State::kStopping,   Action::kNone},
  {State::kFault,      EventId::kStop,           Guard::kAlways,        State::kFault,      Action::kNone},
  {State::kEstop,      EventId::kStop,           Guard::kAlways,        State::kEstop,      Action::kNone},
  // faults
  {State::kBoot,       EventId::kFault,          Guard::kAlways,        State::kFault,      Action::kLatchFault},
  {State::kIdle,       EventId::kFault,          Guard::kAlways,        State::kFault,      Action::kLatchFault},
  {State::kJobLoaded, EventId::kFault,          Guard::kAlways,        State::kFault,      Action::kLatchFault},
  {State::kDone,       EventId::kFault,          Guard::kAlways,        State::kFault,      Action::kLatchFault},
  {State::kEnabling,   EventId::kFault,          Guard::kAlways,        State::kFault,      Action::kFaultDisable},
  {State::kReady,      EventId::kFault,          Guard::kAlways,        State::kFault,      Action::kFaultDisable},
  {State::kApproach,   EventId::kFault,          Guard::kAlways,        State::kFault,      Action::kFaultStop},
  {State::kGrasp,      EventId::kFault,          Guard::kAlways,        State::kFault,      Action::kFaultStop},
  {State::kWeld,       EventId::kFault,          Guard::kAlways,        State::kFault,      Action::kFaultStop},
  {State::kRelease,    EventId::kFault,          Guard::kAlways,        State::kFault,      Action::kFaultStop},
  {State::kRetreat,    EventId::kFault,          Guard::kAlways,        State::kFault,      Action::kFaultStop},
  {State::kPaused,     EventId::kFault,          Guard::kAlways,        State::kFault,      Action::kFaultStop},
  {State::kStopping,   EventId::kFault,          Guard::kAlways,        State::kFault,      Action::kFaultStop},
  {State::kFault,      EventId::kFault,          Guard::kAlways,        State::kFault,      Action::kRecordFault},
  {State::kFault,      EventId::kStopped,        Guard::kAlways,        State::kFault,      Action::kDisableDrives},
  {State::kEstop,      EventId::kFault,          Guard::kAlways,        State::kEstop,      Action::kRecordFault},
  // E-stop: from every state
  {State::kBoot,       EventId::kEstop,          Guard::kAlways,        State::kEstop,      Action::kEmergencyStop},
  {State::kIdle,       EventId::kEstop,          Guard::kAlways,        State::kEstop,      Action::kEmergencyStop},
  {State::kJobLoaded, EventId::kEstop,          Guard::kAlways,        State::kEstop,      Action::kEmergencyStop},
  {State::kEnabling,   EventId::kEstop,          Guard::kAlways,        State::kEstop,      Action::kEmergencyStop},
  {State::kReady,      EventId::kEstop,          Guard::kAlways,        State::kEstop,      Action::kEmergencyStop},
  {State::kApproach,   EventId::kEstop,          Guard::kAlways,        State::kEstop,      Action::kEmergencyStop},
  {State::kGrasp,      EventId::kEstop,          Guard::kAlways,        State::kEstop,      Action::kEmergencyStop},
  {State::kWeld,       EventId::kEstop,          Guard::kAlways,        State::kEstop,      Action::kEmergencyStop},
  {State::kRelease,    EventId::kEstop,          Guard::kAlways,        State::kEstop,      Action::kEmergencyStop},
  {State::kRetreat,    EventId::kEstop,          Guard::kAlways,        State::kEstop,      Action::kEmergencyStop},
  {State::kDone,       EventId::kEstop,          Guard::kAlways,        State::kEstop,      Action::kEmergencyStop},
  {State::kPaused,     EventId::kEstop,          Guard::kAlways,        State::kEstop,      Action::kEmergencyStop},
  {State::kStopping,   EventId::kEstop,          Guard::kAlways,        State::kEstop,      Action::kEmergencyStop},
  {State::kFault,      EventId::kEstop,          Guard::kAlways,        State::kEstop,      Action::kEmergencyStop},
  {State::kEstop,      EventId::kEstop,          Guard::kAlways,        State::kEstop,      Action::kEmergencyStop},
  {State::kEstop,      EventId::kEstopReleased, Guard::kAlways,        State::kFault,      Action::kNone},
  // reset
  {State::kFault,      EventId::kReset,          Guard::kClearedWithJob,    State::kJobLoaded, Action::kClearFault},
  {State::kFault,      EventId::kReset,          Guard::kClearedWithoutJob, State::kIdle,       Action::kClearFault},
  {State::kEstop,      EventId::kReset,          Guard::kClearedWithJob,    State::kJobLoaded, Action::kClearFault},
  {State::kEstop,      EventId::kReset,          Guard::kClearedWithoutJob, State::kIdle,       Action::kClearFault},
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
  State paused_phase = State::kApproach;  // the phase Paused returns to
};

enum class StepStatus : std::uint8_t {
  kAccepted,
  kRejectedNoTransition,  // the table has no row for (state, event)
  kRejectedGuard,          // rows exist but no guard held (`guard` names the first one)
  kRejectedBusy,           // load/start/reset while the robots move
};

struct Transition {
  StepStatus status = StepStatus::kRejectedNoTransition;
  State from = State::kBoot;
  State to = State::kBoot;  // == from when rejected
  EventId event = EventId::kBootDone;
  Guard guard = Guard::kAlways;  // the row's guard; when rejected_guard, the first that failed
  Action action = Action::kNone;
  int row = -1;  // index into kTransitionTable, -1 when rejected without a row

  constexpr bool accepted() const noexcept { return status == StepStatus::kAccepted; }
};

struct Event {
  EventId id = EventId::kBootDone;
  FaultCause cause{};  // for fault / estop / enable_timeout: what happened (may be empty)

  static constexpr Event of(EventId id) noexcept { return Event{id, FaultCause{}}; }
  static constexpr Event fault_of(const FaultCause& c) noexcept { return Event{EventId::kFault, c}; }
  static constexpr Event estop_of(const FaultCause& c) noexcept { return Event{EventId::kEstop, c}; }
  /// The event the executive posts for a supervisor's cause (reaction_for() decides).
  static constexpr Event for_cause(const FaultCause& c) noexcept {
    return reaction_for(c.kind) == Reaction::kEstop ? estop_of(c) : fault_of(c);
  }
};

const char* to_string(EventId e) noexcept;
const char* to_string(Guard g) noexcept;
const char* to_string(Action a) noexcept;
const char* to_string(StepStatus s) noexcept;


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
  State state_ = State::kBoot;
  MachineContext ctx_{};
  FaultCause latched_{};
  FaultCause last_{};
  std::uint64_t accepted_ = 0;
  std::uint64_t rejected_ = 0;
};

/// The table. Same data as kTransitionTable, for callers that iterate.
constexpr std::span<const TransitionRow> transition_table() noexcept { return kTransitionTable; }

/// "Idle --load[job_valid]--> JobLoaded / activate_job" (the guard bracket is omitted for
/// Guard::kAlways, the action for Action::kNone). Writes at most n bytes including the NUL;
/// returns the length the full text needs (like snprintf).
std::size_t format_row(const TransitionRow& row, char* buf, std::size_t n) noexcept;

/// Every row, one per line, each ended by '\n'. Same truncation rule as format_row; call with
/// n = 0 to learn the size.
std::size_t print_state_machine(char* buf, std::size_t n) noexcept;

}  // namespace coweld::fw
