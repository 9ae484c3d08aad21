#pragma once
// The controller's states as the link reports them (status_t.state, telemetry): the vocabulary
// the host and the firmware share. The transitions between them are the firmware's
// (firmware/safety/state_machine.hpp).

#include <cstdint>

namespace coweld {

enum class State : std::uint8_t {
  kBoot,
  kIdle,
  kJobLoaded,
  kEnabling,  // CiA 402 power-up of every drive
  kReady,     // drives enabled, holding at the job's first sample
  kApproach,
  kGrasp,     // ramp the internal force
  kWeld,      // closed chain, arc on, force control
  kRelease,   // arc off, ramp the internal force down, open the grippers
  kRetreat,
  kDone,
  kPaused,    // holding position, closed chain kept, force control active
  kStopping,  // controlled stop along the path
  kFault,     // latched, needs reset
  kEstop,     // latched, needs reset
};
inline constexpr int kStateCount = static_cast<int>(State::kEstop) + 1;

constexpr const char* to_string(State s) noexcept {
  switch (s) {
    case State::kBoot: return "Boot";
    case State::kIdle: return "Idle";
    case State::kJobLoaded: return "JobLoaded";
    case State::kEnabling: return "Enabling";
    case State::kReady: return "Ready";
    case State::kApproach: return "Approach";
    case State::kGrasp: return "Grasp";
    case State::kWeld: return "Weld";
    case State::kRelease: return "Release";
    case State::kRetreat: return "Retreat";
    case State::kDone: return "Done";
    case State::kPaused: return "Paused";
    case State::kStopping: return "Stopping";
    case State::kFault: return "Fault";
    case State::kEstop: return "EStop";
  }
  return "?";
}

/// Robots move (or hold a path position with drives on) in these states.
constexpr bool is_moving(State s) noexcept {
  switch (s) {
    case State::kApproach:
    case State::kGrasp:
    case State::kWeld:
    case State::kRelease:
    case State::kRetreat:
    case State::kPaused:
    case State::kStopping: return true;
    default: return false;
  }
}

}  // namespace coweld
