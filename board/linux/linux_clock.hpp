#pragma once
// The Linux (PREEMPT_RT) board clock: CLOCK_MONOTONIC, and clock_nanosleep on absolute time
// (TIMER_ABSTIME) so a late wake-up never shifts the following deadlines. A signal that
// interrupts the sleep (EINTR) is retried against the same absolute deadline.

#include "board/port.hpp"

#include <cstdint>

namespace coweld::board {

class LinuxClock final : public BoardClock {
 public:
  std::int64_t now_ns() noexcept override;
  void sleep_until_ns(std::int64_t t) noexcept override;
};

}  // namespace coweld::board
