#include "firmware/control/job_store.hpp"

#include <cstring>

namespace coweld::fw {

JobStore::JobStore(std::size_t capacity) : capacity_(capacity) {
  for (auto& b : buffers_) {
    b = std::make_unique<std::uint8_t[]>(capacity);  // value-initialised: every page touched
  }
}

std::uint8_t JobStore::staging_slot() const noexcept {
  if (pending_.load(std::memory_order_acquire)) return kNoSlot;
  const std::uint8_t a = active_.load(std::memory_order_acquire);
  return a == 0 ? 1 : 0;
}

std::span<std::uint8_t> JobStore::buffer(std::uint8_t slot) noexcept {
  if (slot > 1) return {};
  return {buffers_[slot].get(), capacity_};
}

bool JobStore::stage(std::uint8_t slot, const JobView& view) noexcept {
  if (slot != staging_slot() || !view.valid()) return false;
  const auto bytes = view.bytes();
  const std::uint8_t* base = buffers_[slot].get();
  if (bytes.data() < base || bytes.data() + bytes.size() > base + capacity_) return false;
  views_[slot] = view;
  staged_.store(slot, std::memory_order_relaxed);
  pending_.store(true, std::memory_order_release);
  return true;
}

const JobView* JobStore::staged(std::uint8_t slot) const noexcept {
  if (!pending_.load(std::memory_order_acquire)) return nullptr;
  if (slot > 1 || staged_.load(std::memory_order_relaxed) != slot) return nullptr;
  return &views_[slot];
}

bool JobStore::activate(std::uint8_t slot) noexcept {
  if (staged(slot) == nullptr) return false;
  active_.store(slot, std::memory_order_release);
  generation_.fetch_add(1, std::memory_order_acq_rel);
  staged_.store(kNoSlot, std::memory_order_relaxed);
  pending_.store(false, std::memory_order_release);
  return true;
}

void JobStore::refuse(std::uint8_t slot) noexcept {
  if (staged(slot) == nullptr) return;
  staged_.store(kNoSlot, std::memory_order_relaxed);
  pending_.store(false, std::memory_order_release);
}

const JobView* JobStore::active() const noexcept {
  const std::uint8_t a = active_.load(std::memory_order_acquire);
  return a > 1 ? nullptr : &views_[a];
}

}  // namespace coweld::fw
