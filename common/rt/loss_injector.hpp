#pragma once
// Seeded message loss for link tests: drop() says "lose this one" for a fraction of calls.
// Both ends of the link take one (chunks on the way out of the host, acks on the way out of
// the controller, ...). noexcept, allocation-free; the same seed gives the same losses.

#include <cstdint>

namespace coweld {

class LossInjector {
 public:
  /// fraction in [0, 1]: 0 never drops, 1 drops everything.
  explicit LossInjector(double fraction = 0.0, std::uint64_t seed = 1) noexcept
      : threshold_(to_threshold(fraction)), state_(seed) {}

  [[nodiscard]] bool drop() noexcept {
    if (threshold_ == 0) return false;
    const bool lost = next() < threshold_;
    if (lost) ++dropped_;
    return lost;
  }
  [[nodiscard]] std::uint64_t dropped() const noexcept { return dropped_; }
  [[nodiscard]] bool active() const noexcept { return threshold_ != 0; }

 private:
  // Compare the top 53 bits of a uniform 64-bit draw with fraction * 2^53.
  static std::uint64_t to_threshold(double fraction) noexcept {
    if (!(fraction > 0.0)) return 0;
    if (fraction >= 1.0) return std::uint64_t{1} << 53;
    return static_cast<std::uint64_t>(fraction * 9007199254740992.0);
  }
  // splitmix64: tiny, fast and good enough to spread drops evenly.
  std::uint64_t next() noexcept {
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return (z ^ (z >> 31)) >> 11;
  }

  std::uint64_t threshold_ = 0;
  std::uint64_t state_ = 1;
  std::uint64_t dropped_ = 0;
};

}  // namespace coweld
