// The controller state machine, row by row: every table row taken with its guard true and
// not taken with it false, every (state, event) pair outside the table rejected and counted,
// fault and E-stop paths, the printed table, and no allocation in step().
#include "firmware/safety/state_machine.hpp"

#include "support/alloc_counter.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <iterator>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace coweld::fw {
namespace {

constexpr std::array kPhases{State::kApproach, State::kGrasp, State::kWeld, State::kRelease, State::kRetreat};

std::string row_text(std::size_t i) {
  char buf[160];
  format_row(kTransitionTable[i], buf, sizeof buf);
  return buf;
}

State paused_phase_of(Guard g) {
  switch (g) {
    case Guard::kPausedInApproach: return State::kApproach;
    case Guard::kPausedInGrasp: return State::kGrasp;
    case Guard::kPausedInWeld: return State::kWeld;
    case Guard::kPausedInRelease: return State::kRelease;
    case Guard::kPausedInRetreat: return State::kRetreat;
    default: return State::kIdle;
  }
}

// Inputs and machine memory under which `g` holds (hold = true) or fails (hold = false), and
// under which every other guard of the same (from, event) group fails.
std::pair<GuardInputs, MachineContext> inputs_for(Guard g, bool hold) {
  GuardInputs in;
  MachineContext ctx;
  switch (g) {
    case Guard::kAlways: break;
    case Guard::kJobValid: in.job_valid = hold; break;
    case Guard::kStartAllowed:
      ctx.job_loaded = true;
      in.drives_ready = hold;
      in.at_job_start = true;
      break;
    case Guard::kPausedInApproach:
    case Guard::kPausedInGrasp:
    case Guard::kPausedInWeld:
    case Guard::kPausedInRelease:
    case Guard::kPausedInRetreat: ctx.paused_phase = hold ? paused_phase_of(g) : State::kIdle; break;
    case Guard::kClearedWithJob:
      ctx.job_loaded = true;
      in.cause_cleared = hold;
      break;
    case Guard::kClearedWithoutJob:
      ctx.job_loaded = false;
      in.cause_cleared = hold;
      break;
  }
  return {in, ctx};
}

bool in_table(State s, EventId e) {
  for (const TransitionRow& r : kTransitionTable) {
    if (r.from == s && r.event == e) return true;
  }
  return false;
}

TEST(StateMachineTable, EveryRowIsTakenWhenItsGuardHolds) {
  for (std::size_t i = 0; i < kTransitionCount; ++i) {
    const TransitionRow& r = kTransitionTable[i];
    SCOPED_TRACE(row_text(i));
    const auto [in, ctx] = inputs_for(r.guard, true);
    EXPECT_TRUE(guard_holds(r.guard, in, ctx));

    const Transition t = evaluate(r.from, ctx, r.event, in);
    ASSERT_TRUE(t.accepted()) << to_string(t.status);
    EXPECT_EQ(t.row, static_cast<int>(i));
    EXPECT_EQ(t.from, r.from);
    EXPECT_EQ(t.to, r.to);
    EXPECT_EQ(t.action, r.action);
    EXPECT_EQ(t.guard, r.guard);
    EXPECT_EQ(t.event, r.event);

    // The same through the stateful machine.
    StateMachine m(r.from, ctx);
    const Transition s = m.step(Event::of(r.event), in);
    EXPECT_EQ(s.row, static_cast<int>(i));
    EXPECT_EQ(m.state(), r.to);
    EXPECT_EQ(m.accepted_count(), 1u);
    EXPECT_EQ(m.rejected_count(), 0u);
  }
}

TEST(StateMachineTable, NoGuardedRowIsTakenWhenItsGuardFails) {
  int guarded = 0;
  for (std::size_t i = 0; i < kTransitionCount; ++i) {
    const TransitionRow& r = kTransitionTable[i];
    if (r.guard == Guard::kAlways) continue;
    ++guarded;
    SCOPED_TRACE(row_text(i));
    const auto [in, ctx] = inputs_for(r.guard, false);
    EXPECT_FALSE(guard_holds(r.guard, in, ctx));
    const Transition t = evaluate(r.from, ctx, r.event, in);
    EXPECT_NE(t.row, static_cast<int>(i));
    // inputs_for makes every sibling guard fail as well, so the event is rejected.
    EXPECT_EQ(t.status, StepStatus::kRejectedGuard);
    EXPECT_EQ(t.to, r.from);
    EXPECT_EQ(t.action, Action::kNone);

    StateMachine m(r.from, ctx);
    m.step(Event::of(r.event), in);
    EXPECT_EQ(m.state(), r.from);
    EXPECT_EQ(m.rejected_count(), 1u);
    EXPECT_EQ(m.accepted_count(), 0u);
  }
  EXPECT_GT(guarded, 10);
}

TEST(StateMachineGuards, StartNeedsEveryCondition) {
  GuardInputs ok;
  ok.drives_ready = true;
  ok.at_job_start = true;
  MachineContext ctx;
  ctx.job_loaded = true;
  EXPECT_TRUE(guard_holds(Guard::kStartAllowed, ok, ctx));

  GuardInputs in = ok;
  in.drives_ready = false;
  EXPECT_FALSE(guard_holds(Guard::kStartAllowed, in, ctx));
  in = ok;
  in.at_job_start = false;
  EXPECT_FALSE(guard_holds(Guard::kStartAllowed, in, ctx));
  in = ok;
  in.fault_active = true;
  EXPECT_FALSE(guard_holds(Guard::kStartAllowed, in, ctx));
  MachineContext c2 = ctx;
  c2.job_loaded = false;
  EXPECT_FALSE(guard_holds(Guard::kStartAllowed, ok, c2));
  c2 = ctx;
  c2.fault_latched = true;
  EXPECT_FALSE(guard_holds(Guard::kStartAllowed, ok, c2));

  StateMachine m(State::kJobLoaded, ctx);
  in = ok;
  in.fault_active = true;
  const Transition t = m.step(Event::of(EventId::kStart), in);
  EXPECT_EQ(t.status, StepStatus::kRejectedGuard);
  EXPECT_EQ(t.guard, Guard::kStartAllowed);
  EXPECT_EQ(m.state(), State::kJobLoaded);
}

TEST(StateMachineGuards, ResetNeedsTheCauseClearedAndNoActiveFault) {
  for (const State from : {State::kFault, State::kEstop}) {
    MachineContext ctx;
    ctx.job_loaded = true;
    ctx.fault_latched = true;
    GuardInputs in;
    in.cause_cleared = true;
    in.fault_active = true;  // cleared, but something else trips right now
    EXPECT_EQ(evaluate(from, ctx, EventId::kReset, in).status, StepStatus::kRejectedGuard);
    in.fault_active = false;
    EXPECT_EQ(evaluate(from, ctx, EventId::kReset, in).to, State::kJobLoaded);
    ctx.job_loaded = false;
    EXPECT_EQ(evaluate(from, ctx, EventId::kReset, in).to, State::kIdle);
  }
}

TEST(StateMachineRejection, PairsOutsideTheTableAreRejectedAndCounted) {
  int rejected = 0;
  for (int s = 0; s < kStateCount; ++s) {
    for (int e = 0; e < kEventCount; ++e) {
      const auto state = static_cast<State>(s);
      const auto event = static_cast<EventId>(e);
      if (in_table(state, event)) continue;
      SCOPED_TRACE(std::string(to_string(state)) + " " + to_string(event));
      // Inputs under which every guard it could meet holds: rejection is by the table alone.
      GuardInputs in{true, true, true, false, true};
      MachineContext ctx;
      ctx.job_loaded = true;
      StateMachine m(state, ctx);
      const Transition t = m.step(Event::of(event), in);
      EXPECT_FALSE(t.accepted());
      EXPECT_TRUE(t.status == StepStatus::kRejectedNoTransition || t.status == StepStatus::kRejectedBusy);
      EXPECT_EQ(t.row, -1);
      EXPECT_EQ(t.to, state);
      EXPECT_EQ(m.state(), state);
      EXPECT_EQ(m.rejected_count(), 1u);
      ++rejected;
    }
  }
  // 15 states x 14 events minus the rows with distinct (from, event).
  std::set<std::pair<int, int>> pairs;
  for (const TransitionRow& r : kTransitionTable) pairs.insert({static_cast<int>(r.from), static_cast<int>(r.event)});
  EXPECT_EQ(rejected, kStateCount * kEventCount - static_cast<int>(pairs.size()));
}

TEST(StateMachineRejection, OutOfRangeEventIsRejectedNotUndefined) {
  StateMachine m(State::kWeld);
  const Transition t = m.step(Event::of(static_cast<EventId>(200)), GuardInputs{});
  EXPECT_EQ(t.status, StepStatus::kRejectedNoTransition);
  EXPECT_EQ(m.state(), State::kWeld);
  EXPECT_STREQ(to_string(static_cast<EventId>(200)), "?");
  EXPECT_FALSE(guard_holds(static_cast<Guard>(200), GuardInputs{true, true, true, false, true}, MachineContext{}));
}

TEST(StateMachineRejection, LoadStartResetWhileMovingSayBusy) {
  GuardInputs in{true, true, true, false, true};
  MachineContext ctx;
  ctx.job_loaded = true;
  for (int s = 0; s < kStateCount; ++s) {
    const auto state = static_cast<State>(s);
    if (!is_moving(state)) continue;
    for (const EventId e : {EventId::kLoad, EventId::kStart, EventId::kReset}) {
      SCOPED_TRACE(std::string(to_string(state)) + " " + to_string(e));
      StateMachine m(state, ctx);
      EXPECT_EQ(m.step(Event::of(e), in).status, StepStatus::kRejectedBusy);
      EXPECT_EQ(m.state(), state);
    }
  }
  // A load for an invalid job at rest names the guard.
  StateMachine m(State::kIdle);
  const Transition t = m.step(Event::of(EventId::kLoad), GuardInputs{});
  EXPECT_EQ(t.status, StepStatus::kRejectedGuard);
  EXPECT_EQ(t.guard, Guard::kJobValid);
  EXPECT_FALSE(m.context().job_loaded);
}

// Drives the whole job through step() and checks the actions the executive would run.
TEST(StateMachineFlow, HappyPathRunsEveryPhaseInOrder) {
  StateMachine m;
  GuardInputs in;
  std::vector<std::pair<State, Action>> seen;
  auto go = [&](EventId e) {
    const Transition t = m.step(Event::of(e), in);
    EXPECT_TRUE(t.accepted()) << to_string(e) << " in " << to_string(t.from);
    seen.emplace_back(m.state(), t.action);
  };
  EXPECT_EQ(m.state(), State::kBoot);
  go(EventId::kBootDone);
  in.job_valid = true;
  go(EventId::kLoad);
  EXPECT_TRUE(m.context().job_loaded);
  in.drives_ready = true;
  in.at_job_start = true;
  go(EventId::kStart);
  go(EventId::kDrivesEnabled);
  for (int i = 0; i < 6; ++i) go(EventId::kPhaseDone);
  const std::vector<std::pair<State, Action>> expected{
      {State::kIdle, Action::kNone},
      {State::kJobLoaded, Action::kActivateJob},
      {State::kEnabling, Action::kPowerUpDrives},
      {State::kReady, Action::kHoldPosition},
      {State::kApproach, Action::kBeginApproach},
      {State::kGrasp, Action::kBeginGrasp},
      {State::kWeld, Action::kBeginWeld},
      {State::kRelease, Action::kBeginRelease},
      {State::kRetreat, Action::kBeginRetreat},
      {State::kDone, Action::kFinishJob},
  };
  EXPECT_EQ(seen, expected);
  EXPECT_EQ(m.accepted_count(), expected.size());
  EXPECT_EQ(m.rejected_count(), 0u);
  // A further phase_done in Done is rejected; a new load is accepted.
  EXPECT_FALSE(m.step(Event::of(EventId::kPhaseDone), in).accepted());
  EXPECT_TRUE(m.step(Event::of(EventId::kLoad), in).accepted());
  EXPECT_EQ(m.state(), State::kJobLoaded);
}

TEST(StateMachineFlow, PauseInEveryPhaseResumesThatPhase) {
  for (const State phase : kPhases) {
    SCOPED_TRACE(to_string(phase));
    MachineContext ctx;
    ctx.job_loaded = true;
    StateMachine m(phase, ctx);
    const Transition p = m.step(Event::of(EventId::kPause), GuardInputs{});
    EXPECT_EQ(p.action, Action::kPauseHold);
    EXPECT_EQ(m.state(), State::kPaused);
    EXPECT_EQ(m.context().paused_phase, phase);
    // Paused holds: phase_done and a second pause are rejected, nothing moves on.
    EXPECT_FALSE(m.step(Event::of(EventId::kPhaseDone), GuardInputs{}).accepted());
    EXPECT_FALSE(m.step(Event::of(EventId::kPause), GuardInputs{}).accepted());
    const Transition r = m.step(Event::of(EventId::kResume), GuardInputs{});
    EXPECT_EQ(r.action, Action::kResumePhase);
    EXPECT_EQ(m.state(), phase);
  }
  // resume outside Paused is rejected.
  for (int s = 0; s < kStateCount; ++s) {
    if (static_cast<State>(s) == State::kPaused) continue;
    StateMachine m(static_cast<State>(s));
    EXPECT_FALSE(m.step(Event::of(EventId::kResume), GuardInputs{}).accepted()) << s;
  }
}

TEST(StateMachineFlow, StopFromMovingStatesIsAControlledStop) {
  for (int s = 0; s < kStateCount; ++s) {
    const auto state = static_cast<State>(s);
    MachineContext ctx;
    ctx.job_loaded = true;
    StateMachine m(state, ctx);
    const Transition t = m.step(Event::of(EventId::kStop), GuardInputs{});
    SCOPED_TRACE(to_string(state));
    if (state == State::kBoot) {
      EXPECT_FALSE(t.accepted());
      continue;
    }
    ASSERT_TRUE(t.accepted());  // an operator's stop is never refused once booted
    if (is_moving(state) && state != State::kStopping) {
      EXPECT_EQ(m.state(), State::kStopping);
      EXPECT_EQ(t.action, Action::kControlledStop);
      EXPECT_TRUE(m.step(Event::of(EventId::kStopped), GuardInputs{}).accepted());
      EXPECT_EQ(m.state(), State::kJobLoaded);
    } else if (state == State::kEnabling || state == State::kReady) {
      EXPECT_EQ(m.state(), State::kJobLoaded);
      EXPECT_EQ(t.action, Action::kDisableDrives);
    } else {
      EXPECT_EQ(m.state(), state);
      EXPECT_EQ(t.action, Action::kNone);
    }
  }
}

TEST(StateMachineFaults, FaultFromEveryStateLatchesTheFirstCause) {
  const FaultCause first = make_fault(FaultKind::kFollowingError, 1234, 1, 2, kNoIndex, 0.0123, 0.01);
  const FaultCause second = make_fault(FaultKind::kFtTimeout, 1240, 0, kNoIndex, 0, 5, 3);
  for (int s = 0; s < kStateCount; ++s) {
    const auto state = static_cast<State>(s);
    SCOPED_TRACE(to_string(state));
    StateMachine m(state);
    const Transition t = m.step(Event::fault_of(first), GuardInputs{});
    ASSERT_TRUE(t.accepted());
    if (state == State::kEstop) {
      EXPECT_EQ(m.state(), State::kEstop);
      EXPECT_EQ(t.action, Action::kRecordFault);
    } else {
      EXPECT_EQ(m.state(), State::kFault);
      const Action expected = is_moving(state)                                  ? Action::kFaultStop
                              : (state == State::kEnabling || state == State::kReady) ? Action::kFaultDisable
                              : state == State::kFault                              ? Action::kRecordFault
                                                                                   : Action::kLatchFault;
      EXPECT_EQ(t.action, expected);
    }
    EXPECT_TRUE(m.context().fault_latched);
    EXPECT_EQ(m.latched_cause().kind, FaultKind::kFollowingError);
    EXPECT_EQ(m.latched_cause().cycle, 1234u);
    EXPECT_EQ(m.latched_cause().axis, 2);

    // A second fault is recorded as the last cause but does not replace the latched one.
    EXPECT_TRUE(m.step(Event::fault_of(second), GuardInputs{}).accepted());
    EXPECT_EQ(m.latched_cause().kind, FaultKind::kFollowingError);
    EXPECT_EQ(m.last_cause().kind, FaultKind::kFtTimeout);

    // In Fault, nothing but stop/stopped/estop/reset/fault is accepted; start is refused.
    GuardInputs any{true, true, true, false, false};
    for (const EventId e : {EventId::kLoad, EventId::kStart, EventId::kResume, EventId::kPhaseDone}) {
      EXPECT_FALSE(m.step(Event::of(e), any).accepted()) << to_string(e);
    }
  }
}

TEST(StateMachineFaults, FaultStopThenHoldThenReset) {
  MachineContext ctx;
  ctx.job_loaded = true;
  StateMachine m(State::kWeld, ctx);
  EXPECT_EQ(m.step(Event::fault_of(make_fault(FaultKind::kContactForce, 9)), GuardInputs{}).action,
            Action::kFaultStop);
  EXPECT_EQ(m.step(Event::of(EventId::kStopped), GuardInputs{}).action, Action::kDisableDrives);
  EXPECT_EQ(m.state(), State::kFault);
  // Not cleared yet: reset refused, cause kept.
  EXPECT_FALSE(m.step(Event::of(EventId::kReset), GuardInputs{}).accepted());
  EXPECT_TRUE(m.context().fault_latched);
  GuardInputs cleared;
  cleared.cause_cleared = true;
  const Transition t = m.step(Event::of(EventId::kReset), cleared);
  EXPECT_EQ(t.action, Action::kClearFault);
  EXPECT_EQ(m.state(), State::kJobLoaded);
  EXPECT_FALSE(m.context().fault_latched);
  EXPECT_FALSE(m.latched_cause().present());
  // The next fault latches afresh.
  m.step(Event::fault_of(make_fault(FaultKind::kJointSpeed, 20)), GuardInputs{});
  EXPECT_EQ(m.latched_cause().kind, FaultKind::kJointSpeed);
}

TEST(StateMachineFaults, EnableTimeoutAndCauselessEventsStillNameACause) {
  MachineContext ctx;
  ctx.job_loaded = true;
  StateMachine m(State::kEnabling, ctx);
  EXPECT_EQ(m.step(Event::of(EventId::kEnableTimeout), GuardInputs{}).action, Action::kFaultDisable);
  EXPECT_EQ(m.state(), State::kFault);
  EXPECT_EQ(m.latched_cause().kind, FaultKind::kEnableTimeout);

  StateMachine e(State::kIdle);
  e.step(Event::of(EventId::kEstop), GuardInputs{});
  EXPECT_EQ(e.latched_cause().kind, FaultKind::kEstopCommand);

  StateMachine f(State::kIdle);
  f.step(Event::of(EventId::kFault), GuardInputs{});
  EXPECT_EQ(f.latched_cause().kind, FaultKind::kSoftware);
}

TEST(StateMachineEStop, EStopFromEveryStateAndOnlyResetLeavesIt) {
  const FaultCause c = make_fault(FaultKind::kCollision, 77, 1);
  for (int s = 0; s < kStateCount; ++s) {
    const auto state = static_cast<State>(s);
    SCOPED_TRACE(to_string(state));
    MachineContext ctx;
    ctx.job_loaded = state != State::kBoot && state != State::kIdle;
    StateMachine m(state, ctx);
    const Transition t = m.step(Event::for_cause(c), GuardInputs{});
    ASSERT_TRUE(t.accepted());
    EXPECT_EQ(t.event, EventId::kEstop);
    EXPECT_EQ(t.action, Action::kEmergencyStop);
    EXPECT_EQ(m.state(), State::kEstop);
    EXPECT_EQ(m.latched_cause().kind, FaultKind::kCollision);

    // Every event but reset/estop_released keeps EStop (stop, fault, estop are self-rows).
    GuardInputs any{true, true, true, false, false};
    for (int e = 0; e < kEventCount; ++e) {
      const auto ev = static_cast<EventId>(e);
      if (ev == EventId::kReset || ev == EventId::kEstopReleased) continue;
      m.step(Event::of(ev), any);
      EXPECT_EQ(m.state(), State::kEstop) << to_string(ev);
    }
    // Released: still latched, now Fault; reset with the cause cleared.
    EXPECT_TRUE(m.step(Event::of(EventId::kEstopReleased), any).accepted());
    EXPECT_EQ(m.state(), State::kFault);
    EXPECT_TRUE(m.context().fault_latched);
    any.cause_cleared = true;
    EXPECT_TRUE(m.step(Event::of(EventId::kReset), any).accepted());
    EXPECT_EQ(m.state(), ctx.job_loaded ? State::kJobLoaded : State::kIdle);
  }
}

TEST(StateMachineEvents, ForCauseFollowsTheReaction) {
  EXPECT_EQ(Event::for_cause(make_fault(FaultKind::kEstopInput, 1)).id, EventId::kEstop);
  EXPECT_EQ(Event::for_cause(make_fault(FaultKind::kCollision, 1)).id, EventId::kEstop);
  EXPECT_EQ(Event::for_cause(make_fault(FaultKind::kDriveTimeout, 1)).id, EventId::kEstop);
  EXPECT_EQ(Event::for_cause(make_fault(FaultKind::kFollowingError, 1)).id, EventId::kFault);
  EXPECT_EQ(Event::for_cause(make_fault(FaultKind::kFtTimeout, 1)).id, EventId::kFault);
  EXPECT_EQ(Event::for_cause(make_fault(FaultKind::kJointPosition, 1)).cause.kind, FaultKind::kJointPosition);
}

TEST(StateMachinePrint, OneLinePerRow) {
  const std::size_t need = print_state_machine(nullptr, 0);
  std::vector<char> buf(need + 1);
  EXPECT_EQ(print_state_machine(buf.data(), buf.size()), need);
  const std::string text(buf.data());
  EXPECT_EQ(text.size(), need);
  std::istringstream lines(text);
  std::string line;
  std::size_t i = 0;
  while (std::getline(lines, line)) {
    ASSERT_LT(i, kTransitionCount);
    EXPECT_EQ(line, row_text(i));
    const TransitionRow& r = kTransitionTable[i];
    EXPECT_EQ(line.rfind(std::string(to_string(r.from)) + " --" + to_string(r.event), 0), 0u) << line;
    EXPECT_NE(line.find(std::string("--> ") + to_string(r.to)), std::string::npos) << line;
    ++i;
  }
  EXPECT_EQ(i, kTransitionCount);
  EXPECT_NE(text.find("Idle --load[job_valid]--> JobLoaded / activate_job\n"), std::string::npos);
  EXPECT_NE(text.find("Boot --boot_done--> Idle\n"), std::string::npos);
  EXPECT_NE(text.find("Paused --resume[paused_in_weld]--> Weld / resume_phase\n"), std::string::npos);
  EXPECT_NE(text.find("Weld --estop--> EStop / emergency_stop\n"), std::string::npos);
}

TEST(StateMachinePrint, TruncatesSafely) {
  const std::size_t need = print_state_machine(nullptr, 0);
  char small[50];
  std::fill(std::begin(small), std::end(small), 'x');
  EXPECT_EQ(print_state_machine(small, sizeof small), need);
  EXPECT_EQ(small[sizeof small - 1], '\0');
  EXPECT_EQ(std::string(small), std::string("Boot --boot_done--> Idle\nIdle --load[job_valid]--> JobLoaded / activate_job\n")
                                    .substr(0, sizeof small - 1));
}

TEST(StateMachineNames, EveryNameIsDistinctAndKnown) {
  std::set<std::string> states, events, guards, actions;
  for (int i = 0; i < kStateCount; ++i) states.insert(to_string(static_cast<State>(i)));
  for (int i = 0; i < kEventCount; ++i) events.insert(to_string(static_cast<EventId>(i)));
  for (int i = 0; i < kGuardCount; ++i) guards.insert(to_string(static_cast<Guard>(i)));
  for (int i = 0; i < kActionCount; ++i) actions.insert(to_string(static_cast<Action>(i)));
  EXPECT_EQ(states.size(), static_cast<std::size_t>(kStateCount));
  EXPECT_EQ(events.size(), static_cast<std::size_t>(kEventCount));
  EXPECT_EQ(guards.size(), static_cast<std::size_t>(kGuardCount));
  EXPECT_EQ(actions.size(), static_cast<std::size_t>(kActionCount));
  for (const auto* set : {&states, &events, &guards, &actions}) EXPECT_EQ(set->count("?"), 0u);
  EXPECT_EQ(std::string(to_string(State::kJobLoaded)), "JobLoaded");
  EXPECT_EQ(std::string(to_string(State::kEstop)), "EStop");
  // Every state, event, guard and action appears in the table at least once.
  std::set<int> s_used, e_used, g_used, a_used;
  for (const TransitionRow& r : kTransitionTable) {
    s_used.insert(static_cast<int>(r.from));
    s_used.insert(static_cast<int>(r.to));
    e_used.insert(static_cast<int>(r.event));
    g_used.insert(static_cast<int>(r.guard));
    a_used.insert(static_cast<int>(r.action));
  }
  EXPECT_EQ(s_used.size(), static_cast<std::size_t>(kStateCount));
  EXPECT_EQ(e_used.size(), static_cast<std::size_t>(kEventCount));
  EXPECT_EQ(g_used.size(), static_cast<std::size_t>(kGuardCount));
  EXPECT_EQ(a_used.size(), static_cast<std::size_t>(kActionCount));
}

TEST(StateMachineAlloc, StepAndEvaluateDoNotAllocate) {
  StateMachine m;
  GuardInputs in{true, true, true, false, true};
  const FaultCause c = make_fault(FaultKind::kFollowingError, 5, 0, 1, kNoIndex, 0.02, 0.01);
  long accepted = 0;
  test::AllocCounter counter;
  for (int round = 0; round < 100; ++round) {
    for (int e = 0; e < kEventCount; ++e) {
      const Event ev = static_cast<EventId>(e) == EventId::kFault ? Event::fault_of(c) : Event::of(static_cast<EventId>(e));
      accepted += m.step(ev, in).accepted() ? 1 : 0;
    }
    for (std::size_t i = 0; i < kTransitionCount; ++i) {
      const TransitionRow& r = kTransitionTable[i];
      accepted += evaluate(r.from, m.context(), r.event, in).accepted() ? 1 : 0;
    }
  }
  const long allocations = counter.count();
  counter.disarm();
  EXPECT_EQ(allocations, 0);
  EXPECT_GT(accepted, 0);
}

}  // namespace
}  // namespace coweld::fw
