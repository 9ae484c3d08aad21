// The fault matrix: one fault per row, injected through the simulated board into the real
// firmware (controller, supervisor, CANopen masters, F/T drivers, executive) at a stated point
// of the paper job; each row names the state the cell must reach, within how many cycles, for
// which causes. Every row then checks what must not be lost: the cell at rest with the arc
// off, no drive left enabled after a fault's stop, grippers that were closed still closed (the
// part is not dropped), the accepted job intact (still the active one, its bytes still valid),
// and the telemetry continuous (every cycle's sample drained, none dropped).
// Rows marked "rides through" are faults the cell must survive without stopping: the state
// named must hold for the bound's cycles.
// The README's fault matrix is generated from this table (FaultMatrixTable.IsTheReadmes; run
// the test with COWELD_UPDATE_README=1 to rewrite it), so the two cannot drift apart.
#include "board/sim/sim_cell_board.hpp"
#include "board/sim/sim_ft_server.hpp"
#include "firmware/app/fw_runtime.hpp"
#include "support/running_cell.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <sstream>
#include <string>

using namespace coweld;
using namespace coweld::fw;
using coweld::test::describe;

namespace {

namespace fs = std::filesystem;

struct Cell {
  sim::SimCellBoard& board;
  CellController& c;
  const FwConfig& config;
};
using Inject = void (*)(Cell&);

constexpr std::uint32_t K(FaultKind k) { return 1u << static_cast<unsigned>(k); }

struct FaultRow {
  const char* name;
  const char* fault;  // what is injected and where, for the README
  State phase;        // injected `after` cycles into this state
  int after;
  Inject inject;
  State expect;  // reached within `bound` cycles (or, with holds, kept for `bound` cycles)
  int bound;
  std::uint32_t kinds = 0;  // the latched cause is one of these (0: any)
  bool holds = false;       // a fault the cell rides through
  Inject recover = nullptr;  // applied `recover_after` cycles after the injection
  int recover_after = 0;
  Inject pre = nullptr;  // applied on reaching pre_phase, to bring the cell to `phase`
  State pre_phase = State::kBoot;
};

std::ostream& operator<<(std::ostream& o, const FaultRow& r) { return o << r.name; }

void all_drives(Cell& cell, double drop) {
  for (int r = 0; r < cell.board.robot_count(); ++r) {
    sim::SimCia402Drives& d = cell.board.drives(r);
    for (std::size_t i = 0; i < d.size(); ++i) d.drive(i).set_drop_fraction(drop);
  }
}
void estop(Cell& cell) { cell.board.set_estop_input(true); }
void freeze_axis(Cell& cell) { cell.board.drives(1).drive(0).freeze(true); }

constexpr std::uint32_t kForce =
    K(FaultKind::kContactForce) | K(FaultKind::kWrenchRate) | K(FaultKind::kInternalForceError) |
    K(FaultKind::kExternalForceError);
constexpr std::int64_t kMs = 1'000'000;

const FaultRow kFaultMatrix[] = {
    // ---- force/torque sensors ----
    {.name = "ft_silent_in_weld", .fault = "robot1's F/T sensor stops streaming", .phase = State::kWeld,
     .after = 50, .inject = [](Cell& c) { c.board.ft_server(0)->halt(); }, .expect = State::kFault, .bound = 5,
     .kinds = K(FaultKind::kFtTimeout)},
    {.name = "ft_frozen_in_weld", .fault = "robot2's F/T counts freeze while the records keep coming",
     .phase = State::kWeld, .after = 50, .inject = [](Cell& c) { c.board.ft_server(1)->freeze(true); },
     .expect = State::kFault, .bound = 30, .kinds = K(FaultKind::kFtTimeout)},
    {.name = "ft_error_status_in_weld", .fault = "robot2's F/T records carry an error status (0x400)",
     .phase = State::kWeld, .after = 50,
     .inject =
         [](Cell& c) {
           sim::SimFtFaults f;
           f.status = 0x400;
           c.board.ft_server(1)->set_faults(f);
         },
     .expect = State::kFault, .bound = 6, .kinds = K(FaultKind::kFtTimeout)},
    {.name = "ft_spike_in_weld", .fault = "one F/T record of robot1 at full scale (Fx = INT32_MAX counts)",
     .phase = State::kWeld, .after = 50,
     .inject = [](Cell& c) { c.board.ft_server(0)->corrupt_next(sim::FtCorruption::kSaturated); },
     .expect = State::kFault, .bound = 4, .kinds = kForce},
    {.name = "ft_truncated_record_in_weld", .fault = "one F/T record of robot1 cut to 20 bytes",
     .phase = State::kWeld, .after = 50,
     .inject = [](Cell& c) { c.board.ft_server(0)->corrupt_next(sim::FtCorruption::kTruncated); },
     .expect = State::kWeld, .bound = 100, .holds = true},
    {.name = "workpiece_blocked_in_weld", .fault = "the workpiece is held fast (force over limit)",
     .phase = State::kWeld, .after = 200, .inject = [](Cell& c) { c.board.plant().block_object(true); },
     .expect = State::kFault, .bound = 25, .kinds = kForce},
    // ---- drives and the CAN bus ----
    {.name = "drive_emcy_in_weld", .fault = "robot2 J3 sends EMCY 0x8611 and enters Fault", .phase = State::kWeld,
     .after = 100, .inject = [](Cell& c) { c.board.drives(1).drive(2).inject_emcy(0x8611, 0x01, true); },
     .expect = State::kFault, .bound = 20, .kinds = K(FaultKind::kDriveFault)},
    {.name = "drive_power_cycled_in_weld", .fault = "robot1 J2 loses power and boots again", .phase = State::kWeld,
     .after = 100,
     .inject = [](Cell& c) { c.board.drives(0).drive(1).power_cycle(static_cast<double>(c.board.now_ns()) * 1e-9); },
     .expect = State::kEstop, .bound = 20, .kinds = K(FaultKind::kDriveTimeout)},
    {.name = "drive_heartbeat_lost_in_weld", .fault = "robot3 J1 stops its heartbeat (PDOs still flow)",
     .phase = State::kWeld, .after = 100, .inject = [](Cell& c) { c.board.drives(2).drive(0).stop_heartbeat(true); },
     .expect = State::kEstop, .bound = 60, .kinds = K(FaultKind::kDriveTimeout)},
    {.name = "can_loss_1pct_in_weld", .fault = "every drive drops 1 % of the frames it receives and sends",
     .phase = State::kWeld, .after = 50, .inject = [](Cell& c) { all_drives(c, 0.01); }, .expect = State::kWeld,
     .bound = 400, .holds = true},
    {.name = "can_loss_10pct_in_weld", .fault = "every drive drops 10 % of its frames", .phase = State::kWeld,
     .after = 50, .inject = [](Cell& c) { all_drives(c, 0.10); }, .expect = State::kEstop, .bound = 400,
     // Lost setpoints jerk the closed chain: a force limit may trip before a drive times out.
     .kinds = K(FaultKind::kDriveTimeout) | kForce},
    {.name = "can_burst_200ms_in_weld", .fault = "every drive drops every frame for 200 ms", .phase = State::kWeld,
     .after = 50, .inject = [](Cell& c) { all_drives(c, 1.0); }, .expect = State::kEstop, .bound = 5,
     .kinds = K(FaultKind::kDriveTimeout), .recover = [](Cell& c) { all_drives(c, 0.0); }, .recover_after = 40},
    {.name = "following_error_in_weld", .fault = "robot2 J1 stops following its target (blocked axis)",
     .phase = State::kWeld, .after = 100, .inject = freeze_axis, .expect = State::kFault, .bound = 30,
     // In the closed chain the blocked axis loads the grasps: the wrench may trip first.
     .kinds = K(FaultKind::kFollowingError) | K(FaultKind::kDriveFault) | kForce},
    {.name = "joint_limit_in_weld", .fault = "robot1 J2's encoder reads 4 rad off (past its limit)",
     .phase = State::kWeld, .after = 100,
     .inject =
         [](Cell& c) {
           const double counts_per_rad = c.config.robots[0].counts_per_rad[1];
           c.board.drives(0).drive(1).offset_encoder(static_cast<std::int32_t>(4.0 * counts_per_rad));
         },
     .expect = State::kFault, .bound = 5,
     .kinds = K(FaultKind::kJointPosition) | K(FaultKind::kJointSpeed) | K(FaultKind::kFollowingError)},
    // ---- the controller's own timing ----
    {.name = "overrun_once_in_weld", .fault = "one cycle takes 7 ms (period 5 ms)", .phase = State::kWeld,
     .after = 50, .inject = [](Cell& c) { c.board.stall_cycles(1, 7 * kMs); }, .expect = State::kWeld, .bound = 200,
     .holds = true},
    {.name = "overrun_burst_in_weld", .fault = "three cycles in a row take 7 ms", .phase = State::kWeld,
     .after = 50, .inject = [](Cell& c) { c.board.stall_cycles(3, 7 * kMs); }, .expect = State::kEstop,
     .bound = 4, .kinds = K(FaultKind::kCycleOverrun)},
    {.name = "clock_step_in_weld", .fault = "the board clock jumps 1 s ahead", .phase = State::kWeld, .after = 50,
     .inject = [](Cell& c) { c.board.step_clock(1000 * kMs); }, .expect = State::kEstop, .bound = 2,
     // The masters' heartbeat check sees the same second pass.
     .kinds = K(FaultKind::kCycleOverrun) | K(FaultKind::kDriveTimeout)},
    // ---- E-stop circuit and collision sensors, in every state ----
    {.name = "estop_in_idle", .fault = "E-stop circuit opens", .phase = State::kIdle, .after = 10, .inject = estop,
     .expect = State::kEstop, .bound = 2, .kinds = K(FaultKind::kEstopInput)},
    {.name = "estop_in_job_loaded", .fault = "E-stop circuit opens", .phase = State::kJobLoaded, .after = 10,
     .inject = estop, .expect = State::kEstop, .bound = 2, .kinds = K(FaultKind::kEstopInput)},
    {.name = "estop_in_enabling", .fault = "E-stop circuit opens", .phase = State::kEnabling, .after = 0,
     .inject = estop, .expect = State::kEstop, .bound = 2, .kinds = K(FaultKind::kEstopInput)},
    {.name = "estop_in_approach", .fault = "E-stop circuit opens", .phase = State::kApproach, .after = 20,
     .inject = estop, .expect = State::kEstop, .bound = 2, .kinds = K(FaultKind::kEstopInput)},
    {.name = "estop_in_grasp", .fault = "E-stop circuit opens", .phase = State::kGrasp, .after = 5, .inject = estop,
     .expect = State::kEstop, .bound = 2, .kinds = K(FaultKind::kEstopInput)},
    {.name = "estop_in_weld", .fault = "E-stop circuit opens", .phase = State::kWeld, .after = 50, .inject = estop,
     .expect = State::kEstop, .bound = 2, .kinds = K(FaultKind::kEstopInput)},
    {.name = "estop_in_paused", .fault = "E-stop circuit opens (paused mid-weld)", .phase = State::kPaused,
     .after = 20, .inject = estop, .expect = State::kEstop, .bound = 2, .kinds = K(FaultKind::kEstopInput),
     .pre = [](Cell& c) { (void)c.c.post(Command{CommandKind::kPause, 3, 0}); }, .pre_phase = State::kWeld},
    {.name = "estop_in_stopping", .fault = "E-stop circuit opens (stopping mid-weld)", .phase = State::kStopping,
     .after = 2, .inject = estop, .expect = State::kEstop, .bound = 2, .kinds = K(FaultKind::kEstopInput),
     .pre = [](Cell& c) { (void)c.c.post(Command{CommandKind::kStop, 3, 0}); }, .pre_phase = State::kWeld},
    {.name = "estop_in_fault", .fault = "E-stop circuit opens (in the fault of a blocked axis)",
     .phase = State::kFault, .after = 20, .inject = estop, .expect = State::kEstop, .bound = 2,
     .kinds = 0 /* the latched cause stays the first fault's */, .pre = freeze_axis, .pre_phase = State::kWeld},
    {.name = "estop_in_release", .fault = "E-stop circuit opens", .phase = State::kRelease, .after = 2,
     .inject = estop, .expect = State::kEstop, .bound = 2, .kinds = K(FaultKind::kEstopInput)},
    {.name = "estop_in_retreat", .fault = "E-stop circuit opens", .phase = State::kRetreat, .after = 20,
     .inject = estop, .expect = State::kEstop, .bound = 2, .kinds = K(FaultKind::kEstopInput)},
    {.name = "estop_in_done", .fault = "E-stop circuit opens", .phase = State::kDone, .after = 10, .inject = estop,
     .expect = State::kEstop, .bound = 2, .kinds = K(FaultKind::kEstopInput)},
    {.name = "collision_sensor_in_weld", .fault = "robot3's collision sensor trips", .phase = State::kWeld,
     .after = 50, .inject = [](Cell& c) { c.board.set_collision_inputs(1u << 2); }, .expect = State::kEstop,
     .bound = 2, .kinds = K(FaultKind::kCollision)},
};

class FaultMatrix : public test::RunningCell, public ::testing::WithParamInterface<FaultRow> {
 protected:
  void SetUp() override {
    boot();
    if (GetParam().phase == State::kIdle) return;
    load();
    if (GetParam().phase == State::kJobLoaded) return;
    start();
  }
  Cell cell() { return Cell{board(), c(), rt_->config()}; }
};

TEST_P(FaultMatrix, ReachesItsStateWithinItsBoundAndLosesNothing) {
  const FaultRow& row = GetParam();
  Cell cl = cell();
  if (row.pre != nullptr) {
    ASSERT_TRUE(cycles_until(row.pre_phase, 4000)) << to_string(row.pre_phase) << ": " << describe(*rt_);
    run(50);
    row.pre(cl);
  }
  // The paper job runs about 14000 cycles to its end.
  ASSERT_TRUE(cycles_until(row.phase, 40000)) << to_string(row.phase) << ": " << describe(*rt_);
  run(static_cast<std::uint64_t>(row.after));
  ASSERT_EQ(c().state(), row.phase) << describe(*rt_);
  const JobView* job = rt_->store().active();
  const bool has_job = row.phase != State::kIdle;
  if (has_job) {
    ASSERT_NE(job, nullptr);
  }
  const std::uint64_t samples = has_job ? job->sample_count() : 0;
  bool attached[2] = {board().plant().attached(0), board().plant().attached(1)};
  const std::uint64_t dropped_before = c().telemetry_dropped();

  row.inject(cl);
  int n = 0;  // cycles since the injection
  const auto step = [&] {
    run(1);
    ++n;
    if (row.recover != nullptr && n == row.recover_after) row.recover(cl);
  };
  if (row.holds) {
    while (n < row.bound) {
      step();
      ASSERT_EQ(c().state(), row.expect) << "after " << n << " cycles: " << describe(*rt_);
    }
    std::printf("%-30s rides through: %s for %d cycles\n", row.name, to_string(c().state()), n);
  } else {
    while (c().state() != row.expect && n < row.bound + 50) step();
    ASSERT_EQ(c().state(), row.expect) << describe(*rt_);
    EXPECT_LE(n, row.bound) << "cycles from the injection";
    const FaultKind k = c().machine().latched_cause().kind;
    EXPECT_TRUE(row.kinds == 0 || (row.kinds & K(k)) != 0) << describe(*rt_);
    std::printf("%-30s -> %s after %d cycles (bound %d)\n", row.name, describe(*rt_).c_str(), n, row.bound);
  }
  while (n < 400) step();
  if (!row.holds) {
    EXPECT_EQ(c().state(), row.expect) << "a latched state was left without a reset: " << describe(*rt_);
    EXPECT_EQ(c().path().rate, 0.0);
    EXPECT_FALSE(board().arc());
    if (row.expect == State::kFault) {
      for (int r = 0; r < 3; ++r) EXPECT_NE(c().master(r).request(), DriveRequest::kEnabled) << "robot " << r + 1;
    }
  }
  for (int r = 0; r < 2; ++r) {
    if (attached[r]) {
      EXPECT_TRUE(board().plant().attached(r)) << "robot " << r + 1 << " let go";
    }
  }
  if (has_job) {
    ASSERT_EQ(rt_->store().active(), job) << "the accepted job is no longer the active one";
    JobView again;
    EXPECT_TRUE(again.open(job->bytes()).ok()) << "the accepted job's bytes changed";
    EXPECT_EQ(again.sample_count(), samples);
  }
  EXPECT_EQ(c().telemetry_dropped(), dropped_before) << "telemetry samples dropped";
  EXPECT_EQ(telemetry_gaps_, 0u) << "cycles missing from the telemetry";
}

INSTANTIATE_TEST_SUITE_P(Rows, FaultMatrix, ::testing::ValuesIn(kFaultMatrix),
                         [](const ::testing::TestParamInfo<FaultRow>& i) { return std::string(i.param.name); });

// ---- the README's copy ----------------------------------------------------------------------

std::string kinds_text(std::uint32_t kinds) {
  if (kinds == 0) return "(the earlier fault's)";
  std::string s;
  for (int k = 0; k < kFaultKindCount; ++k) {
    if ((kinds & (1u << k)) == 0) continue;
    if (!s.empty()) s += ", ";
    s += to_string(static_cast<FaultKind>(k));
  }
  return s;
}

std::string markdown_table() {
  std::ostringstream o;
  o << "| # | Row | Fault injected | In | Must reach | Within | Cause |\n";
  o << "|---|-----|----------------|----|------------|--------|-------|\n";
  int i = 0;
  for (const FaultRow& r : kFaultMatrix) {
    o << "| " << ++i << " | `" << r.name << "` | " << r.fault << " | " << to_string(r.phase);
    if (r.after > 0) o << " + " << r.after;
    o << " | " << to_string(r.expect) << (r.holds ? " (rides through)" : "") << " | ";
    if (r.holds) {
      o << "held " << r.bound << " cycles | none";
    } else {
      o << r.bound << " cycles | " << kinds_text(r.kinds);
    }
    o << " |\n";
  }
  return o.str();
}

TEST(FaultMatrixTable, HasAtLeastTwentyRowsWithUniqueNames) {
  const std::size_t n = sizeof kFaultMatrix / sizeof kFaultMatrix[0];
  EXPECT_GE(n, 20u);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) EXPECT_STRNE(kFaultMatrix[i].name, kFaultMatrix[j].name);
  }
}

TEST(FaultMatrixTable, IsTheReadmes) {
  const fs::path readme = fs::path(COWELD_DATA_DIR).parent_path() / "README.md";
  std::ifstream in(readme);
  ASSERT_TRUE(in) << readme;
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  const std::string begin = "<!-- fault-matrix:begin (generated by tests/integration/test_fault_matrix.cpp) -->\n";
  const std::string end = "<!-- fault-matrix:end -->";
  const std::size_t a = text.find(begin);
  const std::size_t b = text.find(end);
  ASSERT_NE(a, std::string::npos) << readme << " has no line " << begin;
  ASSERT_NE(b, std::string::npos) << readme << " has no line " << end;
  ASSERT_LT(a, b);
  const std::string table = markdown_table();
  const std::string have = text.substr(a + begin.size(), b - a - begin.size());
  if (have != table && std::getenv("COWELD_UPDATE_README") != nullptr) {
    std::ofstream out(readme);
    out << text.substr(0, a + begin.size()) << table << text.substr(b);
    std::printf("rewrote the fault matrix in %s\n", readme.c_str());
    return;
  }
  EXPECT_EQ(have, table) << "the README's fault matrix differs from the test's table: run "
                            "COWELD_UPDATE_README=1 build/tests/test_fault_matrix --gtest_filter=FaultMatrixTable.*";
}

}  // namespace
