#pragma once
// The board port for datagrams: what the F/T sensor driver (EtherDAQ over UDP) and the UDP CAN
// bus (cannelloni's format) send and receive through. A board implements it once:
// board/linux/udp_datagram (a POSIX UDP socket), board/sim/inproc_datagram (two ends of an
// in-process pipe, no socket); an RTOS port wraps its own IP stack (lwIP's raw or netconn API,
// a VxWorks socket) behind the same five calls.
//
// open() and connect() are start-up calls (they may create OS objects). send(), receive() and
// the accessors are the real-time ones: noexcept, no allocation, no locks, never blocking.

#include <cstddef>
#include <cstdint>
#include <span>

namespace coweld::board {

enum class DatagramStatus : std::uint8_t {
  kOk,
  kEmpty,       // receive: nothing pending
  kTruncated,   // receive: the datagram was longer than the buffer (size says how long)
  kFull,        // send: the transmit queue is full, nothing sent
  kBadAddress,  // open/connect: not a dotted IPv4 address, or port 0 where one is needed
  kRefused,     // the peer's port was closed (an ICMP report of an earlier datagram): not fatal
  kNotOpen,     // open() was not called or failed
  kError,       // the OS reported an error (last_error() has its code, e.g. errno)
};
const char* to_string(DatagramStatus s) noexcept;

class Datagram {
 public:
  virtual ~Datagram() = default;

  /// Start-up: bind to local_ipv4:local_port (nullptr = any address, port 0 = any free port;
  /// local_port() then says which). Re-opening closes the previous endpoint.
  virtual DatagramStatus open(const char* local_ipv4, std::uint16_t local_port) noexcept = 0;
  /// Start-up: from now on send() goes to this peer and receive() returns only its datagrams.
  /// An endpoint that is never connected is a server: it receives from anyone, and send()
  /// answers the source of the last datagram received (kNotOpen before there was one).
  virtual DatagramStatus connect(const char* peer_ipv4, std::uint16_t peer_port) noexcept = 0;
  virtual void close() noexcept = 0;
  virtual bool is_open() const noexcept = 0;

  /// One datagram to the peer, whole or not at all.
  virtual DatagramStatus send(std::span<const std::uint8_t> bytes) noexcept = 0;
  /// The next pending datagram into `buffer` (kEmpty when none). `size` is its real length,
  /// also when it did not fit (kTruncated): an oversized datagram is never read as a prefix.
  virtual DatagramStatus receive(std::span<std::uint8_t> buffer, std::size_t& size) noexcept = 0;

  virtual std::uint16_t local_port() const noexcept = 0;
  /// The OS's code for the last kError or kFull (errno on POSIX), 0 when there was none.
  virtual int last_error() const noexcept = 0;

 protected:
  Datagram() = default;
  Datagram(const Datagram&) = default;
  Datagram& operator=(const Datagram&) = default;
};

}  // namespace coweld::board
