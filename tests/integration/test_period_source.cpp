// One source for the control period: the shipped cells' planner.controller_period (what
// `coweld plan CELL` plans at without --controller) and the shipped real-board controller's
// period (what coweld-fw admits) must agree, or the README's procedure plans a job that the
// controller refuses; and when they do not, the controller's refusal names both periods and
// the fix (firmware/control/cell_controller.cpp, CellController::admit).
#include "common/link/signing.hpp"
#include "support/link_test_job.hpp"
#include "support/temp_dir.hpp"
#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "common/job/job_view.hpp"
#include "firmware/app/fw_config.hpp"
#include "board/null/null_board.hpp"
#include "board/sim/inproc_can_bus.hpp"
#include "board/sim/inproc_datagram.hpp"
#include "firmware/app/fw_runtime.hpp"
#include "firmware/control/cell_controller.hpp"
#include "host/job/job_codec.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

using namespace coweld;
using namespace coweld::fw;

namespace {

namespace fs = std::filesystem;

// The shipped real-board configuration as tools/flash installs it: with the host key it names
// (host_public_key_file: host.pub) and the controller key (controller_secret_key_file:
// controller.key) next to it; the repository ships no key.
FwConfig shipped_linux_config(const test::TempDir& dir) {
  std::ifstream in(data_dir() / "controllers" / "paper-linux.yaml");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_FALSE(text.empty());
  dir.write("host.pub", std::string(64, 'a') + "\n");
  write_secret_key_file(dir.path() / "controller.key", generate_key_pair().secret_key);  // 0600
  return read_fw_config(dir.write("controller.yaml", text));  // with the bus-load check
}

TEST(PeriodSource, ShippedCellAndRealControllerAgree) {
  test::TempDir dir("coweld-period");
  const FwConfig controller = shipped_linux_config(dir);
  const CellModel cell = load_cell_file(data_dir() / "cells" / "paper-clear.yaml");
  EXPECT_DOUBLE_EQ(cell.planner.controller_period, controller.period)
      << "data/cells/paper-clear.yaml planner.controller_period " << cell.planner.controller_period
      << " s, data/controllers/paper-linux.yaml period " << controller.period << " s";
  EXPECT_DOUBLE_EQ(controller.period, 0.005);  // the paper's 200 Hz
  // The same robots (names and models, in order): the controller refuses any other job.
  ASSERT_EQ(cell.robots.size(), controller.robots.size());
  for (std::size_t i = 0; i < cell.robots.size(); ++i) {
    EXPECT_EQ(cell.robots[i].name, controller.robots[i].name);
    EXPECT_EQ(cell.robots[i].model.name, controller.robots[i].model.name);
  }
  // Every shipped cell is planned at that period.
  for (const char* name : {"paper", "paper-clear", "paper-wave"}) {
    EXPECT_DOUBLE_EQ(load_cell_file(resolve_cell_file(name)).planner.controller_period, controller.period) << name;
  }
}

// admit() as the comms thread calls it (firmware/link/comms_thread.cpp), with the link
// server's 200-byte reason buffer (firmware/link/link_server.cpp).
bool admit(FwRuntime& rt, const std::vector<std::uint8_t>& bytes, std::string& why) {
  const std::uint8_t slot = rt.store().staging_slot();
  if (slot == kNoSlot) {
    why = "no staging slot";
    return false;
  }
  auto buf = rt.store().buffer(slot);
  if (buf.size() < bytes.size()) {
    why = "job larger than the buffer";
    return false;
  }
  std::memcpy(buf.data(), bytes.data(), bytes.size());
  JobView view;
  const JobResult res = view.open(buf.first(bytes.size()));
  if (!res.ok()) {
    why = std::string("job does not open: ") + res.what();
    return false;
  }
  std::array<char, 200> text{};
  const bool ok = rt.controller().admit(slot, view, text.data(), text.size());
  why = text.data();
  return ok;
}

// A small job (tests/support/link_test_job.hpp, three robots) on a given period grid.
std::vector<std::uint8_t> small_job(double period) {
  Job job = test::make_link_test_job(20);
  job.header.period = period;
  for (std::size_t k = 0; k < job.samples.size(); ++k) {
    job.samples[k].t = period * static_cast<double>(k);
    // Standing still: a shorter period must not turn the motion into a speed-limit breach,
    // which the encoder (rightly) refuses before the period is ever looked at.
    job.samples[k].robots = job.samples[0].robots;
    for (auto& r : job.samples[k].robots) r.qd.setZero();
    job.samples[k].object = job.samples[0].object;
  }
  return encode_job(job);
}

TEST(PeriodSource, AdmissionNamesBothPeriodsAndTheFix) {
  FwRuntime rt(read_fw_config(data_dir() / "controllers" / "paper-sim.yaml"), RuntimeOptions{});
  ASSERT_DOUBLE_EQ(rt.config().period, 0.005);
  std::string why;
  EXPECT_FALSE(admit(rt, small_job(0.004), why));
  EXPECT_NE(why.find("job period 0.004 s"), std::string::npos) << why;
  EXPECT_NE(why.find("planner.controller_period"), std::string::npos) << why;
  EXPECT_NE(why.find("the controller's period 0.005 s"), std::string::npos) << why;
  EXPECT_NE(why.find("coweld plan CELL --controller CONFIG"), std::string::npos) << why;
  // Whole, not cut off by the buffer.
  const std::string tail = "make the two files agree";
  ASSERT_GE(why.size(), tail.size()) << why;
  EXPECT_EQ(why.substr(why.size() - tail.size()), tail) << why;
  EXPECT_FALSE(rt.store().load_pending());
  // The longest periods %g writes still fit the link server's buffer.
  EXPECT_FALSE(admit(rt, small_job(0.000123457), why));
  EXPECT_EQ(why.substr(why.size() - tail.size()), tail) << why;
  // At the controller's period the job passes the period check (whatever else it fails).
  admit(rt, small_job(0.005), why);
  EXPECT_EQ(why.find("period"), std::string::npos) << why;
}

// The README's board procedure end to end at the admission: `coweld plan paper-clear
// --controller data/controllers/paper-linux.yaml` (run by the build, COWELD_PAPER_CLEAR_LINUX_JOB)
// gives a job that a controller configured from that same file admits. The controller is the
// RT core's CellController with the file's robots, models, limits and period; its buses are
// in-process (this machine has no CAN), which admission does not look at.
TEST(PeriodSource, RealBoardJobPlannedWithControllerIsAdmitted) {
  const FwConfig config = read_fw_config_for_host(data_dir() / "controllers" / "paper-linux.yaml");
  std::ifstream in(COWELD_PAPER_CLEAR_LINUX_JOB, std::ios::binary);
  const std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_FALSE(bytes.empty()) << COWELD_PAPER_CLEAR_LINUX_JOB;

  ControllerConfig cc = controller_config(config);
  std::vector<std::unique_ptr<sim::InprocCanBus>> buses;
  std::vector<std::unique_ptr<sim::InprocDatagramPipe>> pipes;
  for (auto& r : cc.robots) {
    buses.push_back(std::make_unique<sim::InprocCanBus>());
    r.bus = &buses.back()->master();
    if (r.has_ft) {
      pipes.push_back(std::make_unique<sim::InprocDatagramPipe>());
      r.ft_link = &pipes.back()->a();
    }
  }
  board::NullIo io;
  JobStore store(config.job_capacity);
  CellController controller(cc, io, store);
  char why[256] = {};
  ASSERT_TRUE(controller.configure(why, sizeof why)) << why;

  const std::uint8_t slot = store.staging_slot();
  ASSERT_NE(slot, kNoSlot);
  auto buf = store.buffer(slot);
  ASSERT_LE(bytes.size(), buf.size());
  std::memcpy(buf.data(), bytes.data(), bytes.size());
  JobView view;
  const JobResult res = view.open(buf.first(bytes.size()));
  ASSERT_TRUE(res.ok()) << res.what();
  EXPECT_DOUBLE_EQ(view.header().period, config.period);
  std::array<char, 200> text{};
  EXPECT_TRUE(controller.admit(slot, view, text.data(), text.size())) << text.data();
}

}  // namespace
