#include "board/sim/inproc_can_bus.hpp"

namespace coweld::sim {

CanStatus InprocCanBus::End::send(const CanFrame& frame) noexcept {
  if (!is_sendable(frame)) return CanStatus::kInvalid;
  if (!tx_->try_push(frame)) {
    ++dropped_;
    return CanStatus::kFull;
  }
  return CanStatus::kOk;
}

CanStatus InprocCanBus::End::receive(CanFrame& out) noexcept {
  return rx_->try_pop(out) ? CanStatus::kOk : CanStatus::kEmpty;
}

}  // namespace coweld::sim
