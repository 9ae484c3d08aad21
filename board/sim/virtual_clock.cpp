#include "board/sim/virtual_clock.hpp"

namespace coweld::sim {

void VirtualClock::sleep_until_ns(std::int64_t t) noexcept {
  ++sleeps_;
  if (t > now_) now_ = t;
  std::int64_t extra = one_shot_ns_;
  one_shot_ns_ = 0;
  if (noise_.max_jitter_ns > 0) {
    // Modulo bias is at most max/2^64: irrelevant for a test noise source.
    extra += static_cast<std::int64_t>(next_random() %
                                       (static_cast<std::uint64_t>(noise_.max_jitter_ns) + 1));
  }
  if (noise_.late_probability > 0.0 && noise_.late_ns > 0 &&
      next_unit() < noise_.late_probability) {
    extra += noise_.late_ns;
  }
  now_ += extra;
  injected_ns_ += extra;
}

void VirtualClock::advance_ns(std::int64_t dt) noexcept {
  if (dt > 0) now_ += dt;
}

void VirtualClock::set_noise(const VirtualClockNoise& noise) noexcept {
  noise_ = noise;
  rng_state_ = noise.seed;
}

std::uint64_t VirtualClock::next_random() noexcept {
  // splitmix64 (Steele, Lea, Flood 2014): tiny state, full period, good enough for tests.
  std::uint64_t z = (rng_state_ += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

double VirtualClock::next_unit() noexcept {
  return static_cast<double>(next_random() >> 11) * 0x1.0p-53;
}

}  // namespace coweld::sim
