// SocketCAN port: receive filters and frame conversions (pure, always run), and a loopback
// exchange on vcan0 when the kernel has AF_CAN and the interface exists (skipped otherwise:
// this build machine's kernel has no AF_CAN, socket() fails with EAFNOSUPPORT).
#include "board/linux/socketcan_bus.hpp"

#include "common/fieldbus/cia402.hpp"

#include <gtest/gtest.h>
#include <linux/can/error.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>

namespace coweld::board {
namespace {

TEST(SocketCan, FiltersAcceptExactlyTheNodesFrames) {
  const std::array<std::uint8_t, 2> nodes{1, 42};
  std::array<can_filter, 8> f{};
  ASSERT_EQ(socketcan::make_filters(nodes, f), 8u);
  const std::uint32_t expected[] = {0x181, 0x081, 0x581, 0x701, 0x1AA, 0x0AA, 0x5AA, 0x72A};
  for (std::size_t i = 0; i < 8; ++i) {
    EXPECT_EQ(f[i].can_id, expected[i]) << i;
    EXPECT_EQ(f[i].can_mask, CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG) << i;
  }
  // The kernel's rule: accept when (received_id & mask) == (filter_id & mask).
  const auto accepted = [&](canid_t id) {
    for (const can_filter& x : f)
      if ((id & x.can_mask) == (x.can_id & x.can_mask)) return true;
    return false;
  };
  EXPECT_TRUE(accepted(0x181));
  EXPECT_TRUE(accepted(0x72A));
  EXPECT_FALSE(accepted(0x182));                 // another node
  EXPECT_FALSE(accepted(0x201));                 // an RPDO (ours, echoed)
  EXPECT_FALSE(accepted(0x181 | CAN_EFF_FLAG));  // extended id
  EXPECT_FALSE(accepted(0x181 | CAN_RTR_FLAG));  // remote request
  std::array<can_filter, 7> small{};
  EXPECT_EQ(socketcan::make_filters(nodes, small), 0u);
  const std::array<std::uint8_t, 1> bad{0};
  EXPECT_EQ(socketcan::make_filters(bad, f), 0u);
}

TEST(SocketCan, FrameConversions) {
  CanFrame ours = make_can_frame(0x185, std::array<std::uint8_t, 3>{1, 2, 3});
  can_frame k{};
  socketcan::to_kernel(ours, k);
  EXPECT_EQ(k.can_id, 0x185u);
  EXPECT_EQ(k.len, 3);
  EXPECT_EQ(k.data[2], 3);
  CanFrame back;
  ASSERT_TRUE(socketcan::from_kernel(k, back));
  EXPECT_EQ(back, ours);

  can_frame err{};
  err.can_id = CAN_ERR_FLAG | CAN_ERR_BUSOFF;
  err.len = 8;
  ASSERT_TRUE(socketcan::from_kernel(err, back));
  EXPECT_TRUE(back.error);
  EXPECT_EQ(back.id, kCanErrBusOff);

  can_frame eff{};
  eff.can_id = CAN_EFF_FLAG | 0x12345;
  EXPECT_FALSE(socketcan::from_kernel(eff, back));
  can_frame rtr{};
  rtr.can_id = CAN_RTR_FLAG | 0x701;
  EXPECT_FALSE(socketcan::from_kernel(rtr, back));
}

TEST(SocketCan, UnopenedBusReportsNotOpen) {
  SocketCanBus bus;
  CanFrame f;
  EXPECT_EQ(bus.send(f), CanStatus::kNotOpen);
  EXPECT_EQ(bus.receive(f), CanStatus::kNotOpen);
  const std::array<std::uint8_t, 1> nodes{1};
  EXPECT_EQ(bus.open("an-interface-name-longer-than-ifnamsiz", nodes), CanStatus::kInvalid);
}

TEST(SocketCan, LoopbackOnVcan0) {
  const std::array<std::uint8_t, 1> nodes{1};
  SocketCanBus master;
  const CanStatus s = master.open("vcan0", nodes);
  if (s == CanStatus::kUnsupported)
    GTEST_SKIP() << "no SocketCAN in this kernel (socket(PF_CAN) failed: " << std::strerror(master.last_errno())
                 << "); load can + can_raw and create vcan0 to run this test";
  if (s == CanStatus::kInvalid)
    GTEST_SKIP() << "no vcan0 interface (ip link add dev vcan0 type vcan && ip link set up vcan0)";
  ASSERT_EQ(s, CanStatus::kOk) << std::strerror(master.last_errno());
  SocketCanBus drive;
  ASSERT_EQ(drive.open("vcan0", {}), CanStatus::kOk) << std::strerror(drive.last_errno());

  CanFrame f;
  while (master.receive(f) == CanStatus::kOk) {}  // stale traffic
  ASSERT_EQ(drive.send(cia402::make_tpdo1(2, {0x0237, 7})), CanStatus::kOk);  // filtered out
  const CanFrame tpdo = cia402::make_tpdo1(1, {0x0237, -5});
  ASSERT_EQ(drive.send(tpdo), CanStatus::kOk);
  CanStatus r = CanStatus::kEmpty;
  for (int i = 0; i < 2000 && r == CanStatus::kEmpty; ++i) {
    r = master.receive(f);
    if (r == CanStatus::kEmpty) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_EQ(r, CanStatus::kOk);
  EXPECT_EQ(f, tpdo);  // node 2's TPDO did not pass the filter
}

}  // namespace
}  // namespace coweld::board
