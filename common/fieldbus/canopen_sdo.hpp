#pragma once
// CiA 301 SDO protocol (the parts coweld uses), both ends: the client (the controller's
// CANopen master) and the server (a drive, simulated in board/sim). One SDO channel per node
// on the predefined connection set, 0x600 + node (client -> server) and 0x580 + node (server
// -> client), always 8 data bytes.
//
//   expedited download  client 0x2F/0x2B/0x27/0x23 (1..4 bytes) + index + sub + value
//                       server 0x60 + index + sub
//   expedited upload    client 0x40 + index + sub
//                       server 0x4F/0x4B/0x47/0x43 + index + sub + value (1..4 bytes)
//   segmented upload    server 0x41 + index + sub + total size (u32) to the initiate request,
//                       then per client 0x60/0x70 (toggle bit 4) a segment 0x00..0x1F:
//                       toggle, 7 - n unused bytes (bits 1-3), c = last (bit 0), <= 7 bytes
//   abort               either side 0x80 + index + sub + abort code (u32)
// Values are little-endian. Every function here is noexcept and allocation-free.

#include "common/fieldbus/can_frame.hpp"

#include <cstddef>
#include <cstdint>
#include <optional>

namespace coweld::cia402 {

// ---- Abort codes (CiA 301 table 22) ----------------------------------------------------------
inline constexpr std::uint32_t kAbortToggle = 0x05030000;          // toggle bit not alternated
inline constexpr std::uint32_t kAbortTimeout = 0x05040000;         // SDO protocol timed out
inline constexpr std::uint32_t kAbortCommand = 0x05040001;         // command specifier not valid
inline constexpr std::uint32_t kAbortUnsupported = 0x06010000;     // unsupported access
inline constexpr std::uint32_t kAbortWriteOnly = 0x06010001;       // read of a write-only object
inline constexpr std::uint32_t kAbortReadOnly = 0x06010002;        // write to a read-only object
inline constexpr std::uint32_t kAbortNoObject = 0x06020000;        // object does not exist
inline constexpr std::uint32_t kAbortNotMappable = 0x06040041;     // object cannot be mapped to a PDO
inline constexpr std::uint32_t kAbortPdoLength = 0x06040042;       // mapping exceeds the PDO length
inline constexpr std::uint32_t kAbortLength = 0x06070010;          // length of the parameter does not match
inline constexpr std::uint32_t kAbortNoSubindex = 0x06090011;      // sub-index does not exist
inline constexpr std::uint32_t kAbortValueRange = 0x06090030;      // value range exceeded
inline constexpr std::uint32_t kAbortGeneral = 0x08000000;         // general error
inline constexpr std::uint32_t kAbortDeviceState = 0x08000022;     // not in the present device state

/// The standard's text of an abort code ("value range of parameter exceeded"), or
/// "unknown abort code" (never null).
const char* describe_sdo_abort(std::uint32_t code) noexcept;

/// What a frame on 0x580 + node says, to the client.
enum class SdoReplyKind : std::uint8_t {
  kDownloadAck,       // expedited (or segmented initiate) download confirmed
  kUploadExpedited,   // value + size (1..4)
  kUploadSegmented,   // initiate response: size = total bytes (0 = not indicated)
  kUploadSegment,     // data[0..n), last, toggle
  kAbort,             // abort_code
};

struct SdoServerReply {
  SdoReplyKind kind = SdoReplyKind::kAbort;
  std::uint16_t index = 0;   // not in segments
  std::uint8_t subindex = 0;
  std::uint32_t value = 0;   // expedited upload value, zero-extended
  std::uint32_t size = 0;    // bytes of an expedited value, or the indicated total size
  std::uint32_t abort_code = 0;
  std::uint8_t data[7] = {};  // segment bytes
  std::uint8_t n = 0;
  bool last = false;
  bool toggle = false;
};
/// nullopt for a frame that is not 8 bytes or carries an unknown server command.
std::optional<SdoServerReply> parse_sdo_server_reply(const CanFrame& f) noexcept;

/// What a frame on 0x600 + node asks, to the server.
enum class SdoRequestKind : std::uint8_t {
  kDownloadExpedited,  // value + size (1..4; 0 = size not indicated, taken as 4)
  kDownloadSegmented,  // initiate of a segmented download (servers here refuse it)
  kUploadInitiate,
  kUploadSegment,      // toggle
  kAbort,
  kOther,              // a command specifier this protocol subset does not know
};

struct SdoClientRequest {
  SdoRequestKind kind = SdoRequestKind::kOther;
  std::uint16_t index = 0;
  std::uint8_t subindex = 0;
  std::uint32_t value = 0;
  std::uint8_t size = 0;
  bool toggle = false;
  std::uint32_t abort_code = 0;
};
std::optional<SdoClientRequest> parse_sdo_client_request(const CanFrame& f) noexcept;

// ---- Client frames (to 0x600 + node) ---------------------------------------------------------
/// Expedited download of the low `size` bytes (1, 2 or 4; anything else is sent as 4).
CanFrame make_sdo_download(std::uint8_t node, std::uint16_t index, std::uint8_t subindex, std::uint32_t value,
                           std::uint8_t size) noexcept;
CanFrame make_sdo_upload_request(std::uint8_t node, std::uint16_t index, std::uint8_t subindex) noexcept;
CanFrame make_sdo_upload_segment_request(std::uint8_t node, bool toggle) noexcept;
CanFrame make_sdo_client_abort(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                               std::uint32_t code) noexcept;

// ---- Server frames (to 0x580 + node) --------------------------------------------------------
CanFrame make_sdo_download_ack(std::uint8_t node, std::uint16_t index, std::uint8_t subindex) noexcept;
CanFrame make_sdo_abort(std::uint8_t node, std::uint16_t index, std::uint8_t subindex, std::uint32_t code) noexcept;
CanFrame make_sdo_upload_expedited(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                                   std::uint32_t value, std::uint8_t size) noexcept;
CanFrame make_sdo_upload_segmented(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                                   std::uint32_t total_size) noexcept;
/// One segment of n (1..7) bytes.
CanFrame make_sdo_upload_segment(std::uint8_t node, bool toggle, const std::uint8_t* data, std::size_t n,
                                 bool last) noexcept;

/// Sign-extend the low `size` bytes of an SDO value (INTEGER8/16/32 objects).
constexpr std::int32_t sdo_signed(std::uint32_t value, std::uint8_t size) noexcept {
  if (size == 1) return static_cast<std::int8_t>(value & 0xFF);
  if (size == 2) return static_cast<std::int16_t>(value & 0xFFFF);
  return static_cast<std::int32_t>(value);
}

}  // namespace coweld::cia402
