// The datagram port (board/datagram.hpp) in its two implementations, held to the same
// contract: board/linux/udp_datagram (a UDP socket on loopback) and board/sim/inproc_datagram
// (an in-process pipe). Whole datagrams or nothing, the true length of an oversized one, an
// unconnected endpoint answering its last sender, and no allocation on send or receive.

#include "board/linux/udp_datagram.hpp"
#include "board/sim/inproc_datagram.hpp"
#include "support/alloc_counter.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <cstring>

namespace coweld::board {
namespace {

using Bytes = std::array<std::uint8_t, 8>;
constexpr Bytes kHello{1, 2, 3, 4, 5, 6, 7, 8};

TEST(UdpDatagram, ConnectedPairCarriesWholeDatagramsBothWays) {
  UdpDatagram a, b;
  ASSERT_EQ(a.open("127.0.0.1", 0), DatagramStatus::kOk);
  ASSERT_EQ(b.open("127.0.0.1", 0), DatagramStatus::kOk);
  ASSERT_NE(a.local_port(), 0);
  ASSERT_EQ(a.connect("127.0.0.1", b.local_port()), DatagramStatus::kOk);
  ASSERT_EQ(b.connect("127.0.0.1", a.local_port()), DatagramStatus::kOk);

  std::array<std::uint8_t, 16> buf{};
  std::size_t n = 99;
  EXPECT_EQ(b.receive(buf, n), DatagramStatus::kEmpty);
  EXPECT_EQ(n, 0u);
  ASSERT_EQ(a.send(kHello), DatagramStatus::kOk);
  ASSERT_EQ(b.receive(buf, n), DatagramStatus::kOk);
  EXPECT_EQ(n, kHello.size());
  EXPECT_EQ(std::memcmp(buf.data(), kHello.data(), n), 0);
  ASSERT_EQ(b.send(std::span<const std::uint8_t>(kHello.data(), 3)), DatagramStatus::kOk);
  ASSERT_EQ(a.receive(buf, n), DatagramStatus::kOk);
  EXPECT_EQ(n, 3u);
}

TEST(UdpDatagram, OversizedDatagramReportsItsTrueLength) {
  UdpDatagram a, b;
  ASSERT_EQ(a.open("127.0.0.1", 0), DatagramStatus::kOk);
  ASSERT_EQ(b.open("127.0.0.1", 0), DatagramStatus::kOk);
  ASSERT_EQ(a.connect("127.0.0.1", b.local_port()), DatagramStatus::kOk);
  ASSERT_EQ(a.send(kHello), DatagramStatus::kOk);
  std::array<std::uint8_t, 4> small{};
  std::size_t n = 0;
  EXPECT_EQ(b.receive(small, n), DatagramStatus::kTruncated);
  EXPECT_EQ(n, kHello.size());
}

TEST(UdpDatagram, UnconnectedEndpointAnswersItsLastSender) {
  UdpDatagram server, client;
  ASSERT_EQ(server.open("127.0.0.1", 0), DatagramStatus::kOk);
  ASSERT_EQ(client.open(nullptr, 0), DatagramStatus::kOk);
  EXPECT_EQ(server.send(kHello), DatagramStatus::kNotOpen);  // nobody asked yet
  ASSERT_EQ(client.connect("127.0.0.1", server.local_port()), DatagramStatus::kOk);
  ASSERT_EQ(client.send(kHello), DatagramStatus::kOk);
  std::array<std::uint8_t, 16> buf{};
  std::size_t n = 0;
  ASSERT_EQ(server.receive(buf, n), DatagramStatus::kOk);
  ASSERT_EQ(server.send(std::span<const std::uint8_t>(kHello.data(), 2)), DatagramStatus::kOk);
  ASSERT_EQ(client.receive(buf, n), DatagramStatus::kOk);
  EXPECT_EQ(n, 2u);
}

TEST(UdpDatagram, BadAddressesAndClosedEndpointsAreStatusCodes) {
  UdpDatagram d;
  std::array<std::uint8_t, 4> buf{};
  std::size_t n = 0;
  EXPECT_EQ(d.send(kHello), DatagramStatus::kNotOpen);
  EXPECT_EQ(d.receive(buf, n), DatagramStatus::kNotOpen);
  EXPECT_EQ(d.open("localhost", 0), DatagramStatus::kBadAddress);  // no name lookup
  ASSERT_EQ(d.open("127.0.0.1", 0), DatagramStatus::kOk);
  EXPECT_EQ(d.connect("127.0.0", 4000), DatagramStatus::kBadAddress);
  EXPECT_EQ(d.connect("127.0.0.1", 0), DatagramStatus::kBadAddress);
  d.close();
  EXPECT_FALSE(d.is_open());
  EXPECT_EQ(d.connect("127.0.0.1", 4000), DatagramStatus::kNotOpen);
}

TEST(UdpDatagram, APeerThatIsGoneIsRefusedNotFatal) {
  UdpDatagram gone;
  ASSERT_EQ(gone.open("127.0.0.1", 0), DatagramStatus::kOk);
  const std::uint16_t port = gone.local_port();
  gone.close();
  UdpDatagram d;
  ASSERT_EQ(d.open("127.0.0.1", 0), DatagramStatus::kOk);
  ASSERT_EQ(d.connect("127.0.0.1", port), DatagramStatus::kOk);
  ASSERT_EQ(d.send(kHello), DatagramStatus::kOk);  // the ICMP report comes back later
  std::array<std::uint8_t, 16> buf{};
  std::size_t n = 0;
  const DatagramStatus st = d.receive(buf, n);
  EXPECT_TRUE(st == DatagramStatus::kRefused || st == DatagramStatus::kEmpty) << to_string(st);
  if (st == DatagramStatus::kRefused) {
    EXPECT_NE(d.last_error(), 0);
  }
  EXPECT_EQ(d.receive(buf, n), DatagramStatus::kEmpty);  // reported once, then drained
}

TEST(InprocDatagramPipe, CarriesWholeDatagramsAndReportsFullAndOversize) {
  sim::InprocDatagramPipe pipe;
  auto& a = pipe.a();
  auto& b = pipe.b();
  EXPECT_EQ(a.send(kHello), DatagramStatus::kNotOpen);
  ASSERT_EQ(a.open(nullptr, 0), DatagramStatus::kOk);
  ASSERT_EQ(b.open("127.0.0.1", 49152), DatagramStatus::kOk);
  EXPECT_EQ(b.local_port(), 49152);
  EXPECT_EQ(a.connect("127.0.0.1", 49152), DatagramStatus::kOk);

  std::array<std::uint8_t, 16> buf{};
  std::size_t n = 0;
  EXPECT_EQ(b.receive(buf, n), DatagramStatus::kEmpty);
  ASSERT_EQ(a.send(kHello), DatagramStatus::kOk);
  ASSERT_EQ(b.receive(buf, n), DatagramStatus::kOk);
  EXPECT_EQ(n, kHello.size());
  EXPECT_EQ(std::memcmp(buf.data(), kHello.data(), n), 0);

  ASSERT_EQ(b.send(kHello), DatagramStatus::kOk);
  std::array<std::uint8_t, 4> small{};
  EXPECT_EQ(a.receive(small, n), DatagramStatus::kTruncated);
  EXPECT_EQ(n, kHello.size());

  std::array<std::uint8_t, sim::InprocDatagramPipe::kMaxSize + 1> big{};
  EXPECT_EQ(a.send(big), DatagramStatus::kError);
  for (std::size_t i = 0; i < sim::InprocDatagramPipe::kCapacity; ++i) ASSERT_EQ(a.send(kHello), DatagramStatus::kOk);
  EXPECT_EQ(a.send(kHello), DatagramStatus::kFull);
  EXPECT_EQ(a.dropped(), 2u);
}

TEST(DatagramAlloc, SendAndReceiveAllocateNothing) {
  UdpDatagram x, y;
  ASSERT_EQ(x.open("127.0.0.1", 0), DatagramStatus::kOk);
  ASSERT_EQ(y.open("127.0.0.1", 0), DatagramStatus::kOk);
  ASSERT_EQ(x.connect("127.0.0.1", y.local_port()), DatagramStatus::kOk);
  sim::InprocDatagramPipe pipe;
  ASSERT_EQ(pipe.a().open(nullptr, 0), DatagramStatus::kOk);
  ASSERT_EQ(pipe.b().open(nullptr, 0), DatagramStatus::kOk);
  std::array<std::uint8_t, 16> buf{};
  std::size_t n = 0;
  test::AllocCounter counter;
  for (int i = 0; i < 100; ++i) {
    ASSERT_EQ(x.send(kHello), DatagramStatus::kOk);
    ASSERT_EQ(y.receive(buf, n), DatagramStatus::kOk);
    ASSERT_EQ(pipe.a().send(kHello), DatagramStatus::kOk);
    ASSERT_EQ(pipe.b().receive(buf, n), DatagramStatus::kOk);
  }
  EXPECT_EQ(counter.count(), 0);
}

}  // namespace
}  // namespace coweld::board
