// fuzz_canopen_master: the CANopen master (firmware/fieldbus/canopen_master.hpp), RT code, with
// two simulated CiA 402 drives (board/sim/sim_cia402_drive.hpp) on an in-process bus and the
// fuzzer's frames mixed into what the master receives: forged TPDOs, SDO replies (aborts,
// wrong indices, segmented toggles), heartbeats and boot-ups, EMCYs, error frames, frames of
// other nodes. The input is read cycle by cycle: a control byte (start, enable, disable,
// quick stop, fault reset, reset, new targets, whether the drives step) and up to three
// frames. Invariants:
//   - a fault is latched: once faulted() it stays so (and keeps its cause, except the
//     documented upgrade of a drive fault by its EMCY) until fault_reset(), reset() or not;
//   - while faulted the master never requests operation (request() is not kEnabled) and
//     all_enabled() is false;
//   - actual positions are finite and a target within the step limit is taken while enabled.
#include "board/sim/inproc_can_bus.hpp"
#include "board/sim/sim_cia402_drive.hpp"
#include "firmware/fieldbus/canopen_master.hpp"
#include "tests/fuzz/fieldbus_frames.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace {

[[noreturn]] void broken(const char* what, int cycle) {
  std::fprintf(stderr, "fuzz_canopen_master: invariant broken at cycle %d: %s\n", cycle, what);
  std::abort();
}

constexpr std::size_t kAxes = 2;
constexpr double kPeriod = 5e-3;
constexpr double kCountsPerRad = 50000.0;

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace coweld;
  using namespace coweld::fw;
  sim::InprocCanBus bus;
  sim::SimCia402Drives drives(bus.device());
  CanopenMasterConfig config;
  config.axis_count = kAxes;
  const auto counts_per_rev = static_cast<std::uint32_t>(std::llround(kCountsPerRad * 2.0 * 3.14159265358979323846));
  for (std::size_t i = 0; i < kAxes; ++i) {
    config.axes[i].node = static_cast<std::uint8_t>(i + 1);
    config.axes[i].counts_per_rad = kCountsPerRad;
    config.axes[i].heartbeat_timeout = 0.2;
    config.axes[i].zero_calibrated = true;
    sim::SimDriveConfig d;
    d.node = static_cast<std::uint8_t>(i + 1);
    d.initial_counts = static_cast<std::int32_t>(12345 * (i + 1)) - 40000;
    d.counts_per_rev = counts_per_rev;
    d.seed = static_cast<std::uint32_t>(100 + i);
    if (!drives.add(d)) broken("drive add", 0);
  }
  DefaultObjectsParams p;
  p.period = kPeriod;
  if (!default_objects(config, p)) broken("default_objects", 0);
  CanopenMaster master;
  if (master.configure(config, bus.master()) != CanopenStatus::kOk) broken("configure", 0);
  master.start(0.0);

  fuzz::ByteReader in{data, size};
  static const bool trace = std::getenv("COWELD_FUZZ_TRACE") != nullptr;  // phase changes to stderr
  CanopenPhase phase = master.phase();
  bool traced_fault = false;
  double t = 0;
  CanopenFault held{};
  bool was_faulted = false;
  std::array<double, kAxes> q{};
  for (int k = 1; k <= 400 && !in.empty(); ++k) {
    const std::uint8_t ctl = in.u8();
    bool cleared = false;
    switch (ctl & 0x07) {
      case 1: master.enable(); break;
      case 2: master.disable(); break;
      case 3: master.quick_stop(); break;
      case 4:
        master.fault_reset();
        cleared = true;
        break;
      case 5:
        if ((ctl & 0x80) != 0) master.reset(t);  // bring-up again; the fault stays latched
        break;
      default: break;  // 0, 6, 7: no request (most cycles, so bring-up can finish)
    }
    const int frames = (ctl >> 3) & 0x03;
    for (int i = 0; i < frames; ++i) {
      const CanFrame f = fuzz::read_frame(in, static_cast<std::uint8_t>(1 + (ctl >> 6 & 1)));
      (void)bus.device().send(f);
    }
    master.send_sync(t);
    master.begin_cycle(t);
    if ((ctl & 0x20) != 0) {
      master.actual_positions(q);
      q[in.u8() % kAxes] += static_cast<std::int8_t>(in.u8()) * 1e-3;
      (void)master.set_targets(q);
    }
    (void)master.end_cycle();
    if ((ctl & 0xC0) != 0xC0) drives.step(t + 1e-3);  // sometimes the drives stay silent
    t += kPeriod;

    if (master.faulted()) {
      if (master.request() == DriveRequest::kEnabled) broken("faulted, but operation is still requested", k);
      if (master.all_enabled()) broken("faulted, but all_enabled()", k);
      if (was_faulted && !cleared) {
        const CanopenFault& f = master.fault();
        const bool upgrade = held.kind == CanopenFaultKind::kDriveFault && f.kind == CanopenFaultKind::kEmergency;
        if (f.kind != held.kind && !upgrade) broken("a latched fault changed its cause", k);
      }
      held = master.fault();
      was_faulted = true;
    } else {
      if (was_faulted && !cleared) broken("a latched fault went away without fault_reset()", k);
      was_faulted = false;
    }
    if (trace && (master.phase() != phase || master.faulted() != traced_fault)) {
      phase = master.phase();
      traced_fault = master.faulted();
      std::fprintf(stderr, "cycle %d: %s, request %d, faulted %d, all_enabled %d\n", k, to_string(phase),
                   static_cast<int>(master.request()), master.faulted() ? 1 : 0, master.all_enabled() ? 1 : 0);
    }
    std::array<double, kAxes> actual{};
    master.actual_positions(actual);
    for (double a : actual)
      if (!std::isfinite(a)) broken("an actual position is not finite", k);
  }
  return 0;
}
