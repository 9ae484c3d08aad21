#pragma once
// The board port: everything the firmware's real-time core (firmware/runtime, safety,
// fieldbus, control) needs from the board it runs on, and nothing else. The core links no OS
// library, no board and no file system; a board gives it these objects:
//
//   BoardClock   (below)                 monotonic time and the absolute sleep of the cycle
//   BoardIo      (below)                 grippers, fixture, arc, E-stop chain, collision inputs
//   CanBus       (board/can_bus.hpp)     one CAN bus per robot (and one for a CiA 401 module)
//   Datagram     (board/datagram.hpp)    one endpoint per F/T sensor (and per UDP CAN bus)
//
// What a new port (an RTOS board) implements, and how it is proven:
//   1. These four interfaces over its drivers: all calls noexcept, allocation-free, lock-free
//      and non-blocking except BoardClock::sleep_until_ns; open/connect-style calls are
//      start-up only.
//   2. A composition root like firmware/app/fw_runtime.cpp: create the clock, the I/O, a bus
//      and a datagram endpoint per robot, then CellController (configure(), start()) and the
//      Executive, and run it on the RT task at the configured priority.
//   3. What the RT core does not do itself: memory locking and task priority
//      (board/linux/rt_setup.hpp on Linux), the job upload link (firmware/link, LCM; an RTOS
//      port brings its own transport to JobReceiver/CommandVerifier), configuration reading.
// board/null is a complete port without a single OS call (tests/firmware/
// test_rt_core_on_null_board.cpp runs the core on it); board/linux is the PREEMPT_RT one;
// board/sim the simulated cell.
//
// BoardClock: the only way the firmware reads the clock or waits. A board implements it
// (board/linux: CLOCK_MONOTONIC + clock_nanosleep; board/sim: a virtual clock for
// faster-than-real-time runs; board/null: time that moves when the cycle sleeps); the firmware
// never calls the OS clock itself, so the same executive runs on hardware and in simulation.
//
// Time is a monotonic count of nanoseconds since an arbitrary, board-defined origin (signed
// 64-bit: ~292 years, no wrap in practice). It never goes backwards and is not wall time.
// Both calls are on the RT path: noexcept, no allocation, no locks.

#include "common/math/se3.hpp"

#include <cstdint>

namespace coweld::board {

class BoardClock {
 public:
  virtual ~BoardClock() = default;

  /// Current monotonic time, ns.
  virtual std::int64_t now_ns() noexcept = 0;

  /// Blocks until now_ns() >= t (absolute time, ns), then returns; returns at once when t is
  /// already past. Absolute, never relative: a relative sleep would add each cycle's wake-up
  /// latency and compute time to the period and drift. It may wake late (scheduling
  /// latency), never early.
  virtual void sleep_until_ns(std::int64_t t) noexcept = 0;

 protected:
  BoardClock() = default;
  BoardClock(const BoardClock&) = default;
  BoardClock& operator=(const BoardClock&) = default;
};

/// The board port for the cell's discrete I/O: grippers, the workpiece fixture, the welding
/// arc, the E-stop circuit and the robots' collision sensors. A real board maps these to its
/// digital I/O; board/sim to the simulated cell. RT path: noexcept, no allocation, no locks,
/// never blocking (an output is latched and takes effect at the board's next update).
class BoardIo {
 public:
  virtual ~BoardIo() = default;

  /// Called once at the start of every controller cycle, before any input is read: a board
  /// whose I/O lives behind a bus drains it here (inputs of this cycle) and sends the outputs
  /// set during the previous cycle. Boards with memory-mapped or simulated I/O need nothing
  /// (the default does nothing).
  virtual void cycle() noexcept {}
  /// Close (true) or open robot's gripper.
  virtual void set_gripper(int robot, bool closed) noexcept = 0;
  /// Clamp (true) or free the workpiece in its fixture.
  virtual void set_fixture_clamp(bool clamped) noexcept = 0;
  /// Welding arc on or off (the power source's enable).
  virtual void set_arc(bool on) noexcept = 0;
  /// The job starts: it expects the workpiece clamped in the fixture at `t_wo` (world). A real
  /// board checks its part-present input here; the simulated cell puts the part there.
  /// Returns false when no workpiece is present.
  virtual bool workpiece_at_start(const Pose& t_wo) noexcept = 0;
  /// True while the E-stop circuit is open.
  virtual bool estop_input() const noexcept = 0;
  /// Bit r set: robot r's collision sensor has tripped.
  virtual std::uint32_t collision_inputs() const noexcept = 0;

 protected:
  BoardIo() = default;
  BoardIo(const BoardIo&) = default;
  BoardIo& operator=(const BoardIo&) = default;
};

}  // namespace coweld::board
