// CAN bus implementations: the in-process bus (FIFO, full / empty, two threads), the
// cannelloni UDP framing against hand-made datagrams, and a UDP round trip on 127.0.0.1.
#include "support/alloc_counter.hpp"
#include "board/linux/udp_datagram.hpp"
#include "board/sim/inproc_can_bus.hpp"
#include "firmware/fieldbus/udp_can_bus.hpp"

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstring>
#include <thread>
#include <vector>

namespace coweld {
namespace {

using fw::UdpCanBus;
using sim::InprocCanBus;

CanFrame frame(std::uint16_t id, std::vector<std::uint8_t> bytes) {
  return make_can_frame(id, bytes);
}

TEST(InprocCanBus, CarriesFramesBothWaysInOrder) {
  InprocCanBus bus;
  CanFrame f;
  EXPECT_EQ(bus.master().receive(f), CanStatus::kEmpty);
  EXPECT_EQ(bus.device().receive(f), CanStatus::kEmpty);
  ASSERT_EQ(bus.master().send(frame(0x201, {1, 2, 3})), CanStatus::kOk);
  ASSERT_EQ(bus.master().send(frame(0x080, {})), CanStatus::kOk);
  ASSERT_EQ(bus.device().send(frame(0x181, {9})), CanStatus::kOk);
  ASSERT_EQ(bus.device().receive(f), CanStatus::kOk);
  EXPECT_EQ(f, frame(0x201, {1, 2, 3}));
  ASSERT_EQ(bus.device().receive(f), CanStatus::kOk);
  EXPECT_EQ(f, frame(0x080, {}));
  EXPECT_EQ(bus.device().receive(f), CanStatus::kEmpty);
  ASSERT_EQ(bus.master().receive(f), CanStatus::kOk);
  EXPECT_EQ(f, frame(0x181, {9}));
}

TEST(InprocCanBus, FullAndInvalidAreReported) {
  InprocCanBus bus;
  for (std::size_t i = 0; i < InprocCanBus::kCapacity; ++i)
    ASSERT_EQ(bus.master().send(frame(static_cast<std::uint16_t>(i), {})), CanStatus::kOk);
  EXPECT_EQ(bus.master().send(frame(0x7FF, {})), CanStatus::kFull);
  EXPECT_EQ(bus.master().dropped(), 1u);
  CanFrame bad;
  bad.id = 0x800;
  EXPECT_EQ(bus.device().send(bad), CanStatus::kInvalid);
  bad.id = 0x100;
  bad.dlc = 9;
  EXPECT_EQ(bus.device().send(bad), CanStatus::kInvalid);
  bad.dlc = 0;
  bad.error = true;  // error reports come from controllers, not from senders
  EXPECT_EQ(bus.device().send(bad), CanStatus::kInvalid);
}

TEST(InprocCanBus, TwoThreadsLoseNothing) {
  InprocCanBus bus;
  constexpr int kFrames = 20000;
  std::thread producer([&] {
    for (int i = 0; i < kFrames;) {
      CanFrame f = frame(0x181, {});
      f.dlc = 4;
      std::memcpy(f.data.data(), &i, 4);
      if (bus.device().send(f) == CanStatus::kOk) ++i;
      else std::this_thread::yield();
    }
  });
  int expected = 0;
  CanFrame f;
  while (expected < kFrames) {
    if (bus.master().receive(f) != CanStatus::kOk) {
      std::this_thread::yield();
      continue;
    }
    int value = -1;
    std::memcpy(&value, f.data.data(), 4);
    ASSERT_EQ(value, expected);
    ++expected;
  }
  producer.join();
}

// ---- cannelloni framing -----------------------------------------------------------------------

TEST(Cannelloni, EncodeMatchesHandMadeDatagram) {
  const std::array<CanFrame, 2> frames{frame(0x123, {0xDE, 0xAD, 0xBE}), frame(0x080, {})};
  std::array<std::uint8_t, 64> out{};
  const std::size_t n = cannelloni::encode(frames, 7, out);
  const std::vector<std::uint8_t> expected{
      0x02, 0x00, 0x07, 0x00, 0x02,                    // version 2, DATA, seq 7, count 2
      0x00, 0x00, 0x01, 0x23, 0x03, 0xDE, 0xAD, 0xBE,  // id 0x123 (BE), len 3, data
      0x00, 0x00, 0x00, 0x80, 0x00,                    // id 0x080, len 0
  };
  ASSERT_EQ(n, expected.size());
  EXPECT_EQ(std::vector<std::uint8_t>(out.begin(), out.begin() + static_cast<long>(n)), expected);
  // Too small a buffer: nothing.
  EXPECT_EQ(cannelloni::encode(frames, 7, std::span<std::uint8_t>(out.data(), 12)), 0u);
  // An error frame carries the ERR flag.
  CanFrame err;
  err.error = true;
  err.id = kCanErrBusOff;
  err.dlc = 8;
  ASSERT_EQ(cannelloni::encode({&err, 1}, 0, out), 5u + 5u + 8u);
  EXPECT_EQ(out[5], 0x20);
  EXPECT_EQ(out[8], 0x40);
}

TEST(Cannelloni, DecodeHandMadeDatagramWithEveryKindOfFrame) {
  const std::vector<std::uint8_t> d{
      0x02, 0x00, 0x2A, 0x00, 0x05,                          // seq 42, 5 frames
      0x00, 0x00, 0x01, 0x85, 0x06, 1, 2, 3, 4, 5, 6,        // TPDO1 node 5, 6 bytes
      0x80, 0x01, 0x23, 0x45, 0x02, 0xAA, 0xBB,              // extended id: skipped
      0x40, 0x00, 0x07, 0x01, 0x01,                          // remote frame, dlc 1, no data: skipped
      0x00, 0x00, 0x01, 0x81, 0x82, 0x00, 0x11, 0x22,        // CAN FD (len | 0x80, flags): skipped
      0x20, 0x00, 0x00, 0x04, 0x08, 0, 0, 0, 0, 0, 0, 0, 9,  // error frame (controller problem)
  };
  std::array<CanFrame, 8> out{};
  const cannelloni::DecodeResult r = cannelloni::decode(d, out);
  EXPECT_EQ(r.status, cannelloni::DecodeStatus::kOk);
  EXPECT_EQ(r.seq_no, 42);
  ASSERT_EQ(r.frames, 2u);
  EXPECT_EQ(r.skipped, 3u);
  EXPECT_EQ(out[0], frame(0x185, {1, 2, 3, 4, 5, 6}));
  EXPECT_TRUE(out[1].error);
  EXPECT_EQ(out[1].id, kCanErrController);
  EXPECT_EQ(out[1].data[7], 9);

  // Truncated: the frames before the cut are kept.
  const std::vector<std::uint8_t> cut(d.begin(), d.begin() + 20);
  const auto t = cannelloni::decode(cut, out);
  EXPECT_EQ(t.status, cannelloni::DecodeStatus::kTruncated);
  EXPECT_EQ(t.frames, 1u);
  // Header problems.
  std::vector<std::uint8_t> bad = d;
  bad[0] = 1;
  EXPECT_EQ(cannelloni::decode(bad, out).status, cannelloni::DecodeStatus::kWrongVersion);
  bad[0] = 2;
  bad[1] = 1;  // ACK
  EXPECT_EQ(cannelloni::decode(bad, out).status, cannelloni::DecodeStatus::kWrongOpCode);
  EXPECT_EQ(cannelloni::decode(std::span<const std::uint8_t>(d.data(), 4), out).status,
            cannelloni::DecodeStatus::kTooShort);
  // More frames than `out` holds: the rest is skipped, not written.
  const auto small = cannelloni::decode(d, std::span<CanFrame>(out.data(), 1));
  EXPECT_EQ(small.frames, 1u);
  EXPECT_EQ(small.skipped, 4u);
}

TEST(Cannelloni, EncodeDecodeRoundTrip) {
  std::vector<CanFrame> frames;
  for (int i = 0; i < 100; ++i) {
    std::vector<std::uint8_t> bytes(static_cast<std::size_t>(i % 9));
    for (std::size_t k = 0; k < bytes.size(); ++k) bytes[k] = static_cast<std::uint8_t>(i * 7 + k);
    frames.push_back(frame(static_cast<std::uint16_t>((i * 37) & 0x7FF), bytes));
  }
  std::array<std::uint8_t, cannelloni::kMaxDatagram> buf{};
  const std::size_t n = cannelloni::encode(frames, 200, buf);
  ASSERT_GT(n, 0u);
  std::array<CanFrame, 128> out{};
  const auto r = cannelloni::decode(std::span<const std::uint8_t>(buf.data(), n), out);
  ASSERT_EQ(r.status, cannelloni::DecodeStatus::kOk);
  ASSERT_EQ(r.frames, frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) EXPECT_EQ(out[i], frames[i]) << i;
}

// ---- UDP on 127.0.0.1 -------------------------------------------------------------------------

CanStatus receive_within(CanBus& bus, CanFrame& f) {
  for (int i = 0; i < 2000; ++i) {  // loopback delivers at once; this only bounds the wait
    const CanStatus s = bus.receive(f);
    if (s != CanStatus::kEmpty) return s;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return CanStatus::kEmpty;
}

TEST(UdpCanBus, RoundTripOnLoopback) {
  board::UdpDatagram la, lb;  // the sockets outlive the buses
  UdpCanBus a, b;
  CanFrame f;
  EXPECT_EQ(a.send(frame(0x80, {})), CanStatus::kNotOpen);
  ASSERT_EQ(a.open(la, "127.0.0.1", 0), CanStatus::kOk);
  ASSERT_EQ(b.open(lb, "127.0.0.1", 0), CanStatus::kOk);
  EXPECT_EQ(a.send(frame(0x80, {})), CanStatus::kNotOpen);  // no peer yet
  ASSERT_EQ(a.set_peer("127.0.0.1", b.local_port()), CanStatus::kOk);
  ASSERT_EQ(b.set_peer("127.0.0.1", a.local_port()), CanStatus::kOk);
  EXPECT_EQ(a.receive(f), CanStatus::kEmpty);

  const std::vector<CanFrame> to_b{frame(0x201, {0x0F, 0, 1, 2, 3, 4}), frame(0x080, {}),
                                   frame(0x000, {0x01, 0x00})};
  for (const CanFrame& x : to_b) ASSERT_EQ(a.send(x), CanStatus::kOk);
  for (const CanFrame& x : to_b) {
    ASSERT_EQ(receive_within(b, f), CanStatus::kOk);
    EXPECT_EQ(f, x);
  }
  const CanFrame reply = frame(0x181, {0x37, 0x02, 0xFF, 0xFF, 0xFF, 0x7F});
  ASSERT_EQ(b.send(reply), CanStatus::kOk);
  ASSERT_EQ(receive_within(a, f), CanStatus::kOk);
  EXPECT_EQ(f, reply);
  EXPECT_EQ(b.sequence_gaps(), 0u);
  EXPECT_EQ(b.bad_datagrams(), 0u);
  CanFrame bad;
  bad.id = 0x900;
  EXPECT_EQ(a.send(bad), CanStatus::kInvalid);
}

TEST(UdpCanBus, ReadsACannelloniPeersBatchedDatagram) {
  board::UdpDatagram link;
  UdpCanBus bus;
  ASSERT_EQ(bus.open(link, "127.0.0.1", 0), CanStatus::kOk);
  const int peer = ::socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(peer, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = 0;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(peer, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
  socklen_t len = sizeof addr;
  ASSERT_EQ(::getsockname(peer, reinterpret_cast<sockaddr*>(&addr), &len), 0);
  ASSERT_EQ(bus.set_peer("127.0.0.1", ntohs(addr.sin_port)), CanStatus::kOk);

  sockaddr_in to{};
  to.sin_family = AF_INET;
  to.sin_port = htons(bus.local_port());
  to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const auto send_raw = [&](const std::vector<std::uint8_t>& d) {
    ASSERT_EQ(::sendto(peer, d.data(), d.size(), 0, reinterpret_cast<const sockaddr*>(&to), sizeof to),
              static_cast<ssize_t>(d.size()));
  };
  // Two TPDOs in one datagram (seq 10), then seq 12 (11 lost), then garbage.
  send_raw({0x02, 0x00, 10, 0x00, 0x02, 0, 0, 0x01, 0x81, 0x02, 0xAA, 0xBB, 0, 0, 0x01, 0x82, 0x00});
  send_raw({0x02, 0x00, 12, 0x00, 0x01, 0, 0, 0x07, 0x01, 0x01, 0x05});
  send_raw({0x09, 0x09});
  CanFrame f;
  ASSERT_EQ(receive_within(bus, f), CanStatus::kOk);
  EXPECT_EQ(f, frame(0x181, {0xAA, 0xBB}));
  ASSERT_EQ(receive_within(bus, f), CanStatus::kOk);
  EXPECT_EQ(f, frame(0x182, {}));
  ASSERT_EQ(receive_within(bus, f), CanStatus::kOk);
  EXPECT_EQ(f, frame(0x701, {0x05}));
  EXPECT_EQ(bus.sequence_gaps(), 1u);
  // the garbage datagram is counted and skipped
  for (int i = 0; i < 200 && bus.bad_datagrams() == 0; ++i) {
    EXPECT_EQ(bus.receive(f), CanStatus::kEmpty);
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  EXPECT_EQ(bus.bad_datagrams(), 1u);
  ::close(peer);
}

TEST(UdpCanBusAlloc, SendAndReceiveAllocateNothing) {
  board::UdpDatagram la, lb;  // the sockets outlive the buses
  UdpCanBus a, b;
  ASSERT_EQ(a.open(la, "127.0.0.1", 0), CanStatus::kOk);
  ASSERT_EQ(b.open(lb, "127.0.0.1", 0), CanStatus::kOk);
  ASSERT_EQ(a.set_peer("127.0.0.1", b.local_port()), CanStatus::kOk);
  ASSERT_EQ(b.set_peer("127.0.0.1", a.local_port()), CanStatus::kOk);
  const CanFrame x = make_can_frame(0x201, std::array<std::uint8_t, 6>{1, 2, 3, 4, 5, 6});
  long allocations = 0;
  int received = 0;
  for (int i = 0; i < 200; ++i) {
    CanFrame f;
    test::AllocCounter counter;
    a.send(x);
    while (b.receive(f) == CanStatus::kOk) ++received;
    allocations += counter.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_GT(received, 0);
}

TEST(InprocCanBusAlloc, SendAndReceiveAllocateNothing) {
  InprocCanBus bus;
  const CanFrame x = make_can_frame(0x201, std::array<std::uint8_t, 6>{1, 2, 3, 4, 5, 6});
  CanFrame f;
  test::AllocCounter counter;
  for (int i = 0; i < 1000; ++i) {
    bus.master().send(x);
    bus.device().receive(f);
  }
  EXPECT_EQ(counter.count(), 0);
}

}  // namespace
}  // namespace coweld
