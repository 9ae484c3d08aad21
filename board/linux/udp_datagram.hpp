#pragma once
// board::Datagram on a POSIX UDP socket (IPv4): non-blocking, close-on-exec, bound with
// open() and connected with connect() so the kernel drops datagrams from any other source.
// send() uses MSG_DONTWAIT | MSG_NOSIGNAL; receive() uses MSG_TRUNC so an oversized
// datagram reports its true length. EINTR is retried; EAGAIN is kEmpty (receive) or kFull
// (send, with ENOBUFS); ECONNREFUSED is kRefused. Unconnected, it answers the source of the
// last datagram it received (recvfrom / sendto), as a sensor answers its client.

#include "board/datagram.hpp"

namespace coweld::board {

class UdpDatagram final : public Datagram {
 public:
  UdpDatagram() noexcept = default;
  ~UdpDatagram() override;
  UdpDatagram(const UdpDatagram&) = delete;
  UdpDatagram& operator=(const UdpDatagram&) = delete;

  DatagramStatus open(const char* local_ipv4, std::uint16_t local_port) noexcept override;
  DatagramStatus connect(const char* peer_ipv4, std::uint16_t peer_port) noexcept override;
  void close() noexcept override;
  bool is_open() const noexcept override { return fd_ >= 0; }
  DatagramStatus send(std::span<const std::uint8_t> bytes) noexcept override;
  DatagramStatus receive(std::span<std::uint8_t> buffer, std::size_t& size) noexcept override;
  std::uint16_t local_port() const noexcept override { return local_port_; }
  int last_error() const noexcept override { return last_error_; }

 private:
  DatagramStatus fail() noexcept;
  int fd_ = -1;
  std::uint16_t local_port_ = 0;
  int last_error_ = 0;
  bool connected_ = false;
  bool have_source_ = false;      // unconnected: a datagram was received from someone
  std::uint32_t source_addr_ = 0;  // network order, as in sockaddr_in
  std::uint16_t source_port_ = 0;  // network order
};

}  // namespace coweld::board
