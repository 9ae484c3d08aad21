// fuzz_cia401_io: the CiA 401 I/O module driver (firmware/fieldbus/cia401_io.hpp), RT code,
// against the simulated module (board/sim/sim_cia401_node.hpp) on an in-process bus, with the
// fuzzer's frames mixed into what the driver receives (forged TPDOs, SDO replies, heartbeats,
// boot-ups, EMCYs, error frames, frames of other nodes). The input is read cycle by cycle: a
// control byte (start(), the arc / clamp / gripper requests, whether the module steps, its
// inputs change, or it reboots) then up to three frames. Invariants:
//   - a module the driver sees tripped (estop_input()) never has its arc output on after that
//     cycle's RPDO1 reached it: the driver sends the arc off at once;
//   - the arc is on at the module only when the controller asked for it;
//   - the module is configured (0x6206/0x6207) to switch the arc off by itself when it loses
//     the master: whenever the driver reports the bring-up done (kOperational), the module's
//     error mode for the arc bit is 1 and its error value 0.
#include "board/sim/inproc_can_bus.hpp"
#include "board/sim/sim_cia401_node.hpp"
#include "firmware/fieldbus/cia401_io.hpp"
#include "tests/fuzz/fieldbus_frames.hpp"

#include <cstdio>
#include <cstdlib>

namespace {

[[noreturn]] void broken(const char* what, std::uint64_t cycle) {
  std::fprintf(stderr, "fuzz_cia401_io: invariant broken at cycle %llu: %s\n",
               static_cast<unsigned long long>(cycle), what);
  std::abort();
}

constexpr std::uint8_t kNode = 32;
constexpr int kArcBit = 11;

coweld::fw::Cia401IoConfig module_config() {
  coweld::fw::Cia401IoConfig c;
  c.node = kNode;
  c.output_bytes = 2;
  c.input_bytes = 2;
  c.gripper[0] = {0, false};
  c.gripper[1] = {1, true};
  c.clamp = {2, false};
  c.arc = {kArcBit, false};
  c.rpdo_deadline_ms = 20;
  c.part_present = {0, false};
  c.estop_chain_ok = {1, false};
  c.collision[0] = {4, false};
  c.collision[1] = {5, true};
  c.collision[2] = {14, false};
  c.heartbeat_timeout_cycles = 12;
  c.input_timeout_cycles = 10;
  c.nmt_retry_cycles = 5;
  c.sdo_timeout_cycles = 5;
  c.heartbeat_producer_ms = 8;
  c.tpdo_event_timer_ms = 4;
  return c;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace coweld;
  constexpr double kPeriod = 0.004;
  sim::InprocCanBus bus;
  sim::SimCia401Config sc;
  sc.node = kNode;
  sc.output_bytes = 2;
  sc.input_bytes = 2;
  sc.rpdo_timeout = 0.0;
  sim::SimCia401Node node(sc, bus.device());
  fw::Cia401Io io;
  if (io.configure(module_config(), bus.master()) != fw::Cia401Status::kOk) broken("configure", 0);
  node.set_input(1, true);
  node.set_input(5, true);
  double t = 0;
  node.step(t);
  t += kPeriod;
  bool arc_wanted = false;
  fuzz::ByteReader in{data, size};
  for (std::uint64_t k = 1; k <= 400 && !in.empty(); ++k) {
    const std::uint8_t ctl = in.u8();
    if (ctl & 0x01) io.start();
    arc_wanted = (ctl & 0x02) != 0;
    io.set_arc(arc_wanted);
    io.set_fixture_clamp((ctl & 0x04) != 0);
    io.set_gripper(ctl >> 7, (ctl & 0x08) != 0);
    const int frames = (ctl >> 4) & 0x03;
    for (int i = 0; i < frames; ++i) {
      const CanFrame f = fuzz::read_frame(in, kNode);
      (void)bus.device().send(f);  // into the driver's receive queue, among the module's frames
    }
    if ((ctl & 0x40) && (in.u8() & 1)) node.set_input(in.u8() % 16, (in.u8() & 1) != 0);
    io.cycle();
    const bool tripped = io.estop_input();
    if ((ctl & 0x70) == 0x70 && (ctl & 0x08)) {
      node.reboot(t);  // the module restarts (power dip): its boot-up, then its defaults
    } else {
      node.step(t);
    }
    t += kPeriod;
    const bool arc = node.output(kArcBit);
    if (tripped && arc) broken("the arc is on at a module the driver sees tripped", k);
    if (arc && !arc_wanted) broken("the arc is on at the module although the controller asked for it off", k);
    if (io.phase() == fw::Cia401Phase::kOperational) {
      if (((node.error_mode(kArcBit / 8) >> (kArcBit % 8)) & 1) == 0 || ((node.error_value(kArcBit / 8) >> (kArcBit % 8)) & 1) != 0)
        broken("operational, but the module would keep the arc on without the master", k);
    }
  }
  return 0;
}
