#include "firmware/fieldbus/udp_can_bus.hpp"

namespace coweld::fw {

UdpCanBus::~UdpCanBus() { close(); }

void UdpCanBus::close() noexcept {
  if (link_ != nullptr) link_->close();
  link_ = nullptr;
  connected_ = false;
  rx_count_ = rx_next_ = 0;
}

CanStatus UdpCanBus::open(board::Datagram& link, const char* local_ipv4, std::uint16_t local_port) noexcept {
  close();
  if (local_ipv4 == nullptr) return CanStatus::kInvalid;
  const board::DatagramStatus st = link.open(local_ipv4, local_port);
  if (st == board::DatagramStatus::kBadAddress) return CanStatus::kInvalid;
  if (st != board::DatagramStatus::kOk) {
    last_errno_ = link.last_error();
    link.close();
    return CanStatus::kIoError;
  }
  link_ = &link;
  local_port_ = link.local_port();
  return CanStatus::kOk;
}

CanStatus UdpCanBus::set_peer(const char* remote_ipv4, std::uint16_t remote_port) noexcept {
  if (link_ == nullptr) return CanStatus::kNotOpen;
  if (remote_ipv4 == nullptr || remote_port == 0) return CanStatus::kInvalid;
  const board::DatagramStatus st = link_->connect(remote_ipv4, remote_port);
  if (st == board::DatagramStatus::kBadAddress) return CanStatus::kInvalid;
  if (st != board::DatagramStatus::kOk) {
    last_errno_ = link_->last_error();
    return CanStatus::kIoError;
  }
  connected_ = true;
  return CanStatus::kOk;
}

CanStatus UdpCanBus::send(const CanFrame& frame) noexcept {
  if (link_ == nullptr || !connected_) return CanStatus::kNotOpen;
  if (!is_sendable(frame)) return CanStatus::kInvalid;
  std::array<std::uint8_t, cannelloni::kHeaderSize + cannelloni::kFrameBaseSize + kCanMaxDlc> buf;
  const std::size_t n = cannelloni::encode({&frame, 1}, tx_seq_, buf);
  const board::DatagramStatus st = link_->send({buf.data(), n});
  if (st != board::DatagramStatus::kOk) {
    last_errno_ = link_->last_error();
    // kFull: the socket buffer is full, as a controller's transmit queue can be. Anything
    // else (e.g. refused: an earlier datagram found no listener) is an I/O error;
    // last_errno() says which.
    return st == board::DatagramStatus::kFull ? CanStatus::kFull : CanStatus::kIoError;
  }
  ++tx_seq_;
  return CanStatus::kOk;
}

CanStatus UdpCanBus::receive(CanFrame& out) noexcept {
  if (link_ == nullptr) return CanStatus::kNotOpen;
  // Bounded: a flood of unusable datagrams cannot hold the cycle for long.
  for (int attempts = 0; attempts < 16 && rx_next_ == rx_count_; ++attempts) {
    std::size_t size = 0;
    const board::DatagramStatus st = link_->receive(rx_buf_, size);
    if (st == board::DatagramStatus::kEmpty) return CanStatus::kEmpty;
    if (st == board::DatagramStatus::kRefused) {  // asynchronous ICMP report; not fatal
      last_errno_ = link_->last_error();
      continue;
    }
    if (st == board::DatagramStatus::kTruncated || (st == board::DatagramStatus::kOk && size > cannelloni::kMaxDatagram)) {
      ++bad_datagrams_;
      continue;
    }
    if (st != board::DatagramStatus::kOk) {
      last_errno_ = link_->last_error();
      return CanStatus::kIoError;
    }
    const cannelloni::DecodeResult r =
        cannelloni::decode({rx_buf_.data(), size}, {rx_frames_.data(), rx_frames_.size()});
    if (r.status != cannelloni::DecodeStatus::kOk && r.status != cannelloni::DecodeStatus::kTruncated) {
      ++bad_datagrams_;
      continue;
    }
    if (r.status == cannelloni::DecodeStatus::kTruncated) ++bad_datagrams_;
    if (rx_seq_valid_ && r.seq_no != rx_seq_next_) ++sequence_gaps_;
    rx_seq_valid_ = true;
    rx_seq_next_ = static_cast<std::uint8_t>(r.seq_no + 1);
    skipped_frames_ += r.skipped;
    rx_count_ = r.frames;
    rx_next_ = 0;
  }
  if (rx_next_ == rx_count_) return CanStatus::kEmpty;
  out = rx_frames_[rx_next_++];
  return CanStatus::kOk;
}

}  // namespace coweld::fw
