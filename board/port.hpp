#pragma once
// The board port for time: the only way the firmware reads the clock or waits. A board
// implements it (board/linux: CLOCK_MONOTONIC + clock_nanosleep; board/sim: a virtual clock
// for faster-than-real-time runs); the firmware never calls the OS clock itself, so the same
// executive runs on hardware and in simulation.
//
// Time is a monotonic count of nanoseconds since an arbitrary, board-defined origin (signed
// 64-bit: ~292 years, no wrap in practice). It never goes backwards and is not wall time.
// Both calls are on the RT path: noexcept, no allocation, no locks.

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

}  // namespace coweld::board
