#pragma once
// The job store (RT-safe; only a validated job ever runs): two job buffers of fixed capacity,
// allocated once at start-up. One is active (the RT thread reads it), the other is staging
// (the comms thread assembles and validates an upload in it). A validated job replaces the
// active one by an atomic swap on the RT thread, at a cycle boundary, only when the state
// machine accepts the load: a bad or refused upload never touches the job that runs.
//
// Ownership protocol (single writer per field):
//   comms: staging_slot() -> fill buffer(slot) -> open its JobView -> stage(slot, view) ->
//          post Command{load, slot} through the command ring;
//   RT:    on load: activate(slot) (when the machine accepts) or refuse(slot); either way the
//          pending flag is cleared, and the comms thread may reuse the staging slot.
// The comms thread never writes a slot that is active or while a load is pending, so the RT
// thread never reads bytes that change. The view is handed over with release/acquire on the
// pending flag.

#include "common/job/job_view.hpp"

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>

namespace coweld::fw {

inline constexpr std::uint8_t kNoSlot = 0xFF;

class JobStore {
 public:
  /// Start-up: allocates two buffers of `capacity` bytes (zeroed, so mlockall'd pages are
  /// touched now rather than on the first upload). The configuration checks the capacity; a
  /// store of capacity 0 holds no job (every stage() fails).
  explicit JobStore(std::size_t capacity);

  std::size_t capacity() const noexcept { return capacity_; }

  // ---- comms thread ----
  /// The slot the comms thread may fill now, or kNoSlot while a load is pending.
  std::uint8_t staging_slot() const noexcept;
  std::span<std::uint8_t> buffer(std::uint8_t slot) noexcept;
  /// Hands a validated view of buffer(slot) over; the caller then posts the load command.
  /// False when slot is not the staging slot or the view does not point into its buffer.
  bool stage(std::uint8_t slot, const JobView& view) noexcept;
  bool load_pending() const noexcept { return pending_.load(std::memory_order_acquire); }

  // ---- RT thread ----
  /// The staged view for a load command of `slot` (nullptr when slot was not staged).
  const JobView* staged(std::uint8_t slot) const noexcept;
  /// Makes slot the active job (atomic swap) and ends the pending load.
  bool activate(std::uint8_t slot) noexcept;
  /// Ends the pending load without activating (the machine refused it); the active job stays.
  void refuse(std::uint8_t slot) noexcept;
  const JobView* active() const noexcept;
  std::uint8_t active_slot() const noexcept { return active_.load(std::memory_order_acquire); }
  std::uint64_t generation() const noexcept { return generation_.load(std::memory_order_acquire); }

 private:
  std::size_t capacity_;
  std::array<std::unique_ptr<std::uint8_t[]>, 2> buffers_;
  std::array<JobView, 2> views_{};
  std::atomic<std::uint8_t> active_{kNoSlot};
  std::atomic<std::uint8_t> staged_{kNoSlot};
  std::atomic<bool> pending_{false};
  std::atomic<std::uint64_t> generation_{0};
};

}  // namespace coweld::fw
