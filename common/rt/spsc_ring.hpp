#pragma once
// Single-producer / single-consumer ring of fixed capacity (a power of two), lock-free and
// wait-free on both sides: one thread calls try_push, one other thread calls try_pop. Full and
// empty are reported, never waited on, so the real-time side decides what a full ring means
// (telemetry: drop and count; commands: reject and report). No allocation: the storage is
// inside the object, so place it in static or start-up memory.
//
// Indices grow without bound (64-bit, no wrap in practice); the slot is index & (N - 1).
// The producer publishes a slot with a release store of `head_`, the consumer frees it with a
// release store of `tail_`; each side caches the other's index to keep cache traffic low.

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <new>
#include <type_traits>

namespace coweld {

inline constexpr std::size_t kCacheLine = 64;

template <typename T, std::size_t N>
class SpscRing {
  static_assert(N >= 2 && (N & (N - 1)) == 0, "capacity must be a power of two");
  static_assert(std::is_trivially_copyable_v<T>, "ring elements are copied as plain data");

 public:
  static constexpr std::size_t capacity() noexcept { return N; }

  /// Producer side. False when full (nothing written).
  bool try_push(const T& value) noexcept {
    const std::uint64_t head = head_.load(std::memory_order_relaxed);
    if (head - tail_cache_ >= N) {
      tail_cache_ = tail_.load(std::memory_order_acquire);
      if (head - tail_cache_ >= N) return false;
    }
    slots_[head & (N - 1)] = value;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  /// Consumer side. False when empty (out untouched).
  bool try_pop(T& out) noexcept {
    const std::uint64_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_cache_) {
      head_cache_ = head_.load(std::memory_order_acquire);
      if (tail == head_cache_) return false;
    }
    out = slots_[tail & (N - 1)];
    tail_.store(tail + 1, std::memory_order_release);
    return true;
  }

  /// Approximate (either side may be moving): for statistics only.
  std::size_t size_approx() const noexcept {
    const std::uint64_t h = head_.load(std::memory_order_acquire);
    const std::uint64_t t = tail_.load(std::memory_order_acquire);
    return h >= t ? static_cast<std::size_t>(h - t) : 0;
  }

 private:
  alignas(kCacheLine) std::atomic<std::uint64_t> head_{0};
  std::uint64_t tail_cache_ = 0;  // producer's copy of tail_
  alignas(kCacheLine) std::atomic<std::uint64_t> tail_{0};
  std::uint64_t head_cache_ = 0;  // consumer's copy of head_
  alignas(kCacheLine) std::array<T, N> slots_{};
};

}  // namespace coweld
