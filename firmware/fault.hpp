#pragma once
// The cause of a fault or E-stop, as the RT path records it: plain data, no strings, so it can
// be copied through lock-free queues and latched by the state machine. Text is made on the
// comms side by format_fault() (safety_supervisor.hpp).
//
// Indices are 0-based here (robot 0 is the cell's "robot1", axis 0 is J1); format_fault()
// prints them 1-based so the text matches the cell file's robot names and the J numbering.

#include <cstdint>

namespace coweld::fw {

inline constexpr std::int16_t kNoIndex = -1;  // the cause does not concern a robot/axis/sensor

enum class FaultKind : std::uint8_t {
  none = 0,
  // EStop class: the robots cannot be trusted to follow a controlled stop.
  estop_input,     // E-stop circuit open (measured 1, limit 0)
  estop_command,   // E-stop command from the host
  collision,       // a robot's collision sensor tripped (robot)
  drive_timeout,   // no fresh feedback from a drive for too many cycles (robot, axis; cycles)
  cycle_overrun,   // too many consecutive cycle overruns (measured streak, limit)
  // Fault class: controlled stop along the path where the robots can still move, then hold.
  drive_fault,     // a drive reports a fault (robot, axis; measured = CiA 402 error code)
  enable_timeout,  // CiA 402 power-up did not finish in time (robot, axis if known)
  ft_timeout,      // no fresh F/T sample for too many cycles (sensor, robot; cycles)
  joint_position,  // measured joint outside its limits plus margin (robot, axis; rad)
  joint_speed,     // joint speed from consecutive measured positions too high (rad/s)
  following_error, // |commanded - measured| above the window (robot, axis; rad)
  contact_force,   // |measured wrench| of a sensor above the absolute limit (N, N m)
  internal_force_error,  // |h_Ir - h_Id| of a transfer robot above the limit (N, N m)
  external_force_error,  // |h_Er - h_Ed| at the object above the limit (N, N m)
  software,        // an internal invariant broke (e.g. job store inconsistent)
};

inline constexpr int kFaultKindCount = static_cast<int>(FaultKind::software) + 1;

/// What the cell does about a fault of this kind. The executive posts Event estop for
/// Reaction::estop and Event fault for Reaction::fault (see state_machine.hpp).
enum class Reaction : std::uint8_t {
  none = 0,
  estop,  // EStop state: drives quick-stop and power off (STO), arc off, now
  fault,  // Fault state: from a moving state a controlled stop along the path, then hold
};

/// E-stop input and collision sensor: an emergency. Drive timeout and repeated overruns are
/// EStop class too: with a drive that no longer answers, or a controller that misses its
/// deadlines, a controlled stop of the closed chain cannot be guaranteed (the lost drive
/// runs its own CiA 402 communication-loss reaction). Everything else: Fault.
constexpr Reaction reaction_for(FaultKind k) noexcept {
  switch (k) {
    case FaultKind::none: return Reaction::none;
    case FaultKind::estop_input:
    case FaultKind::estop_command:
    case FaultKind::collision:
    case FaultKind::drive_timeout:
    case FaultKind::cycle_overrun: return Reaction::estop;
    case FaultKind::drive_fault:
    case FaultKind::enable_timeout:
    case FaultKind::ft_timeout:
    case FaultKind::joint_position:
    case FaultKind::joint_speed:
    case FaultKind::following_error:
    case FaultKind::contact_force:
    case FaultKind::internal_force_error:
    case FaultKind::external_force_error:
    case FaultKind::software: return Reaction::fault;
  }
  return Reaction::fault;  // an out-of-range value is treated as a fault, never ignored
}

constexpr const char* to_string(FaultKind k) noexcept {
  switch (k) {
    case FaultKind::none: return "none";
    case FaultKind::estop_input: return "E-stop input";
    case FaultKind::estop_command: return "E-stop command";
    case FaultKind::collision: return "collision sensor";
    case FaultKind::drive_timeout: return "drive timeout";
    case FaultKind::cycle_overrun: return "cycle overrun";
    case FaultKind::drive_fault: return "drive fault";
    case FaultKind::enable_timeout: return "drive enable timeout";
    case FaultKind::ft_timeout: return "F/T sensor timeout";
    case FaultKind::joint_position: return "joint position limit";
    case FaultKind::joint_speed: return "joint speed limit";
    case FaultKind::following_error: return "following error";
    case FaultKind::contact_force: return "contact force limit";
    case FaultKind::internal_force_error: return "internal force error";
    case FaultKind::external_force_error: return "external force error";
    case FaultKind::software: return "software fault";
  }
  return "?";
}

constexpr const char* to_string(Reaction r) noexcept {
  switch (r) {
    case Reaction::none: return "none";
    case Reaction::estop: return "estop";
    case Reaction::fault: return "fault";
  }
  return "?";
}

/// One fault cause. `measured` and `limit` are in SI units of the kind (rad, rad/s, N or N m
/// by wrench axis 0-2 / 3-5, cycles); for the binary inputs measured = 1, limit = 0.
struct FaultCause {
  FaultKind kind = FaultKind::none;
  std::int16_t robot = kNoIndex;
  std::int16_t axis = kNoIndex;    // joint 0..5, or wrench axis 0..5 = fx fy fz mx my mz
  std::int16_t sensor = kNoIndex;  // F/T sensor index
  double measured = 0.0;
  double limit = 0.0;
  std::uint64_t cycle = 0;

  constexpr bool present() const noexcept { return kind != FaultKind::none; }
};

constexpr FaultCause make_fault(FaultKind kind, std::uint64_t cycle, std::int16_t robot = kNoIndex,
                                std::int16_t axis = kNoIndex, std::int16_t sensor = kNoIndex,
                                double measured = 0.0, double limit = 0.0) noexcept {
  FaultCause c;
  c.kind = kind;
  c.robot = robot;
  c.axis = axis;
  c.sensor = sensor;
  c.measured = measured;
  c.limit = limit;
  c.cycle = cycle;
  return c;
}

}  // namespace coweld::fw
