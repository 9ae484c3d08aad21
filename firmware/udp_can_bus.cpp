#include "firmware/udp_can_bus.hpp"

#include <arpa/inet.h>
#include <cerrno>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

namespace coweld {

namespace cannelloni {

namespace {
void store_be32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (24 - 8 * i));
}
std::uint32_t load_be32(const std::uint8_t* p) noexcept {
  return (static_cast<std::uint32_t>(p[0]) << 24) | (static_cast<std::uint32_t>(p[1]) << 16) |
         (static_cast<std::uint32_t>(p[2]) << 8) | static_cast<std::uint32_t>(p[3]);
}
}  // namespace

std::size_t encode(std::span<const CanFrame> frames, std::uint8_t seq_no,
                   std::span<std::uint8_t> out) noexcept {
  if (frames.size() > 0xFFFF || out.size() < kHeaderSize) return 0;
  std::size_t pos = kHeaderSize;
  for (const CanFrame& f : frames) {
    if (f.id > kCanMaxId || f.dlc > kCanMaxDlc) return 0;
    if (pos + kFrameBaseSize + f.dlc > out.size()) return 0;
    store_be32(&out[pos], f.id | (f.error ? kErrFlag : 0u));
    out[pos + 4] = f.dlc;
    pos += kFrameBaseSize;
    for (std::uint8_t i = 0; i < f.dlc; ++i) out[pos++] = f.data[i];
  }
  out[0] = kVersion;
  out[1] = kOpData;
  out[2] = seq_no;
  out[3] = static_cast<std::uint8_t>(frames.size() >> 8);
  out[4] = static_cast<std::uint8_t>(frames.size());
  return pos;
}

const char* to_string(DecodeStatus s) noexcept {
  switch (s) {
    case DecodeStatus::kOk: return "ok";
    case DecodeStatus::kTooShort: return "datagram shorter than the header";
    case DecodeStatus::kWrongVersion: return "not cannelloni version 2";
    case DecodeStatus::kWrongOpCode: return "not a DATA datagram";
    case DecodeStatus::kTruncated: return "frame extends past the datagram";
  }
  return "unknown";
}

DecodeResult decode(std::span<const std::uint8_t> d, std::span<CanFrame> out) noexcept {
  DecodeResult r;
  if (d.size() < kHeaderSize) return {DecodeStatus::kTooShort, 0, 0, 0};
  if (d[0] != kVersion) return {DecodeStatus::kWrongVersion, 0, 0, 0};
  if (d[1] != kOpData) return {DecodeStatus::kWrongOpCode, 0, 0, 0};
  r.seq_no = d[2];
  const std::size_t count = (static_cast<std::size_t>(d[3]) << 8) | d[4];
  std::size_t pos = kHeaderSize;
  for (std::size_t i = 0; i < count; ++i) {
    if (pos + kFrameBaseSize > d.size()) {
      r.status = DecodeStatus::kTruncated;
      return r;
    }
    const std::uint32_t can_id = load_be32(&d[pos]);
    const std::uint8_t len_byte = d[pos + 4];
    pos += kFrameBaseSize;
    const bool fd = (len_byte & kFdFlag) != 0;
    if (fd) ++pos;  // CAN FD flags byte
    const std::size_t len = len_byte & 0x7F;
    const bool rtr = (can_id & kRtrFlag) != 0;
    const std::size_t data_len = rtr ? 0 : len;
    if (pos + data_len > d.size()) {
      r.status = DecodeStatus::kTruncated;
      return r;
    }
    const bool classic = !fd && !rtr && (can_id & kEffFlag) == 0 && len <= kCanMaxDlc;
    if (!classic || r.frames == out.size()) {
      ++r.skipped;
    } else {
      CanFrame& f = out[r.frames++];
      f = CanFrame{};
      f.error = (can_id & kErrFlag) != 0;
      f.id = static_cast<std::uint16_t>(can_id & kCanMaxId);
      f.dlc = static_cast<std::uint8_t>(len);
      for (std::size_t k = 0; k < len; ++k) f.data[k] = d[pos + k];
    }
    pos += data_len;
  }
  return r;
}

}  // namespace cannelloni

namespace {
bool parse_ipv4(const char* text, std::uint16_t port, sockaddr_in& out) noexcept {
  out = sockaddr_in{};
  out.sin_family = AF_INET;
  out.sin_port = htons(port);
  return text != nullptr && inet_pton(AF_INET, text, &out.sin_addr) == 1;
}
}  // namespace

UdpCanBus::~UdpCanBus() { close(); }

void UdpCanBus::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  connected_ = false;
  rx_count_ = rx_next_ = 0;
}

CanStatus UdpCanBus::open(const char* local_ipv4, std::uint16_t local_port) noexcept {
  close();
  sockaddr_in addr;
  if (!parse_ipv4(local_ipv4, local_port, addr)) return CanStatus::kInvalid;
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd_ < 0) {
    last_errno_ = errno;
    return CanStatus::kIoError;
  }
  // sockaddr_in -> sockaddr is the sockets API's own idiom.
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    last_errno_ = errno;
    close();
    return CanStatus::kIoError;
  }
  socklen_t len = sizeof addr;
  if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    last_errno_ = errno;
    close();
    return CanStatus::kIoError;
  }
  local_port_ = ntohs(addr.sin_port);
  return CanStatus::kOk;
}

CanStatus UdpCanBus::set_peer(const char* remote_ipv4, std::uint16_t remote_port) noexcept {
  if (fd_ < 0) return CanStatus::kNotOpen;
  sockaddr_in addr;
  if (!parse_ipv4(remote_ipv4, remote_port, addr) || remote_port == 0) return CanStatus::kInvalid;
  if (::connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    last_errno_ = errno;
    return CanStatus::kIoError;
  }
  connected_ = true;
  return CanStatus::kOk;
}

CanStatus UdpCanBus::send(const CanFrame& frame) noexcept {
  if (fd_ < 0 || !connected_) return CanStatus::kNotOpen;
  if (!is_sendable(frame)) return CanStatus::kInvalid;
  std::array<std::uint8_t, cannelloni::kHeaderSize + cannelloni::kFrameBaseSize + kCanMaxDlc> buf;
  const std::size_t n = cannelloni::encode({&frame, 1}, tx_seq_, buf);
  const ssize_t sent = ::send(fd_, buf.data(), n, MSG_DONTWAIT | MSG_NOSIGNAL);
  if (sent < 0) {
    last_errno_ = errno;
    // ENOBUFS / EAGAIN: the socket buffer is full, as a controller's transmit queue can be.
    // Anything else (e.g. ECONNREFUSED: an earlier datagram found no listener) is an I/O
    // error; last_errno() says which.
    if (last_errno_ == EAGAIN || last_errno_ == EWOULDBLOCK || last_errno_ == ENOBUFS)
      return CanStatus::kFull;
    return CanStatus::kIoError;
  }
  ++tx_seq_;
  return CanStatus::kOk;
}

CanStatus UdpCanBus::receive(CanFrame& out) noexcept {
  if (fd_ < 0) return CanStatus::kNotOpen;
  // Bounded: a flood of unusable datagrams cannot hold the cycle for long.
  for (int attempts = 0; attempts < 16 && rx_next_ == rx_count_; ++attempts) {
    const ssize_t n = ::recv(fd_, rx_buf_.data(), rx_buf_.size(), MSG_DONTWAIT);
    if (n < 0) {
      const int e = errno;
      if (e == EAGAIN || e == EWOULDBLOCK) return CanStatus::kEmpty;
      last_errno_ = e;
      if (e == ECONNREFUSED || e == EINTR) continue;  // asynchronous ICMP report; not fatal
      return CanStatus::kIoError;
    }
    const auto size = static_cast<std::size_t>(n);
    if (size > cannelloni::kMaxDatagram) {
      ++bad_datagrams_;
      continue;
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

}  // namespace coweld
