#pragma once
// A virtual board clock for faster-than-real-time runs: sleep_until_ns() jumps time forward
// to the deadline at once instead of waiting, and the cycle's compute time is whatever the
// simulation says it is (advance_ns()). Tests inject wake-up latency on top:
//  - jitter: every wake-up is late by a uniform random amount in [0, max_jitter_ns];
//  - random late wake-ups: with probability p a wake-up is late by a further late_ns;
//  - one-shot: delay_next_wake_ns(d) makes the next wake-up exactly d late.
// The random draws come from a seeded splitmix64, so a run is reproducible bit for bit on
// any platform (std:: distributions are implementation-defined). Single-threaded: the clock
// belongs to the thread that runs the executive. RT path: noexcept, no allocation.

#include "board/port.hpp"

#include <cstdint>

namespace coweld::sim {

struct VirtualClockNoise {
  std::int64_t max_jitter_ns = 0;  // uniform extra latency per wake-up, [0, max]
  double late_probability = 0.0;   // chance per wake-up of an extra late_ns
  std::int64_t late_ns = 0;
  std::uint64_t seed = 1;
};

class VirtualClock final : public board::BoardClock {
 public:
  explicit VirtualClock(std::int64_t start_ns = 0) noexcept : now_(start_ns) {}

  std::int64_t now_ns() noexcept override { return now_; }

  /// Jumps to max(now, t) plus the injected latency of this wake-up (if any).
  void sleep_until_ns(std::int64_t t) noexcept override;

  /// Simulated compute time: moves time forward by dt (negative dt is ignored).
  void advance_ns(std::int64_t dt) noexcept;

  /// Replaces the noise model and restarts its random sequence from noise.seed.
  void set_noise(const VirtualClockNoise& noise) noexcept;

  /// The next wake-up (only) is late by exactly d ns, on top of any noise.
  void delay_next_wake_ns(std::int64_t d) noexcept { one_shot_ns_ += d > 0 ? d : 0; }

  std::uint64_t sleeps() const noexcept { return sleeps_; }
  /// Total latency injected so far (jitter + late + one-shot), ns.
  std::int64_t injected_ns() const noexcept { return injected_ns_; }

 private:
  std::uint64_t next_random() noexcept;
  double next_unit() noexcept;  // uniform in [0, 1)

  std::int64_t now_;
  VirtualClockNoise noise_{};
  std::uint64_t rng_state_ = 1;
  std::int64_t one_shot_ns_ = 0;
  std::uint64_t sleeps_ = 0;
  std::int64_t injected_ns_ = 0;
};

}  // namespace coweld::sim
