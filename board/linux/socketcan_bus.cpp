#include "board/linux/socketcan_bus.hpp"

#include "common/fieldbus/cia402.hpp"

#include <cerrno>
#include <cstring>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

namespace coweld::board {

namespace socketcan {

std::size_t make_filters(std::span<const std::uint8_t> nodes, std::span<can_filter> out) noexcept {
  if (nodes.size() * SocketCanBus::kFiltersPerNode > out.size()) return 0;
  std::size_t n = 0;
  for (const std::uint8_t node : nodes) {
    if (!cia402::valid_node(node)) return 0;
    for (const std::uint16_t id : {cia402::cob_tpdo1(node), cia402::cob_emcy(node),
                                   cia402::cob_sdo_tx(node), cia402::cob_heartbeat(node)}) {
      out[n].can_id = id;
      out[n].can_mask = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
      ++n;
    }
  }
  return n;
}

bool from_kernel(const can_frame& in, CanFrame& out) noexcept {
  out = CanFrame{};
  if (in.can_id & CAN_ERR_FLAG) {
    out.error = true;
    out.id = static_cast<std::uint16_t>(in.can_id & CAN_ERR_MASK & kCanMaxId);
  } else if (in.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG)) {
    return false;
  } else {
    out.id = static_cast<std::uint16_t>(in.can_id & CAN_SFF_MASK);
  }
  out.dlc = in.len > CAN_MAX_DLEN ? CAN_MAX_DLEN : in.len;
  std::memcpy(out.data.data(), in.data, out.dlc);
  return true;
}

void to_kernel(const CanFrame& in, can_frame& out) noexcept {
  std::memset(&out, 0, sizeof out);
  out.can_id = in.id & CAN_SFF_MASK;
  out.len = in.dlc > CAN_MAX_DLEN ? CAN_MAX_DLEN : in.dlc;
  std::memcpy(out.data, in.data.data(), out.len);
}

}  // namespace socketcan

SocketCanBus::~SocketCanBus() { close(); }

void SocketCanBus::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

CanStatus SocketCanBus::open(const char* interface, std::span<const std::uint8_t> nodes) noexcept {
  close();
  if (interface == nullptr || std::strlen(interface) >= IFNAMSIZ || nodes.size() > kMaxNodes)
    return CanStatus::kInvalid;
  std::array<can_filter, kMaxNodes * kFiltersPerNode> filters{};
  const std::size_t nfilters = socketcan::make_filters(nodes, filters);
  if (nfilters == 0 && !nodes.empty()) return CanStatus::kInvalid;

  fd_ = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd_ < 0) {
    last_errno_ = errno;
    return (last_errno_ == EAFNOSUPPORT || last_errno_ == EPROTONOSUPPORT) ? CanStatus::kUnsupported
                                                                          : CanStatus::kIoError;
  }
  const auto fail = [this](CanStatus s) noexcept {
    last_errno_ = errno;
    close();
    return s;
  };
  // An empty filter list means "receive nothing" to the kernel; with no nodes we want all.
  if (nfilters > 0 &&
      ::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_FILTER, filters.data(),
                   static_cast<socklen_t>(nfilters * sizeof(can_filter))) != 0)
    return fail(CanStatus::kIoError);
  const can_err_mask_t err_mask = CAN_ERR_TX_TIMEOUT | CAN_ERR_CRTL | CAN_ERR_PROT | CAN_ERR_TRX |
                                  CAN_ERR_ACK | CAN_ERR_BUSOFF | CAN_ERR_BUSERROR | CAN_ERR_RESTARTED;
  if (::setsockopt(fd_, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) != 0)
    return fail(CanStatus::kIoError);

  const unsigned index = ::if_nametoindex(interface);
  if (index == 0) return fail(CanStatus::kInvalid);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(index);
  // sockaddr_can -> sockaddr is the sockets API's own idiom.
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&addr), sizeof addr) != 0)
    return fail(CanStatus::kIoError);
  return CanStatus::kOk;
}

CanStatus SocketCanBus::send(const CanFrame& frame) noexcept {
  if (fd_ < 0) return CanStatus::kNotOpen;
  if (!is_sendable(frame)) return CanStatus::kInvalid;
  can_frame k;
  socketcan::to_kernel(frame, k);
  const ssize_t n = ::send(fd_, &k, sizeof k, MSG_DONTWAIT);
  if (n == static_cast<ssize_t>(sizeof k)) return CanStatus::kOk;
  last_errno_ = n < 0 ? errno : EIO;
  // ENOBUFS: the interface's transmit queue is full (SocketCAN does not block on it).
  if (last_errno_ == EAGAIN || last_errno_ == EWOULDBLOCK || last_errno_ == ENOBUFS)
    return CanStatus::kFull;
  return CanStatus::kIoError;
}

CanStatus SocketCanBus::receive(CanFrame& out) noexcept {
  if (fd_ < 0) return CanStatus::kNotOpen;
  for (int attempts = 0; attempts < 16; ++attempts) {
    can_frame k;
    const ssize_t n = ::recv(fd_, &k, sizeof k, MSG_DONTWAIT);
    if (n < 0) {
      const int e = errno;
      if (e == EAGAIN || e == EWOULDBLOCK) return CanStatus::kEmpty;
      if (e == EINTR) continue;
      last_errno_ = e;
      return CanStatus::kIoError;
    }
    if (n != static_cast<ssize_t>(sizeof k)) continue;  // not a classic frame
    if (socketcan::from_kernel(k, out)) return CanStatus::kOk;
  }
  return CanStatus::kEmpty;
}

}  // namespace coweld::board
