// The CiA 401 I/O module driver (firmware/fieldbus/cia401_io.hpp) against the simulated module
// (board/sim/sim_cia401_node.hpp) over the in-process bus: bring-up by SDO and NMT, outputs
// and inputs bit by bit (with invert), the fail-safe E-stop on a stale input, a lost
// heartbeat, a node that is not operational and an open chain (exactly at the timeout, never
// before), the module's own reaction to a lost master (grippers hold, arc off), and no
// allocation per cycle. The expected error-mode bytes are written out by hand here.
#include "support/alloc_counter.hpp"
#include "board/sim/sim_cia401_node.hpp"
#include "common/fieldbus/canopen_sdo.hpp"
#include "firmware/fieldbus/cia401_io.hpp"
#include "board/sim/inproc_can_bus.hpp"

#include <gtest/gtest.h>

namespace coweld::fw {
namespace {

using sim::InprocCanBus;

constexpr double kPeriod = 0.004;
constexpr std::uint8_t kNode = 32;
constexpr std::uint32_t kHeartbeatTimeout = 12;
constexpr std::uint32_t kInputTimeout = 10;

// Outputs: gripper robot0 bit 0, gripper robot1 bit 1 (inverted), clamp bit 2, arc bit 11
// (second byte; the arc must be active-high). Inputs: part present bit 0, chain bit 1, collisions of robots 0..2
// on bits 4, 5 (inverted), 14.
Cia401IoConfig module_config() {
  Cia401IoConfig c;
  c.node = kNode;
  c.output_bytes = 2;
  c.input_bytes = 2;
  c.gripper[0] = {0, false};
  c.gripper[1] = {1, true};
  c.clamp = {2, false};
  c.arc = {11, false};
  c.rpdo_deadline_ms = 20;  // the module's watchdog: 5 cycles without RPDO1
  c.part_present = {0, false};
  c.estop_chain_ok = {1, false};
  c.collision[0] = {4, false};
  c.collision[1] = {5, true};
  c.collision[2] = {14, false};
  c.heartbeat_timeout_cycles = kHeartbeatTimeout;
  c.input_timeout_cycles = kInputTimeout;
  c.nmt_retry_cycles = 5;
  c.sdo_timeout_cycles = 5;
  c.heartbeat_producer_ms = 8;  // every other cycle
  c.tpdo_event_timer_ms = 4;    // every cycle
  return c;
}

class IoModule : public ::testing::Test {
 protected:
  IoModule() : node_(sim_config(), bus_.device()) {}

  static sim::SimCia401Config sim_config() {
    sim::SimCia401Config s;
    s.node = kNode;
    s.output_bytes = 2;
    s.input_bytes = 2;
    s.rpdo_timeout = 0.0;  // off at power-on: the bring-up sets it (0x1400:05)
    return s;
  }

  void SetUp() override {
    ASSERT_EQ(io_.configure(module_config(), bus_.master()), Cia401Status::kOk);
    // Healthy wiring: chain closed; robot1's collision input is inverted, so 1 = not tripped.
    node_.set_input(1, true);
    node_.set_input(5, true);
    node_.step(t_);  // powered on before the controller starts: its boot-up is heard while idle
    t_ += kPeriod;
  }

  /// One controller cycle (the driver) then one step of the module.
  void cycle() {
    io_.cycle();
    node_.step(t_);
    t_ += kPeriod;
  }
  void cycles(int n) {
    for (int k = 0; k < n; ++k) cycle();
  }
  bool up_within(int n) {
    for (int k = 0; k < n; ++k) {
      if (io_.phase() == Cia401Phase::kOperational && !io_.estop_input()) return true;
      cycle();
    }
    return io_.phase() == Cia401Phase::kOperational && !io_.estop_input();
  }

  InprocCanBus bus_;
  Cia401Io io_;
  sim::SimCia401Node node_;
  double t_ = 0.0;
};

TEST_F(IoModule, NothingIsSentBeforeStart) {
  cycles(20);
  EXPECT_EQ(io_.phase(), Cia401Phase::kIdle);
  EXPECT_EQ(io_.boot_ups(), 1u);  // heard, but nothing is done about it before start()
  EXPECT_EQ(node_.nmt(), cia402::NmtState::kPreOperational);
  EXPECT_EQ(node_.sdo_writes(), 0u);
  EXPECT_EQ(node_.rpdos(), 0u);
  EXPECT_TRUE(io_.estop_input());  // nothing heard: fail-safe
  EXPECT_FALSE(io_.workpiece_at_start(Pose::Identity()));
}

TEST_F(IoModule, BringUpConfiguresTheNodeThenStartsIt) {
  io_.start();
  ASSERT_TRUE(up_within(100)) << to_string(io_.phase()) << " / " << to_string(io_.trip());
  EXPECT_EQ(node_.nmt(), cia402::NmtState::kOperational);
  EXPECT_GE(io_.nmt_starts(), 1u);
  EXPECT_EQ(node_.heartbeat_ms(), 8);
  EXPECT_EQ(node_.event_timer_ms(), 4);
  // Error mode 1 = take the error value on a communication error. Byte 0: bits 0, 1
  // (grippers) and 2 (clamp) hold -> 1111 1000; byte 1: everything to its error value.
  EXPECT_EQ(node_.error_mode(0), 0xF8);
  EXPECT_EQ(node_.error_mode(1), 0xFF);
  // Error values: everything 0 (the arc is active-high: off = 0).
  EXPECT_EQ(node_.error_value(0), 0x00);
  EXPECT_EQ(node_.error_value(1), 0x00);
  EXPECT_EQ(node_.rpdo_deadline_ms(), 20);  // the module watches for a lost master
  // 0x1017, 0x1800:05, 0x1400:05, 0x1029:01, 0x6206:1..2, 0x6207:1..2, no repeats
  EXPECT_EQ(io_.sdo_writes(), 8u);
  // Idle outputs are the logical "off" levels: inverted gripper 1 at wire level 1.
  EXPECT_EQ(node_.outputs(), 1u << 1);
}

TEST_F(IoModule, OutputsReachTheNodeOneCycleLaterWithInvert) {
  io_.start();
  ASSERT_TRUE(up_within(100));
  io_.set_gripper(0, true);
  io_.set_gripper(1, true);
  io_.set_fixture_clamp(true);
  io_.set_arc(true);
  io_.set_gripper(7, true);   // no such output: ignored
  io_.set_gripper(-1, true);  // nor this
  node_.step(t_);             // nothing on the wire yet: sent at the next cycle
  EXPECT_EQ(node_.outputs(), 1u << 1);
  cycle();
  EXPECT_TRUE(node_.output(0));
  EXPECT_FALSE(node_.output(1));  // inverted: closed = 0
  EXPECT_TRUE(node_.output(2));
  EXPECT_TRUE(node_.output(11));
  EXPECT_EQ(node_.outputs(), 1u << 0 | 1u << 2 | 1u << 11);
  io_.set_gripper(1, false);
  io_.set_arc(false);
  cycle();
  EXPECT_EQ(node_.outputs(), (1u << 0) | (1u << 1) | (1u << 2));
  EXPECT_EQ(io_.output_image(), node_.outputs());
}

TEST_F(IoModule, InputsComeBackBitByBit) {
  io_.start();
  ASSERT_TRUE(up_within(100));
  EXPECT_FALSE(io_.part_present());
  EXPECT_FALSE(io_.workpiece_at_start(Pose::Identity()));
  EXPECT_EQ(io_.collision_inputs(), 0u);
  node_.set_input(0, true);
  cycles(2);
  EXPECT_TRUE(io_.part_present());
  EXPECT_TRUE(io_.workpiece_at_start(Pose::Identity()));
  node_.set_input(4, true);    // robot 0 tripped
  node_.set_input(14, true);   // robot 2 tripped
  cycles(2);
  EXPECT_EQ(io_.collision_inputs(), 0b101u);
  node_.set_input(4, false);
  node_.set_input(14, false);
  node_.set_input(5, false);   // robot 1 inverted: 0 = tripped (a broken wire trips too)
  cycles(2);
  EXPECT_EQ(io_.collision_inputs(), 0b010u);
  EXPECT_EQ(io_.input_image(), node_.inputs());
  EXPECT_FALSE(io_.estop_input());  // collisions have their own reaction
}

TEST_F(IoModule, StaleInputsTripExactlyAfterTheTimeout) {
  io_.start();
  ASSERT_TRUE(up_within(100));
  cycles(5);
  ASSERT_EQ(io_.inputs_age(), 0u);  // a TPDO1 every cycle
  node_.stop_tpdo(true);            // the heartbeat goes on: only the inputs are missing
  // The TPDO sent at the step before the stop is still read by the next cycle (age 0 there).
  int n = 0;
  while (!io_.estop_input() && n < 100) {
    cycle();
    ++n;
    if (!io_.estop_input()) {
      EXPECT_LE(io_.inputs_age(), kInputTimeout);
    }
  }
  EXPECT_EQ(n, static_cast<int>(kInputTimeout) + 2);
  EXPECT_EQ(io_.inputs_age(), kInputTimeout + 1);
  EXPECT_EQ(io_.trip(), Cia401Trip::kInputsStale);
  EXPECT_FALSE(io_.workpiece_at_start(Pose::Identity()));
  node_.stop_tpdo(false);
  cycles(2);
  EXPECT_FALSE(io_.estop_input()) << to_string(io_.trip());
}

TEST_F(IoModule, LostHeartbeatTripsWithinTheTimeoutNeverBefore) {
  io_.start();
  ASSERT_TRUE(up_within(100));
  cycles(6);
  node_.stop_heartbeat(true);  // TPDOs go on: the node is alive but not monitored any more
  int n = 0;
  while (!io_.estop_input() && n < 100) {
    cycle();
    ++n;
    if (!io_.estop_input()) {
      EXPECT_LE(io_.heartbeat_age(), kHeartbeatTimeout);
    }
  }
  // The last heartbeat came 0 or 1 cycles before the stop (period 2 cycles).
  EXPECT_GE(n, static_cast<int>(kHeartbeatTimeout));
  EXPECT_LE(n, static_cast<int>(kHeartbeatTimeout) + 1);
  EXPECT_EQ(io_.heartbeat_age(), kHeartbeatTimeout + 1);
  EXPECT_EQ(io_.trip(), Cia401Trip::kHeartbeatLost);
  // The driver assumes the module may have restarted unheard: it configures it again and
  // starts it; once the heartbeat is back the trip clears.
  const std::uint64_t writes = node_.sdo_writes();
  cycles(3);
  EXPECT_GT(node_.sdo_writes(), writes);
  node_.stop_heartbeat(false);
  EXPECT_TRUE(up_within(100)) << to_string(io_.trip());
}

TEST_F(IoModule, SilentModuleTripsAndComesBack) {
  io_.start();
  ASSERT_TRUE(up_within(100));
  node_.set_silent(true);
  int n = 0;
  while (!io_.estop_input() && n < 100) {
    cycle();
    ++n;
  }
  EXPECT_EQ(n, static_cast<int>(kInputTimeout) + 2);  // the inputs go stale first (one TPDO in flight)
  EXPECT_EQ(io_.trip(), Cia401Trip::kInputsStale);
  cycles(static_cast<int>(kHeartbeatTimeout));
  EXPECT_EQ(io_.trip(), Cia401Trip::kHeartbeatLost);
  node_.set_silent(false);
  EXPECT_TRUE(up_within(100)) << to_string(io_.trip());
}

TEST_F(IoModule, RebootedModuleIsConfiguredAndStartedAgain) {
  io_.start();
  ASSERT_TRUE(up_within(100));
  node_.reboot(t_);  // boot-up message, defaults (no heartbeat, no event timer), pre-operational
  ASSERT_EQ(node_.heartbeat_ms(), 0);
  const std::uint64_t boots = io_.boot_ups();
  cycle();
  EXPECT_TRUE(io_.estop_input());
  EXPECT_EQ(io_.boot_ups(), boots + 1);
  EXPECT_EQ(io_.phase(), Cia401Phase::kConfiguring);
  ASSERT_TRUE(up_within(100)) << to_string(io_.trip());
  EXPECT_EQ(node_.heartbeat_ms(), 8);
  EXPECT_EQ(node_.error_mode(0), 0xF8);
}

TEST_F(IoModule, NodeStoppedByAnotherMasterIsStartedAgain) {
  io_.start();
  ASSERT_TRUE(up_within(100));
  const std::uint64_t starts = io_.nmt_starts();
  // Someone (a service tool on the bus) puts the module into pre-operational.
  ASSERT_EQ(bus_.master().send(cia402::make_nmt(cia402::NmtCommand::kEnterPreOperational, kNode)), CanStatus::kOk);
  node_.step(t_);
  ASSERT_EQ(node_.nmt(), cia402::NmtState::kPreOperational);
  int n = 0;
  while (!io_.estop_input() && n < 20) {
    cycle();
    ++n;
  }
  EXPECT_LE(n, 3);  // the next heartbeat (every other cycle) says pre-operational
  EXPECT_EQ(io_.trip(), Cia401Trip::kNotOperational);
  ASSERT_TRUE(up_within(100)) << to_string(io_.trip());
  EXPECT_GT(io_.nmt_starts(), starts);
}

TEST_F(IoModule, OpenChainIsAnEstop) {
  io_.start();
  ASSERT_TRUE(up_within(100));
  node_.set_input(1, false);
  cycle();  // the node sends the change at this step
  EXPECT_FALSE(io_.estop_input());
  cycle();
  EXPECT_TRUE(io_.estop_input());
  EXPECT_EQ(io_.trip(), Cia401Trip::kChainOpen);
  node_.set_input(1, true);
  cycles(2);
  EXPECT_FALSE(io_.estop_input());
}

TEST_F(IoModule, RefusedConfigurationLatchesTheEstop) {
  node_.refuse_object(0x6206);
  io_.start();
  cycles(100);
  EXPECT_EQ(io_.phase(), Cia401Phase::kFailed);
  EXPECT_EQ(io_.trip(), Cia401Trip::kConfigFailed);
  EXPECT_TRUE(io_.estop_input());
  EXPECT_EQ(io_.failed_index(), 0x6206);
  EXPECT_EQ(io_.failed_subindex(), 1);
  EXPECT_EQ(io_.failed_abort_code(), cia402::kAbortNoObject);
  EXPECT_NE(node_.nmt(), cia402::NmtState::kOperational);  // never started
}

TEST_F(IoModule, LateModuleIsWaitedForNotFaulted) {
  node_.set_silent(true);  // still powering up: hears nothing, says nothing
  io_.start();
  cycles(60);
  EXPECT_EQ(io_.phase(), Cia401Phase::kConfiguring);
  EXPECT_EQ(io_.sdo_writes(), 60u / 5u);  // the first write, repeated every sdo_timeout_cycles
  EXPECT_EQ(node_.sdo_writes(), 0u);
  EXPECT_TRUE(io_.estop_input());
  node_.set_silent(false);
  node_.reboot(t_);  // its boot-up message
  EXPECT_TRUE(up_within(100)) << to_string(io_.phase());
  EXPECT_EQ(node_.heartbeat_ms(), 8);
}

TEST_F(IoModule, RunningModuleIsNotTrustedBeforeItsBringUp) {
  // The controller restarts, the module keeps running (operational, heartbeats, inputs): until
  // our bring-up has written its error reaction again, the E-stop stays active.
  io_.start();
  ASSERT_TRUE(up_within(100));
  ASSERT_EQ(io_.configure(module_config(), bus_.master()), Cia401Status::kOk);
  io_.start();
  bool seen_configuring = false;
  for (int k = 0; k < 100 && io_.phase() != Cia401Phase::kOperational; ++k) {
    cycle();
    if (io_.phase() != Cia401Phase::kOperational) {
      seen_configuring = seen_configuring || io_.phase() == Cia401Phase::kConfiguring;
      EXPECT_TRUE(io_.estop_input()) << "cycle " << k << " " << to_string(io_.phase());
    }
  }
  EXPECT_TRUE(seen_configuring);
  ASSERT_EQ(io_.phase(), Cia401Phase::kOperational);
  cycles(2);
  EXPECT_FALSE(io_.estop_input()) << to_string(io_.trip());
}

TEST_F(IoModule, TripTakesTheArcOffOnTheWireAtOnce) {
  io_.start();
  ASSERT_TRUE(up_within(100));
  io_.set_arc(true);
  cycle();
  ASSERT_TRUE(node_.output(11));
  node_.set_input(1, false);  // the chain opens; the controller has not reacted yet
  cycle();                    // the input arrives
  cycle();                    // tripped: the RPDO of this cycle already has the arc off
  EXPECT_TRUE(io_.estop_input());
  EXPECT_FALSE(node_.output(11));
}

TEST_F(IoModule, LostMasterGrippersHoldArcGoesOff) {
  io_.start();
  ASSERT_TRUE(up_within(100));
  io_.set_gripper(0, true);
  io_.set_gripper(1, true);
  io_.set_fixture_clamp(true);
  io_.set_arc(true);
  cycles(2);
  const std::uint64_t welding = node_.outputs();
  ASSERT_TRUE(node_.output(11));  // arc on
  // The controller stops (crash, cable): the module's watchdog fires after 5 cycles.
  for (int k = 0; k < 10; ++k) {
    node_.step(t_);
    t_ += kPeriod;
  }
  ASSERT_TRUE(node_.in_error());
  EXPECT_EQ(node_.outputs() & 0x7u, welding & 0x7u);  // both grippers and the clamp hold
  EXPECT_FALSE(node_.output(11));                     // arc off
}

TEST_F(IoModule, CyclesAllocateNothing_alloc) {
  long allocations = 0;
  {
    test::AllocCounter counter;
    io_.start();
    for (int k = 0; k < 2000; ++k) {
      cycle();
      io_.set_arc((k & 16) != 0);
      io_.set_gripper(k & 1, (k & 2) != 0);
      (void)io_.estop_input();
      (void)io_.collision_inputs();
      (void)io_.workpiece_at_start(Pose::Identity());
      if (k == 500) node_.reboot(t_);
      if (k == 900) node_.set_silent(true);
      if (k == 1000) node_.set_silent(false);
    }
    allocations = counter.count();
  }
  EXPECT_EQ(io_.phase(), Cia401Phase::kOperational);
  EXPECT_EQ(allocations, 0);
}

TEST(Cia401Config, InvalidConfigurationsAreRefused) {
  InprocCanBus bus;
  Cia401Io io;
  auto refused = [&](Cia401IoConfig c) { return io.configure(c, bus.master()) == Cia401Status::kInvalidConfig; };
  EXPECT_FALSE(refused(module_config()));
  Cia401IoConfig c = module_config();
  c.node = 0;
  EXPECT_TRUE(refused(c));
  c = module_config();
  c.node = 128;
  EXPECT_TRUE(refused(c));
  c = module_config();
  c.clamp.bit = 0;  // gripper 0's
  EXPECT_TRUE(refused(c));
  c = module_config();
  c.collision[3] = {1, false};  // the chain's
  EXPECT_TRUE(refused(c));
  c = module_config();
  c.clamp.bit = 1;  // an input bit number is fine: separate images
  c.gripper[1] = {3, true};
  EXPECT_FALSE(refused(c));
  c = module_config();
  c.arc.bit = 16;  // beyond 2 output bytes
  EXPECT_TRUE(refused(c));
  c = module_config();
  c.arc = {};
  EXPECT_TRUE(refused(c));
  c = module_config();
  c.arc.invert = true;  // a module powering up at 0 would light the arc
  EXPECT_TRUE(refused(c));
  c = module_config();
  c.estop_chain_ok.invert = true;  // a broken wire would read as a closed chain
  EXPECT_TRUE(refused(c));
  c = module_config();
  c.rpdo_deadline_ms = 0;
  EXPECT_TRUE(refused(c));
  c = module_config();
  c.part_present = {};
  EXPECT_TRUE(refused(c));
  c = module_config();
  c.estop_chain_ok = {};
  EXPECT_TRUE(refused(c));
  c = module_config();
  c.input_bytes = 9;
  EXPECT_TRUE(refused(c));
  c = module_config();
  c.input_timeout_cycles = 0;
  EXPECT_TRUE(refused(c));
  EXPECT_EQ(io.phase(), Cia401Phase::kUnconfigured);
  io.cycle();  // harmless when unconfigured
  EXPECT_TRUE(io.estop_input());
}

}  // namespace
}  // namespace coweld::fw
