#pragma once
// "Latest value" channel between one writer and one reader thread: the writer never waits and
// never overwrites what the reader holds; the reader always gets the newest complete value.
// Three slots: the writer fills its back slot and swaps it with the middle slot atomically;
// the reader swaps the middle slot with its front slot when the middle one is new. A slot
// index plus a "fresh" bit live in one atomic byte. Lock-free, allocation-free.

#include <array>
#include <atomic>
#include <cstdint>
#include <type_traits>

namespace coweld {

template <typename T>
class TripleBuffer {
  static_assert(std::is_trivially_copyable_v<T>, "values are copied as plain data");

 public:
  /// Writer side: publish a new value.
  void write(const T& value) noexcept {
    slots_[back_] = value;
    const std::uint8_t prev = middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh), std::memory_order_acq_rel);
    back_ = prev & kIndex;
  }

  /// Reader side: true and the newest value when something new was written since the last
  /// read; false (out untouched) otherwise.
  bool read(T& out) noexcept {
    if ((middle_.load(std::memory_order_relaxed) & kFresh) == 0) return false;
    const std::uint8_t prev = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = prev & kIndex;
    out = slots_[front_];
    return true;
  }

 private:
  static constexpr std::uint8_t kIndex = 0x3;
  static constexpr std::uint8_t kFresh = 0x4;
  std::array<T, 3> slots_{};
  std::uint8_t back_ = 0;                 // writer's slot
  std::atomic<std::uint8_t> middle_{1};   // shared slot (+ fresh bit)
  std::uint8_t front_ = 2;                // reader's slot
};

}  // namespace coweld
