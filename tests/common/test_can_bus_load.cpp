// CAN bus load: worst-case frame times (against a bit-level stuffing simulation and hand
// figures) and the load of the paper's 6-axis and 18-axis configurations at 1 Mbit/s.
#include "common/fieldbus/can_bus_load.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace coweld {
namespace {

// Reference: count stuff bits by applying the CAN rule (after 5 equal bits insert the
// opposite bit, which starts the next run) to a bit sequence.
int stuff_bits(const std::vector<int>& bits) {
  int stuffed = 0, run = 0, last = -1;
  for (const int b : bits) {
    if (b == last) {
      ++run;
    } else {
      last = b;
      run = 1;
    }
    if (run == 5) {
      ++stuffed;
      last = 1 - b;  // the stuff bit
      run = 1;
    }
  }
  return stuffed;
}
// The worst case for L stuffable bits: 5 equal bits, then runs of 4 that continue each stuff
// bit (0000 0 | 1111 | 0000 ...: every stuff bit plus 4 data bits makes the next run of 5).
std::vector<int> worst_sequence(int length) {
  std::vector<int> bits;
  for (int i = 0; i < 5 && i < length; ++i) bits.push_back(0);
  int value = 1;
  while (static_cast<int>(bits.size()) < length) {
    for (int i = 0; i < 4 && static_cast<int>(bits.size()) < length; ++i) bits.push_back(value);
    value = 1 - value;
  }
  return bits;
}

TEST(CanBusLoad, FrameBitsMatchHandFiguresAndStuffingSimulation) {
  // 47 + 8n + floor((34 + 8n - 1) / 4)
  EXPECT_EQ(can_frame_bits_worst(0), 55);   // 47 + 0 + 8    (SYNC)
  EXPECT_EQ(can_frame_bits_worst(1), 65);   // 47 + 8 + 10   (heartbeat)
  EXPECT_EQ(can_frame_bits_worst(6), 115);  // 47 + 48 + 20  (our PDOs)
  EXPECT_EQ(can_frame_bits_worst(8), 135);  // 47 + 64 + 24
  EXPECT_DOUBLE_EQ(can_frame_time_worst(8, 1e6), 135e-6);  // 0.135 ms at 1 Mbit/s
  EXPECT_DOUBLE_EQ(can_frame_time_worst(0, 500e3), 110e-6);
  for (int n = 0; n <= 8; ++n) {
    const int stuffable = 34 + 8 * n;  // SOF .. CRC
    EXPECT_EQ(can_frame_bits_worst(n), 47 + 8 * n + stuff_bits(worst_sequence(stuffable))) << n;
    // and no other sequence does worse: all-zero and alternating are the other extremes
    EXPECT_LE(stuff_bits(std::vector<int>(static_cast<std::size_t>(stuffable), 0)),
              can_frame_bits_worst(n) - 47 - 8 * n);
  }
}

TEST(CanBusLoad, SixAxesAtOneMegabit) {
  CanBusLoadConfig c;  // 6 axes, 1 Mbit/s, SYNC 0 bytes, RPDO and TPDO 6 bytes
  // SYNC 55 + 6 x RPDO 115 + 6 x TPDO 115 = 1435 bits = 1.435 ms per cycle; the rough
  // "about 1.6 ms" estimate takes 13 frames at 0.11..0.135 ms (1.43..1.76 ms).
  const CanBusLoad l = can_bus_load(c, 5e-3);
  EXPECT_EQ(l.bits_per_cycle, 1435);
  EXPECT_DOUBLE_EQ(l.busy_per_cycle, 1.435e-3);
  EXPECT_NEAR(l.load, 0.287, 1e-12);  // 1.435 / 5
  EXPECT_NEAR(can_bus_load(c, 4e-3).load, 0.35875, 1e-12);
  EXPECT_NEAR(can_bus_load(c, 2e-3).load, 0.7175, 1e-12);  // above a 70 % limit
  // Shortest cycle at 70 %: 1435 bits / (0.7 x 1e6 bit/s) = 2.05 ms.
  EXPECT_NEAR(shortest_feasible_period(c, 0.7), 2.05e-3, 1e-12);

  // Heartbeats of the 6 drives every 100 ms: 6 x 65 bits / 0.1 s = 3900 bit/s, i.e. 19.5
  // bits per 5 ms cycle: load (1435 + 19.5) / 5000 = 29.09 %.
  c.heartbeat_period = 0.1;
  const CanBusLoad h = can_bus_load(c, 5e-3);
  EXPECT_DOUBLE_EQ(h.heartbeat_bits_per_s, 3900.0);
  EXPECT_NEAR(h.load, 1454.5 / 5000.0, 1e-12);
  // T_min = 1435 / (700000 - 3900) = 2.0615 ms, and the load there is the limit.
  const double t_min = shortest_feasible_period(c, 0.7);
  EXPECT_NEAR(t_min, 1435.0 / 696100.0, 1e-12);
  EXPECT_NEAR(can_bus_load(c, t_min).load, 0.7, 1e-12);
  EXPECT_TRUE(can_bus_load_problem(c, t_min * 1.001, 0.7).empty());
  EXPECT_FALSE(can_bus_load_problem(c, t_min * 0.999, 0.7).empty());
}

TEST(CanBusLoad, EighteenAxesOnThreeBusesPass) {
  // The paper's 18 axes, one bus per robot: 3 buses of 6 axes, each 1435 bits per cycle
  // (28.7 % at 5 ms), 4305 bits in all.
  std::vector<CanBusLoadConfig> buses(3);
  buses[0].bus = "robot1";
  buses[1].bus = "robot2";
  buses[2].bus = "robot3";
  int total = 0;
  for (const auto& b : buses) {
    EXPECT_NEAR(can_bus_load(b, 5e-3).load, 0.287, 1e-12);
    total += can_bus_load(b, 5e-3).bits_per_cycle;
  }
  EXPECT_EQ(total, 4305);
  EXPECT_NO_THROW(check_can_bus_load(buses, 5e-3, 0.7));
  EXPECT_NO_THROW(check_can_bus_load(buses, 4e-3, 0.7));
  // 2 ms: 71.75 % on each bus > 70 %, refused naming the first bus.
  try {
    check_can_bus_load(buses, 2e-3, 0.7);
    FAIL() << "2 ms with 6 axes per bus should exceed 70 %";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("robot1"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("load 71."), std::string::npos) << e.what();  // 71.75 %
  }
}

TEST(CanBusLoad, EighteenAxesOnOneBusRefusedWithAClearMessage) {
  // 18 axes on one bus: 55 + 18 x 230 = 4195 bits = 4.195 ms per 5 ms cycle = 83.9 %.
  CanBusLoadConfig c;
  c.bus = "can0";
  c.axes = 18;
  const CanBusLoad l = can_bus_load(c, 5e-3);
  EXPECT_EQ(l.bits_per_cycle, 4195);
  EXPECT_NEAR(l.load, 0.839, 1e-12);
  const std::vector<CanBusLoadConfig> one{c};
  try {
    check_can_bus_load(one, 5e-3, 0.7);
    FAIL() << "18 axes on one bus at 5 ms should be refused";
  } catch (const std::runtime_error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("'can0'"), std::string::npos) << msg;
    EXPECT_NE(msg.find("83.9 %"), std::string::npos) << msg;
    EXPECT_NE(msg.find("limit 70.0 %"), std::string::npos) << msg;
    EXPECT_NE(msg.find("18 axes"), std::string::npos) << msg;
    // shortest feasible: 4195 / 700000 = 5.993 ms
    EXPECT_NE(msg.find("5.993 ms"), std::string::npos) << msg;
  }
  EXPECT_NEAR(shortest_feasible_period(c, 0.7), 4195.0 / 700000.0, 1e-15);
  EXPECT_NO_THROW(check_can_bus_load(one, 6e-3, 0.7));  // 69.9 %
}

TEST(CanBusLoad, InvalidArgumentsAreReported) {
  CanBusLoadConfig c;
  EXPECT_FALSE(can_bus_load_problem(c, 0.0, 0.7).empty());
  EXPECT_FALSE(can_bus_load_problem(c, 5e-3, 0.0).empty());
  c.bitrate = 0;
  EXPECT_FALSE(can_bus_load_problem(c, 5e-3, 0.7).empty());
  c.bitrate = 1e6;
  c.heartbeat_period = 1e-4;  // 6 x 65 bits every 0.1 ms: 3.9 Mbit/s of heartbeats alone
  EXPECT_TRUE(std::isinf(shortest_feasible_period(c, 0.7)));
}

}  // namespace
}  // namespace coweld
