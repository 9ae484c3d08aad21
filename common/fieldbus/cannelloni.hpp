#pragma once
// CAN over UDP in cannelloni's format (github.com/mguentner/cannelloni, doc/udp_format.md,
// version 2): the codec of one datagram, pure functions. firmware/fieldbus/udp_can_bus sends
// and receives it through the board's datagram port.
//
// Datagram: header  version (1) = 2 | op_code (1) = 0 DATA | seq_no (1) | count (2, BE)
//           then per frame  can_id (4, BE, <linux/can.h> flags: EFF 0x80000000,
//           RTR 0x40000000, ERR 0x20000000) | len (1; bit 7 marks CAN FD, then a flags
//           byte follows) | data (len bytes; none for RTR).

#include "common/fieldbus/can_frame.hpp"

#include <cstddef>
#include <cstdint>
#include <span>

namespace coweld::cannelloni {

inline constexpr std::uint8_t kVersion = 2;
inline constexpr std::uint8_t kOpData = 0;
inline constexpr std::size_t kHeaderSize = 5;
inline constexpr std::size_t kFrameBaseSize = 5;  // can_id + len
inline constexpr std::uint32_t kEffFlag = 0x80000000u;
inline constexpr std::uint32_t kRtrFlag = 0x40000000u;
inline constexpr std::uint32_t kErrFlag = 0x20000000u;
inline constexpr std::uint8_t kFdFlag = 0x80;
inline constexpr std::size_t kMaxDatagram = 1500;  // cannelloni's default buffer (an MTU)

/// Encode `frames` into `out`; returns the datagram length, or 0 when it does not fit or a
/// frame is not a valid classic frame. Error frames are encoded with the ERR flag.
std::size_t encode(std::span<const CanFrame> frames, std::uint8_t seq_no,
                   std::span<std::uint8_t> out) noexcept;

enum class DecodeStatus : std::uint8_t { kOk, kTooShort, kWrongVersion, kWrongOpCode, kTruncated };
const char* to_string(DecodeStatus s) noexcept;

struct DecodeResult {
  DecodeStatus status = DecodeStatus::kOk;
  std::uint8_t seq_no = 0;
  std::size_t frames = 0;   // written to out
  std::size_t skipped = 0;  // extended / remote / FD frames, or more than `out` holds
};
/// Decode one datagram. Frames before a truncation are kept (status kTruncated).
DecodeResult decode(std::span<const std::uint8_t> datagram, std::span<CanFrame> out) noexcept;

}  // namespace coweld::cannelloni
