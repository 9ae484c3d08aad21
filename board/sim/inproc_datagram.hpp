#pragma once
// board::Datagram without a socket: two connected ends of an in-process pipe, one lock-free
// single-producer single-consumer ring per direction (common/rt/spsc_ring.hpp). The simulated
// cell wires each simulated F/T sensor to the controller's driver with one, so a simulation
// opens no port and sends nothing on any network.
//
// Addresses are accepted and ignored (the pipe has exactly one peer); local_port() reports
// the port given to open(). A datagram larger than kMaxSize is refused (kError), a full ring
// is kFull. Each end is used by one thread at a time (it may be another end's thread).

#include "board/datagram.hpp"
#include "common/rt/spsc_ring.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

namespace coweld::sim {

class InprocDatagramPipe {
 public:
  static constexpr std::size_t kMaxSize = 64;    // an EtherDAQ record is 36 bytes
  static constexpr std::size_t kCapacity = 2048;  // datagrams per direction (2 s at 1 kHz)
  struct Slot {
    std::uint16_t size = 0;
    std::array<std::uint8_t, kMaxSize> bytes{};
  };
  using Ring = SpscRing<Slot, kCapacity>;

  class End final : public board::Datagram {
   public:
    board::DatagramStatus open(const char* local_ipv4, std::uint16_t local_port) noexcept override;
    board::DatagramStatus connect(const char* peer_ipv4, std::uint16_t peer_port) noexcept override;
    void close() noexcept override { open_ = false; }
    bool is_open() const noexcept override { return open_; }
    board::DatagramStatus send(std::span<const std::uint8_t> bytes) noexcept override;
    board::DatagramStatus receive(std::span<std::uint8_t> buffer, std::size_t& size) noexcept override;
    std::uint16_t local_port() const noexcept override { return port_; }
    int last_error() const noexcept override { return last_error_; }
    /// Datagrams this end could not send (ring full or too large).
    std::uint64_t dropped() const noexcept { return dropped_; }

   private:
    friend class InprocDatagramPipe;
    End(Ring& tx, Ring& rx) noexcept : tx_(&tx), rx_(&rx) {}
    Ring* tx_;
    Ring* rx_;
    bool open_ = false;
    std::uint16_t port_ = 0;
    int last_error_ = 0;
    std::uint64_t dropped_ = 0;
  };

  InprocDatagramPipe() noexcept : a_(b_to_a_, a_to_b_), b_(a_to_b_, b_to_a_) {}
  InprocDatagramPipe(const InprocDatagramPipe&) = delete;
  InprocDatagramPipe& operator=(const InprocDatagramPipe&) = delete;

  End& a() noexcept { return a_; }
  End& b() noexcept { return b_; }

 private:
  Ring a_to_b_;
  Ring b_to_a_;
  End a_;
  End b_;
};

}  // namespace coweld::sim
