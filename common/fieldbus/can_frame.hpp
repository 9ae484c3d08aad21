#pragma once
// Classic CAN 2.0A frame as the controller sees it: 11-bit identifier, 0..8 data bytes.
// Extended (29-bit) identifiers and remote frames are not used by CANopen's predefined
// connection set, so the buses drop them on receive instead of carrying flags nobody reads.
// An error frame (reported by the controller, not sent on the wire) reuses `id` for the
// error class bits of <linux/can/error.h> (all below 0x800) and `data` for the details.

#include <array>
#include <cstdint>
#include <span>

namespace coweld {

inline constexpr std::uint16_t kCanMaxId = 0x7FF;
inline constexpr std::uint8_t kCanMaxDlc = 8;

// Error classes carried in CanFrame::id when CanFrame::error is set (SocketCAN's values).
inline constexpr std::uint16_t kCanErrTxTimeout = 0x001;
inline constexpr std::uint16_t kCanErrLostArbitration = 0x002;
inline constexpr std::uint16_t kCanErrController = 0x004;
inline constexpr std::uint16_t kCanErrProtocol = 0x008;
inline constexpr std::uint16_t kCanErrTransceiver = 0x010;
inline constexpr std::uint16_t kCanErrNoAck = 0x020;
inline constexpr std::uint16_t kCanErrBusOff = 0x040;
inline constexpr std::uint16_t kCanErrBusError = 0x080;
inline constexpr std::uint16_t kCanErrRestarted = 0x100;

struct CanFrame {
  std::uint16_t id = 0;  // 11-bit identifier (COB-ID), or error class when `error`
  std::uint8_t dlc = 0;  // 0..8
  bool error = false;    // an error report from the controller, not a data frame
  std::array<std::uint8_t, 8> data{};

  constexpr std::span<const std::uint8_t> payload() const noexcept { return {data.data(), dlc}; }
  friend constexpr bool operator==(const CanFrame& a, const CanFrame& b) noexcept {
    if (a.id != b.id || a.dlc != b.dlc || a.error != b.error) return false;
    for (std::uint8_t i = 0; i < a.dlc && i < 8; ++i)
      if (a.data[i] != b.data[i]) return false;
    return true;  // bytes beyond dlc are not part of the frame
  }
};

/// A frame a bus can transmit: 11-bit id, dlc <= 8, not an error report.
constexpr bool is_sendable(const CanFrame& f) noexcept {
  return !f.error && f.id <= kCanMaxId && f.dlc <= kCanMaxDlc;
}

/// Data frame from a payload (truncated to 8 bytes: callers pass at most 8).
constexpr CanFrame make_can_frame(std::uint16_t id, std::span<const std::uint8_t> bytes) noexcept {
  CanFrame f;
  f.id = id;
  f.dlc = static_cast<std::uint8_t>(bytes.size() < 8 ? bytes.size() : 8);
  for (std::uint8_t i = 0; i < f.dlc; ++i) f.data[i] = bytes[i];
  return f;
}

}  // namespace coweld
