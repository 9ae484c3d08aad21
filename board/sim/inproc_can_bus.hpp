#pragma once
// In-process CAN bus: two ends joined by one lock-free SPSC ring per direction, fixed
// capacity, no allocation. One thread may use each end (the master's RT thread on one, the
// simulated drives on the other), or both ends from one thread in tests. A full ring drops
// the frame and send() says kFull, as a CAN controller's full transmit queue would.
// Unlike a real bus it is point to point: all drives of a robot share the device end.

#include "board/can_bus.hpp"
#include "common/rt/spsc_ring.hpp"

#include <atomic>
#include <cstddef>
#include <cstdint>

namespace coweld::sim {

class InprocCanBus {
 public:
  static constexpr std::size_t kCapacity = 256;  // frames per direction (>= 19 cycles of 6 axes)
  using Ring = SpscRing<CanFrame, kCapacity>;

  class End final : public CanBus {
   public:
    CanStatus send(const CanFrame& frame) noexcept override;
    CanStatus receive(CanFrame& out) noexcept override;
    /// Frames this end could not send because the ring was full (its own thread's counter).
    std::uint64_t dropped() const noexcept { return dropped_; }

   private:
    friend class InprocCanBus;
    End(Ring& tx, Ring& rx) noexcept : tx_(&tx), rx_(&rx) {}
    Ring* tx_;
    Ring* rx_;
    std::uint64_t dropped_ = 0;
  };

  InprocCanBus() noexcept : master_(to_device_, to_master_), device_(to_master_, to_device_) {}
  InprocCanBus(const InprocCanBus&) = delete;
  InprocCanBus& operator=(const InprocCanBus&) = delete;

  End& master() noexcept { return master_; }
  End& device() noexcept { return device_; }

 private:
  Ring to_device_;
  Ring to_master_;
  End master_;
  End device_;
};

}  // namespace coweld::sim
