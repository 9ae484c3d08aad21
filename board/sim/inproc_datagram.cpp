#include "board/sim/inproc_datagram.hpp"

#include <algorithm>

namespace coweld::sim {

using board::DatagramStatus;

DatagramStatus InprocDatagramPipe::End::open(const char* /*local_ipv4*/, std::uint16_t local_port) noexcept {
  open_ = true;
  port_ = local_port;
  last_error_ = 0;
  return DatagramStatus::kOk;
}

DatagramStatus InprocDatagramPipe::End::connect(const char* peer_ipv4, std::uint16_t peer_port) noexcept {
  if (!open_) return DatagramStatus::kNotOpen;
  if (peer_ipv4 == nullptr || peer_port == 0) return DatagramStatus::kBadAddress;
  return DatagramStatus::kOk;
}

DatagramStatus InprocDatagramPipe::End::send(std::span<const std::uint8_t> bytes) noexcept {
  if (!open_) return DatagramStatus::kNotOpen;
  if (bytes.size() > kMaxSize) {
    ++dropped_;
    last_error_ = 1;
    return DatagramStatus::kError;
  }
  Slot s;
  s.size = static_cast<std::uint16_t>(bytes.size());
  std::copy(bytes.begin(), bytes.end(), s.bytes.begin());
  if (!tx_->try_push(s)) {
    ++dropped_;
    return DatagramStatus::kFull;
  }
  return DatagramStatus::kOk;
}

DatagramStatus InprocDatagramPipe::End::receive(std::span<std::uint8_t> buffer, std::size_t& size) noexcept {
  size = 0;
  if (!open_) return DatagramStatus::kNotOpen;
  Slot s;
  if (!rx_->try_pop(s)) return DatagramStatus::kEmpty;
  size = s.size;
  const std::size_t n = std::min<std::size_t>(s.size, buffer.size());
  std::copy_n(s.bytes.begin(), n, buffer.begin());
  return s.size > buffer.size() ? DatagramStatus::kTruncated : DatagramStatus::kOk;
}

}  // namespace coweld::sim
