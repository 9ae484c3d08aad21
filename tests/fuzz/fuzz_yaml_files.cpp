// fuzz_yaml_files: the YAML readers of robot, cell and controller files (common/files:
// load_robot_file, load_cell_file; firmware/app/fw_config: read_fw_config and the host's
// read_fw_config_for_host). The first byte picks the reader, the rest is the file, written
// under the scratch folder's robots/, cells/ or controllers/ (a controller names its cell,
// found next to it or among the shipped ones). Bad files throw std::exception (caught: a
// FileError naming line and key is the designed answer). Invariants for a controller file
// that was read: what the reader accepted, the RT core accepts too: every robot's CANopen
// master configuration (canopen_config, which may refuse a value with std::exception)
// configures a CanopenMaster, and the io section's module configures a Cia401Io.
#include "board/sim/inproc_can_bus.hpp"
#include "common/files/cell_file.hpp"
#include "common/files/robot_file.hpp"
#include "firmware/app/fw_config.hpp"
#include "firmware/fieldbus/canopen_master.hpp"
#include "firmware/fieldbus/cia401_io.hpp"
#include "tests/fuzz/scratch_file.hpp"

#include <cstdio>
#include <cstdlib>
#include <exception>

namespace {

[[noreturn]] void broken(const char* what) {
  std::fprintf(stderr, "fuzz_yaml_files: invariant broken: %s\n", what);
  std::abort();
}

void check_controller(const coweld::fw::FwConfig& c) {
  using namespace coweld;
  for (const fw::FwRobotConfig& r : c.robots) {
    fw::CanopenMasterConfig mc;
    try {
      mc = fw::canopen_config(r, c.period, c.safety);
    } catch (const std::exception&) {
      continue;
    }
    sim::InprocCanBus bus;
    fw::CanopenMaster master;
    if (master.configure(mc, bus.master()) != fw::CanopenStatus::kOk)
      broken("a robot the controller file accepts gives a CANopen configuration the master refuses");
  }
  if (c.io) {
    sim::InprocCanBus bus;
    fw::Cia401Io io;
    if (io.configure(c.io->module, bus.master()) != fw::Cia401Status::kOk)
      broken("an io section the controller file accepts gives a module configuration the driver refuses");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace coweld;
  if (size < 1) return 0;
  const int which = data[0] % 4;
  static const char* const kNames[] = {"robots/in.yaml", "cells/in.yaml", "controllers/in.yaml", "controllers/in.yaml"};
  const auto file = fuzz::write_scratch(kNames[which], data + 1, size - 1);
  try {
    switch (which) {
      case 0: (void)load_robot_file(file); break;
      case 1: (void)load_cell_file(file); break;
      case 2: check_controller(fw::read_fw_config_for_host(file)); break;
      default: check_controller(fw::read_fw_config(file)); break;
    }
  } catch (const std::exception&) {
  }
  return 0;
}
