#include "board/linux/udp_datagram.hpp"

#include <arpa/inet.h>
#include <cerrno>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

namespace coweld::board {
namespace {

bool parse_ipv4(const char* text, std::uint16_t port, sockaddr_in& out) noexcept {
  out = sockaddr_in{};
  out.sin_family = AF_INET;
  out.sin_port = htons(port);
  if (text == nullptr) {
    out.sin_addr.s_addr = htonl(INADDR_ANY);
    return true;
  }
  return inet_pton(AF_INET, text, &out.sin_addr) == 1;
}

}  // namespace

UdpDatagram::~UdpDatagram() { close(); }

void UdpDatagram::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  local_port_ = 0;
  connected_ = false;
  have_source_ = false;
}

DatagramStatus UdpDatagram::fail() noexcept {
  last_error_ = errno;
  close();
  return DatagramStatus::kError;
}

DatagramStatus UdpDatagram::open(const char* local_ipv4, std::uint16_t local_port) noexcept {
  close();
  sockaddr_in addr;
  if (!parse_ipv4(local_ipv4, local_port, addr)) return DatagramStatus::kBadAddress;
  fd_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, IPPROTO_UDP);
  if (fd_ < 0) return fail();
  // sockaddr_in -> sockaddr is the sockets API's own idiom.
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) return fail();
  socklen_t len = sizeof addr;
  if (::getsockname(fd_, reinterpret_cast<sockaddr*>(&addr), &len) != 0) return fail();
  local_port_ = ntohs(addr.sin_port);
  last_error_ = 0;
  return DatagramStatus::kOk;
}

DatagramStatus UdpDatagram::connect(const char* peer_ipv4, std::uint16_t peer_port) noexcept {
  if (fd_ < 0) return DatagramStatus::kNotOpen;
  sockaddr_in addr;
  if (peer_ipv4 == nullptr || peer_port == 0 || !parse_ipv4(peer_ipv4, peer_port, addr)) {
    return DatagramStatus::kBadAddress;
  }
  if (::connect(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0) {
    last_error_ = errno;
    return DatagramStatus::kError;
  }
  // connect() may move an any-address socket onto the route's interface; the port stays.
  connected_ = true;
  return DatagramStatus::kOk;
}

DatagramStatus UdpDatagram::send(std::span<const std::uint8_t> bytes) noexcept {
  if (fd_ < 0) return DatagramStatus::kNotOpen;
  sockaddr_in to{};
  if (!connected_) {
    if (!have_source_) return DatagramStatus::kNotOpen;  // a server answers, it never starts
    to.sin_family = AF_INET;
    to.sin_addr.s_addr = source_addr_;
    to.sin_port = source_port_;
  }
  for (;;) {
    const ssize_t n = connected_ ? ::send(fd_, bytes.data(), bytes.size(), MSG_DONTWAIT | MSG_NOSIGNAL)
                                 : ::sendto(fd_, bytes.data(), bytes.size(), MSG_DONTWAIT | MSG_NOSIGNAL,
                                            reinterpret_cast<const sockaddr*>(&to), sizeof to);
    if (n == static_cast<ssize_t>(bytes.size())) return DatagramStatus::kOk;
    if (n < 0 && errno == EINTR) continue;
    last_error_ = n < 0 ? errno : EMSGSIZE;
    if (last_error_ == EAGAIN || last_error_ == EWOULDBLOCK || last_error_ == ENOBUFS) return DatagramStatus::kFull;
    if (last_error_ == ECONNREFUSED) return DatagramStatus::kRefused;
    return DatagramStatus::kError;
  }
}

DatagramStatus UdpDatagram::receive(std::span<std::uint8_t> buffer, std::size_t& size) noexcept {
  size = 0;
  if (fd_ < 0) return DatagramStatus::kNotOpen;
  for (;;) {
    sockaddr_in from{};
    socklen_t len = sizeof from;
    const ssize_t n = ::recvfrom(fd_, buffer.data(), buffer.size(), MSG_DONTWAIT | MSG_TRUNC,
                                 reinterpret_cast<sockaddr*>(&from), &len);
    if (n >= 0) {
      size = static_cast<std::size_t>(n);
      if (!connected_) {
        have_source_ = true;
        source_addr_ = from.sin_addr.s_addr;
        source_port_ = from.sin_port;
      }
      return size > buffer.size() ? DatagramStatus::kTruncated : DatagramStatus::kOk;
    }
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK) return DatagramStatus::kEmpty;
    last_error_ = errno;
    return errno == ECONNREFUSED ? DatagramStatus::kRefused : DatagramStatus::kError;
  }
}

}  // namespace coweld::board
