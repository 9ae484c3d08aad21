#pragma once
// The cyclic executive (the RT thread's loop): runs one cycle function at a fixed period on
// a board clock, on absolute time. Cycle k (k = 0, 1, ...) is due at origin + k * period,
// never "now + period", so latency and compute time never accumulate into drift.
//
// Per cycle: sleep_until(due) -> wake = now -> cycle function -> end = now.
//   latency = wake - due, compute = end - wake (both recorded in CycleStats).
//   Overrun: the cycle finished after the next deadline (end > due + period). That covers
//   a compute time beyond the period and a wake-up past the next deadline alike, and also a
//   late wake plus a long compute that together miss the next slot.
// Overrun policy (explicit, never silently absorbed):
//   - counted (stats().overruns()), and the missed slots are skipped and counted
//     (stats().skipped_cycles()): the next cycle is the first grid slot due at or after `end`, so a
//     late controller never runs a burst of catch-up cycles;
//   - overrun_limit overruns in a row, or one overrun that skips overrun_limit slots (a
//     stall, a step of the clock), latch a fault: status() == ExecStatus::kFault and
//     fault() = FaultCause{cycle_overrun, measured = the streak or the skipped slots, whichever
//     is larger, limit = overrun_limit, cycle = grid index of the cycle that completed it}.
//     The executive keeps cycling after the fault: the cycle function must still run to
//     command the E-stop (reaction_for(cycle_overrun) == estop). clear_fault() unlatches it
//     (reset command).
//
// Threads: run_cycles()/run() and everything else belong to the RT thread; only
// request_stop() may be called from another thread (an atomic flag, checked before each
// sleep). stats() is read by the RT thread or after run_cycles() returned; a concurrent
// reader needs a copy published through a triple buffer (not done here).
// RT path: noexcept, no allocation, no locks.

#include "board/port.hpp"
#include "firmware/runtime/cycle_stats.hpp"
#include "common/link/fault.hpp"

#include <atomic>
#include <cstdint>
#include <limits>

namespace coweld::fw {

/// What the cycle function learns about its cycle.
struct CycleInfo {
  std::uint64_t cycle = 0;       // grid index k (skipped slots are not run, so k may jump)
  std::uint64_t executed = 0;    // cycles run before this one
  std::int64_t period_ns = 0;
  std::int64_t due_ns = 0;       // origin + k * period
  std::int64_t wake_ns = 0;      // clock at wake-up
  std::int64_t latency_ns = 0;   // wake_ns - due_ns
  std::uint32_t overrun_streak = 0;  // overruns in a row up to the previous cycle
  bool fault_latched = false;        // the executive's overrun fault is latched
};

/// A non-owning, non-allocating callable: a plain function pointer plus a context pointer.
class CycleFunction {
 public:
  using Fn = void (*)(void* context, const CycleInfo& info) noexcept;

  constexpr CycleFunction() noexcept = default;
  constexpr CycleFunction(Fn fn, void* context) noexcept : fn_(fn), context_(context) {}

  /// Binds an object with `void operator()(const CycleInfo&) noexcept`; it must outlive
  /// the executive's use of it.
  template <typename T>
  static CycleFunction bind(T& object) noexcept {
    return CycleFunction(
        [](void* c, const CycleInfo& info) noexcept { (*static_cast<T*>(c))(info); }, &object);
  }

  explicit operator bool() const noexcept { return fn_ != nullptr; }
  void operator()(const CycleInfo& info) const noexcept {
    if (fn_ != nullptr) fn_(context_, info);
  }

 private:
  Fn fn_ = nullptr;
  void* context_ = nullptr;
};

struct ExecutiveConfig {
  std::int64_t period_ns = 4'000'000;  // 2, 4 and 5 ms are the intended periods
  std::uint32_t overrun_limit = 3;     // this many overruns in a row, or slots skipped by one, -> fault (>= 1)
};

enum class ExecStatus : std::uint8_t {
  kOk = 0,
  kStopped,         // run returned early on request_stop()
  kFault,           // the overrun fault is latched (cycles kept running)
  kInvalidConfig,  // period <= 0, overrun_limit == 0 or no cycle function: nothing ran
};

constexpr const char* to_string(ExecStatus s) noexcept {
  switch (s) {
    case ExecStatus::kOk: return "ok";
    case ExecStatus::kStopped: return "stopped";
    case ExecStatus::kFault: return "fault";
    case ExecStatus::kInvalidConfig: return "invalid config";
  }
  return "?";
}

struct RunResult {
  ExecStatus status = ExecStatus::kOk;
  std::uint64_t executed = 0;  // cycles run by this call
};

class Executive {
 public:
  Executive(board::BoardClock& clock, const ExecutiveConfig& config, CycleFunction fn) noexcept;

  /// Puts the grid origin at `origin_ns` (cycle 0 is due then). Optional: without it the
  /// first run uses origin = now + period. Resets the cycle index, not the statistics.
  void start_at(std::int64_t origin_ns) noexcept;

  /// Runs up to n cycles (n executed cycles; skipped slots do not count). Returns early with
  /// `stopped` when request_stop() was called (the request is consumed). status is `fault`
  /// when the overrun fault is latched at return, else ok. A later call continues the same
  /// grid; if its next slot is already past (time spent outside run_cycles), it re-aligns to
  /// the next slot at or after now and counts a resync, not an overrun: that gap was not a cycle.
  RunResult run_cycles(std::uint64_t n) noexcept;
  /// Runs until request_stop().
  RunResult run() noexcept { return run_cycles(std::numeric_limits<std::uint64_t>::max()); }

  /// Any thread. The running loop returns before its next sleep.
  void request_stop() noexcept { stop_.store(true, std::memory_order_release); }

  ExecStatus status() const noexcept {
    return fault_.present() ? ExecStatus::kFault : ExecStatus::kOk;
  }
  const FaultCause& fault() const noexcept { return fault_; }
  void clear_fault() noexcept { fault_ = FaultCause{}; }

  const CycleStats& stats() const noexcept { return stats_; }
  void reset_stats() noexcept { stats_.reset(); }
  const ExecutiveConfig& config() const noexcept { return config_; }
  /// Grid index and due time of the next cycle.
  std::uint64_t next_cycle() const noexcept { return k_; }
  std::int64_t next_due_ns() const noexcept {
    return origin_ + static_cast<std::int64_t>(k_) * config_.period_ns;
  }
  std::uint64_t resyncs() const noexcept { return resyncs_; }

 private:
  bool config_valid() const noexcept;
  /// Smallest grid index whose due time is at or after t.
  std::uint64_t first_slot_from(std::int64_t t) const noexcept;

  board::BoardClock& clock_;
  ExecutiveConfig config_;
  CycleFunction fn_;
  CycleStats stats_;
  FaultCause fault_{};
  std::atomic<bool> stop_{false};
  std::int64_t origin_ = 0;
  std::uint64_t k_ = 0;
  std::uint64_t executed_ = 0;
  std::uint64_t resyncs_ = 0;
  bool started_ = false;
};

}  // namespace coweld::fw
