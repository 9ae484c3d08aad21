#include "firmware/runtime/executive.hpp"

#include <algorithm>

namespace coweld::fw {

Executive::Executive(board::BoardClock& clock, const ExecutiveConfig& config,
                     CycleFunction fn) noexcept
    : clock_(clock), config_(config), fn_(fn) {}

bool Executive::config_valid() const noexcept {
  return config_.period_ns > 0 && config_.overrun_limit >= 1 && static_cast<bool>(fn_);
}

void Executive::start_at(std::int64_t origin_ns) noexcept {
  origin_ = origin_ns;
  k_ = 0;
  started_ = true;
}

std::uint64_t Executive::first_slot_from(std::int64_t t) const noexcept {
  if (t <= origin_) return 0;
  return static_cast<std::uint64_t>((t - origin_ + config_.period_ns - 1) / config_.period_ns);
}

RunResult Executive::run_cycles(std::uint64_t n) noexcept {
  RunResult result;
  if (!config_valid()) {
    result.status = ExecStatus::kInvalidConfig;
    return result;
  }
  const std::int64_t period = config_.period_ns;
  if (!started_) {
    start_at(clock_.now_ns() + period);
  } else {
    const std::int64_t now = clock_.now_ns();
    if (next_due_ns() < now) {
      k_ = first_slot_from(now);
      ++resyncs_;
    }
  }

  while (result.executed < n) {
    if (stop_.exchange(false, std::memory_order_acq_rel)) {
      result.status = ExecStatus::kStopped;
      return result;
    }
    const std::int64_t due = next_due_ns();
    clock_.sleep_until_ns(due);
    const std::int64_t wake = clock_.now_ns();

    CycleInfo info;
    info.cycle = k_;
    info.executed = executed_;
    info.period_ns = period;
    info.due_ns = due;
    info.wake_ns = wake;
    info.latency_ns = wake - due;
    info.overrun_streak = stats_.overrun_streak();
    info.fault_latched = fault_.present();
    fn_(info);
    const std::int64_t end = clock_.now_ns();

    // The next slot is the first one due at or after `end`: k + 1 when on time (finishing
    // exactly at the next deadline is on time), later after an overrun: the missed slots are
    // skipped, never run back to back.
    const std::uint64_t from_end = first_slot_from(end);
    const std::uint64_t next = from_end > k_ + 1 ? from_end : k_ + 1;
    const bool overrun = next > k_ + 1;
    const std::uint64_t skipped = next - k_ - 1;
    stats_.record(wake - due, end - wake, overrun, skipped);
    // Missed slots, in a row of overruns or in one long one (a stall, a clock step): either
    // way the drives went that many periods without a setpoint.
    const std::uint64_t missed = std::max<std::uint64_t>(stats_.overrun_streak(), skipped);
    if (overrun && !fault_.present() && missed >= config_.overrun_limit) {
      fault_ = make_fault(FaultKind::kCycleOverrun, k_, kNoIndex, kNoIndex, kNoIndex,
                          static_cast<double>(missed), static_cast<double>(config_.overrun_limit));
    }
    k_ = next;
    ++executed_;
    ++result.executed;
  }
  result.status = status();
  return result;
}

}  // namespace coweld::fw
