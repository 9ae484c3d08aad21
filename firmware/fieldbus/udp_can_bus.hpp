#pragma once
// CAN over UDP in cannelloni's format (github.com/mguentner/cannelloni, doc/udp_format.md,
// version 2), so a simulated bus can be bridged to a real one or to candump via cannelloni.
//
// The datagram format is common/fieldbus/cannelloni.hpp.
// We send classic data frames, one per datagram (13 frames per 5 ms cycle: no need to batch),
// and accept any datagram cannelloni sends: several frames, error frames; extended, remote
// and CAN FD frames are skipped and counted.
//
// Transport: one board::Datagram endpoint (board/datagram.hpp; a UDP socket on Linux), bound
// to a local address and connected to the peer (so only the peer's datagrams are read).
// open() and set_peer() are start-up calls; send() and receive() are the real-time ones (no
// allocation, never blocking).

#include "board/can_bus.hpp"
#include "board/datagram.hpp"
#include "common/fieldbus/cannelloni.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace coweld::fw {



class UdpCanBus final : public CanBus {
 public:
  UdpCanBus() noexcept = default;
  ~UdpCanBus() override;
  UdpCanBus(const UdpCanBus&) = delete;
  UdpCanBus& operator=(const UdpCanBus&) = delete;

  /// Start-up: bind `link` (which outlives the bus, or its next open/close) to ipv4:port
  /// (port 0 = any free port; see local_port()). Dotted IPv4 only, no name lookup.
  CanStatus open(board::Datagram& link, const char* local_ipv4, std::uint16_t local_port) noexcept;
  /// Start-up: connect to the peer (cannelloni's remote address).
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
  board::Datagram* link_ = nullptr;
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

}  // namespace coweld::fw
