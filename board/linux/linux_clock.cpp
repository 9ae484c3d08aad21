#include "board/linux/linux_clock.hpp"

#include <cerrno>
#include <ctime>

namespace coweld::board {

namespace {
constexpr std::int64_t kNsPerS = 1'000'000'000;
}

std::int64_t LinuxClock::now_ns() noexcept {
  timespec ts{};
  // CLOCK_MONOTONIC cannot fail with a valid pointer; the zero default covers the impossible.
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * kNsPerS + static_cast<std::int64_t>(ts.tv_nsec);
}

void LinuxClock::sleep_until_ns(std::int64_t t) noexcept {
  if (t < 0) t = 0;
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t / kNsPerS);
  ts.tv_nsec = static_cast<long>(t % kNsPerS);
  // clock_nanosleep returns the error number (it does not set errno). With TIMER_ABSTIME a
  // retry after EINTR waits for the same instant, so signals cannot stretch the cycle.
  int rc = 0;
  do {
    rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
  } while (rc == EINTR);
}

}  // namespace coweld::board
