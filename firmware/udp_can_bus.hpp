#pragma once
// CAN over UDP in cannelloni's format (github.com/mguentner/cannelloni, doc/udp_format.md,
// version 2), so a simulated bus can be bridged to a real one or to candump via cannelloni.
//
// Datagram: header  version (1) = 2 | op_code (1) = 0 DATA | seq_no (1) | count (2, BE)
//           then per frame  can_id (4, BE, <linux/can.h> flags: EFF 0x80000000,
//           RTR 0x40000000, ERR 0x20000000) | len (1; bit 7 marks CAN FD, then a flags
//           byte follows) | data (len bytes; none for RTR).
// We send classic data frames, one per datagram (13 frames per 5 ms cycle: no need to batch),
// and accept any datagram cannelloni sends: several frames, error frames; extended, remote
// and CAN FD frames are skipped and counted.
//
// Sockets: one non-blocking UDP socket, bound to a local address and connected to the peer
// (so only the peer's datagrams are read). open() and set_peer() are start-up calls; send()
// and receive() are the real-time ones (no allocation, MSG_DONTWAIT).

#include "common/can_bus.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace coweld {

namespace cannelloni {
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
}  // namespace cannelloni

class UdpCanBus final : public CanBus {
 public:
  UdpCanBus() noexcept = default;
  ~UdpCanBus() override;
  UdpCanBus(const UdpCanBus&) = delete;
  UdpCanBus& operator=(const UdpCanBus&) = delete;

  /// Start-up: create the socket, bind to ipv4:port (port 0 = any free port; see
  /// local_port()). Dotted IPv4 only, no name lookup.
  CanStatus open(const char* local_ipv4, std::uint16_t local_port) noexcept;
  /// Start-up: connect the socket to the peer (cannelloni's remote address).
  CanStatus set_peer(const char* remote_ipv4, std::uint16_t remote_port) noexcept;
  void close() noexcept;

  CanStatus send(const CanFrame& frame) noexcept override;
  CanStatus receive(CanFrame& out) noexcept override;

  std::uint16_t local_port() const noexcept { return local_port_; }
  int last_errno() const noexcept { return last_errno_; }
  std::uint64_t bad_datagrams() const noexcept { return bad_datagrams_; }
  std::uint64_t skipped_frames() const noexcept { return skipped_frames_; }
  /// Datagrams missing from the peer's sequence numbers (UDP loss or reordering).
  std::uint64_t sequence_gaps() const noexcept { return sequence_gaps_; }

 private:
  static constexpr std::size_t kRxFrames = 128;  // a full 1500-byte datagram holds <= 115
  int fd_ = -1;
  bool connected_ = false;
  std::uint16_t local_port_ = 0;
  int last_errno_ = 0;
  std::uint8_t tx_seq_ = 0;
  bool rx_seq_valid_ = false;
  std::uint8_t rx_seq_next_ = 0;
  std::uint64_t bad_datagrams_ = 0;
  std::uint64_t skipped_frames_ = 0;
  std::uint64_t sequence_gaps_ = 0;
  std::array<CanFrame, kRxFrames> rx_frames_{};
  std::size_t rx_count_ = 0;
  std::size_t rx_next_ = 0;
  std::array<std::uint8_t, 1 + cannelloni::kMaxDatagram> rx_buf_{};  // +1 detects oversize
};

}  // namespace coweld
