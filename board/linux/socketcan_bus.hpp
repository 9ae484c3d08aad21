#pragma once
// SocketCAN port of the CAN bus (AF_CAN, CAN_RAW): non-blocking raw socket bound to one
// interface, kernel receive filters for exactly the COB-IDs the master consumes from its
// nodes (TPDO1, EMCY, SDO reply, heartbeat), and controller error frames
// (CAN_RAW_ERR_FILTER: bus-off, error-passive, no ACK, ...) delivered as CanFrame::error.
// open() is the start-up call; send() and receive() are the real-time ones (one write /
// read with MSG_DONTWAIT, no allocation).

#include "board/can_bus.hpp"

#include <linux/can.h>

#include <cstddef>
#include <cstdint>
#include <span>

namespace coweld::board {

class SocketCanBus final : public CanBus {
 public:
  static constexpr std::size_t kMaxNodes = 8;
  static constexpr std::size_t kFiltersPerNode = 4;

  SocketCanBus() noexcept = default;
  ~SocketCanBus() override;
  SocketCanBus(const SocketCanBus&) = delete;
  SocketCanBus& operator=(const SocketCanBus&) = delete;

  /// Open `interface` (e.g. "can0", "vcan0") accepting frames from `nodes` (1..127, at most
  /// kMaxNodes). kUnsupported when the kernel has no AF_CAN (EAFNOSUPPORT) or no CAN_RAW;
  /// kInvalid for bad arguments or an unknown interface; see last_errno().
  CanStatus open(const char* interface, std::span<const std::uint8_t> nodes) noexcept;
  void close() noexcept;
  bool is_open() const noexcept { return fd_ >= 0; }

  CanStatus send(const CanFrame& frame) noexcept override;
  CanStatus receive(CanFrame& out) noexcept override;

  int last_errno() const noexcept { return last_errno_; }

 private:
  int fd_ = -1;
  int last_errno_ = 0;
};

namespace socketcan {
/// The receive filters for `nodes`: per node exact-match TPDO1, EMCY, SDO reply and
/// heartbeat (standard ids only: the mask includes the EFF and RTR flags). Returns the
/// number written (0 when `out` is too small or a node is invalid).
std::size_t make_filters(std::span<const std::uint8_t> nodes, std::span<can_filter> out) noexcept;
/// Conversions between the kernel's struct can_frame and ours. from_kernel returns false
/// for frames we do not carry (extended or remote).
bool from_kernel(const can_frame& in, CanFrame& out) noexcept;
void to_kernel(const CanFrame& in, can_frame& out) noexcept;
}  // namespace socketcan

}  // namespace coweld::board
