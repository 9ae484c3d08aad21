// The controller's RT core on the simulated board: the real-time rule (a whole job through
// the executive, the controller, the CANopen masters and F/T drivers allocates nothing), and
// every path an operator or a fault takes through a running job: pause/resume, stop along the
// path, E-stop command and input, a drive's EMCY, a silent F/T sensor, a load while welding,
// a start away from the job's start; and the discrete I/O through a CiA 401 module (no part
// present, the E-stop chain opening mid-job).
#include "support/alloc_counter.hpp"
#include "board/sim/sim_cell_board.hpp"
#include "board/sim/sim_cia401_node.hpp"
#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "host/job/job_codec.hpp"
#include "firmware/fieldbus/cia401_io.hpp"
#include "firmware/app/fw_config.hpp"
#include "firmware/app/fw_runtime.hpp"
#include "board/sim/inproc_can_bus.hpp"
#include "host/plan/planner.hpp"
#include "support/paper_job.hpp"
#include "support/running_cell.hpp"
#include "support/temp_dir.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <ostream>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

using namespace coweld;
using namespace coweld::fw;
using coweld::sim::InprocCanBus;

namespace {

using test::describe;
using test::paper_job_bytes;
using test::stage;

class Running : public test::RunningCell {};

}  // namespace

TEST_F(Running, WholeJobThroughTheExecutiveAllocatesNothing_alloc) {
  // Warm-up: the first cycles of each phase are where lazy allocations would hide; they are
  // counted too (the counter is armed for the whole job after the start command).
  long allocations = 0;
  std::uint64_t cycles = 0;
  {
    test::AllocCounter counter;
    while (c().state() != State::kDone && c().state() != State::kFault && cycles < 40000) {
      rt_->run_cycles(1);
      ++cycles;
      if (c().telemetry_dropped() > 0) break;  // the ring must not fill: drained below
      if ((cycles & 1023) == 0) {
        counter.pause();
        drain();
        counter.resume();
      }
    }
    allocations = counter.count();
  }
  ASSERT_EQ(c().state(), State::kDone) << describe(*rt_);
  EXPECT_GT(cycles, 10000u);
  EXPECT_EQ(allocations, 0) << "over " << cycles << " cycles";
  // The speed-dependent window (paper-sim.yaml) held over the whole job, with room to spare,
  // and it was checked (every robot, every axis, while the drives were on).
  drain();
  EXPECT_GT(following_checked_, 3L * 10000);  // robot-cycles
  EXPECT_LT(following_ratio_max_, 0.8) << "the largest following error used that much of its window";
  std::printf("following: largest error %.0f %% of its window over %ld robot-cycles\n", 100.0 * following_ratio_max_,
              following_checked_);
}

TEST_F(Running, PauseHoldsAlongThePathAndResumeContinues) {
  ASSERT_TRUE(cycles_until(State::kWeld, 3000)) << describe(*rt_);
  run(200);
  ASSERT_TRUE(board().arc());
  ASSERT_TRUE(c().post(Command{CommandKind::kPause, 3, 0}));
  run(1);
  EXPECT_EQ(c().state(), State::kPaused);
  // The rate ramps down over the stop time (0.5 s = 100 cycles), never a step.
  double prev = c().path().rate;
  for (int k = 0; k < 120; ++k) {
    run(1);
    EXPECT_LE(c().path().rate, prev + 1e-12);
    EXPECT_GE(c().path().rate, prev - 0.0101);
    prev = c().path().rate;
  }
  EXPECT_EQ(c().path().rate, 0.0);
  EXPECT_FALSE(board().arc());
  const double s_hold = c().path().s;
  run(200);
  EXPECT_EQ(c().path().s, s_hold);
  EXPECT_TRUE(last_.closed_chain);  // force control stays on while paused
  ASSERT_TRUE(c().post(Command{CommandKind::kResume, 4, 0}));
  run(150);
  EXPECT_EQ(c().state(), State::kWeld);
  EXPECT_TRUE(board().arc());
  EXPECT_GT(c().path().s, s_hold);
  EXPECT_TRUE(cycles_until(State::kDone, 20000)) << describe(*rt_);
}

TEST_F(Running, StopDeceleratesAlongThePathThenDrivesOff) {
  ASSERT_TRUE(cycles_until(State::kApproach, 1000)) << describe(*rt_);
  run(150);
  ASSERT_TRUE(c().post(Command{CommandKind::kStop, 3, 0}));
  run(1);
  EXPECT_EQ(c().state(), State::kStopping);
  EXPECT_TRUE(cycles_until(State::kJobLoaded, 200)) << describe(*rt_);
  EXPECT_EQ(c().path().rate, 0.0);
  for (int r = 0; r < 3; ++r) EXPECT_EQ(c().master(r).request(), DriveRequest::kDisabled);
  // The robots are no longer at the job's start: a new start is refused, not executed.
  ASSERT_TRUE(c().post(Command{CommandKind::kStart, 4, 0}));
  run(1);
  EXPECT_EQ(c().state(), State::kJobLoaded);
  EXPECT_EQ(status().last_result, CommandResult::kRejected);
  EXPECT_EQ(status().last_command_id, 4u);
}

TEST_F(Running, EstopCommandQuickStopsAndResetReturnsToJobLoaded) {
  ASSERT_TRUE(cycles_until(State::kWeld, 3000)) << describe(*rt_);
  ASSERT_TRUE(c().post(Command{CommandKind::kEstop, 3, 0}));
  run(1);
  EXPECT_EQ(c().state(), State::kEstop);
  EXPECT_EQ(c().machine().latched_cause().kind, FaultKind::kEstopCommand);
  for (int r = 0; r < 3; ++r) EXPECT_EQ(c().master(r).request(), DriveRequest::kQuickStop);
  EXPECT_FALSE(board().arc());
  ASSERT_TRUE(c().post(Command{CommandKind::kReset, 4, 0}));
  run(2);
  EXPECT_EQ(c().state(), State::kJobLoaded) << describe(*rt_);
}

TEST_F(Running, EstopInputLatchesUntilReleasedAndReset) {
  ASSERT_TRUE(cycles_until(State::kApproach, 1000)) << describe(*rt_);
  board().set_estop_input(true);
  run(1);
  EXPECT_EQ(c().state(), State::kEstop);
  EXPECT_EQ(c().machine().latched_cause().kind, FaultKind::kEstopInput);
  ASSERT_TRUE(c().post(Command{CommandKind::kReset, 3, 0}));
  run(1);
  EXPECT_EQ(c().state(), State::kEstop);  // still open: reset refused
  EXPECT_EQ(status().last_result, CommandResult::kRejected);
  board().set_estop_input(false);
  run(1);
  ASSERT_TRUE(c().post(Command{CommandKind::kReset, 4, 0}));
  run(1);
  EXPECT_EQ(c().state(), State::kJobLoaded) << describe(*rt_);
}

TEST_F(Running, DriveEmergencyDuringWeldFaultsNamingRobotAndAxis) {
  ASSERT_TRUE(cycles_until(State::kWeld, 3000)) << describe(*rt_);
  run(100);
  board().drives(1).drive(2).inject_emcy(0x8611, 0x01, true);  // robot2 J3: following error
  ASSERT_TRUE(cycles_until(State::kFault, 20)) << describe(*rt_);
  const FaultCause f = c().machine().latched_cause();
  EXPECT_EQ(f.kind, FaultKind::kDriveFault);
  EXPECT_EQ(f.robot, 1);
  EXPECT_EQ(f.axis, 2);
  char text[200];
  format_fault(f, text, sizeof text);
  EXPECT_NE(std::string(text).find("robot2"), std::string::npos) << text;
  // The drive's own words: node, EMCY code and its class.
  EXPECT_NE(std::string(text).find("node 3"), std::string::npos) << text;
  EXPECT_NE(std::string(text).find("EMCY 0x8611 (following error)"), std::string::npos) << text;
  EXPECT_FALSE(board().arc());
  // The others stop along the path, then every drive is switched off.
  run(200);
  EXPECT_EQ(c().path().rate, 0.0);
  for (int r = 0; r < 3; ++r) EXPECT_NE(c().master(r).request(), DriveRequest::kEnabled) << "robot " << r + 1;
}

TEST_F(Running, DrivePowerCycledMidJobStopsTheCellAndResetBringsItUpAgain) {
  ASSERT_TRUE(cycles_until(State::kWeld, 3000)) << describe(*rt_);
  run(100);
  board().drives(0).drive(1).power_cycle(static_cast<double>(board().now_ns()) * 1e-9);  // robot1 J2
  ASSERT_TRUE(cycles_until(State::kEstop, 20)) << describe(*rt_);
  const FaultCause f = c().machine().latched_cause();
  EXPECT_EQ(f.robot, 0);
  EXPECT_EQ(f.axis, 1);
  char text[200];
  format_fault(f, text, sizeof text);
  EXPECT_NE(std::string(text).find("unexpected boot-up"), std::string::npos) << text;
  const ControllerStatus st = status();
  ASSERT_EQ(st.bus_count, 3);
  for (int r = 0; r < 3; ++r) EXPECT_EQ(st.bus_state[static_cast<std::size_t>(r)], CanBusState::kErrorActive);
  // The drive is configured again from its factory state while the cell is stopped.
  run(400);
  EXPECT_EQ(c().master(0).axis(1).stage, NodeStage::kRunning);
  EXPECT_EQ(c().master(0).phase(), CanopenPhase::kOperational);
  ASSERT_TRUE(c().post(Command{CommandKind::kReset, 5, 0}));
  run(5);
  EXPECT_EQ(c().state(), State::kJobLoaded) << describe(*rt_);
  EXPECT_FALSE(c().master(0).faulted());
}

TEST_F(Running, SilentForceSensorIsAFaultWithinItsTimeout) {
  ASSERT_TRUE(cycles_until(State::kWeld, 3000)) << describe(*rt_);
  run(50);
  board().ft_server(0)->halt();
  std::uint64_t n = 0;
  while (c().state() == State::kWeld && n < 50) {
    run(1);
    ++n;
  }
  EXPECT_EQ(c().state(), State::kFault);
  EXPECT_LE(n, 5u);  // ft_timeout_cycles = 3: the fourth silent cycle trips
  EXPECT_EQ(c().machine().latched_cause().kind, FaultKind::kFtTimeout);
  EXPECT_EQ(c().machine().latched_cause().sensor, 0);
}

// The workpiece caught mid-weld (an obstacle, a snagged hose): the transfer robots go on along
// their path, their grasps stretch, and the wrist wrench rises. The supervisor's wrench-rate
// limit (from the job: force_limits.hpp) trips within a few cycles, before the force itself is
// large; the robots stop with the grippers still closed (the part is not dropped).
TEST_F(Running, BlockedObjectMidWeldTripsTheWrenchReflexWithTheGripsClosed) {
  ASSERT_TRUE(cycles_until(State::kWeld, 3000)) << describe(*rt_);
  run(200);
  const JobForceLimits lim = rt_->store().active()->control().limits;
  board().plant().block_object(true);
  std::uint64_t n = 0;
  while (c().state() == State::kWeld && n < 200) {
    run(1);
    ++n;
  }
  ASSERT_EQ(c().state(), State::kFault) << describe(*rt_);
  const FaultCause f = c().machine().latched_cause();
  EXPECT_TRUE(f.kind == FaultKind::kWrenchRate || f.kind == FaultKind::kContactForce ||
              f.kind == FaultKind::kInternalForceError || f.kind == FaultKind::kExternalForceError)
      << describe(*rt_);
  EXPECT_LE(n, 25u) << "cycles from the block to the trip";  // 125 ms at 5 ms
  std::printf("blocked object: %s after %llu cycles\n", describe(*rt_).c_str(), static_cast<unsigned long long>(n));
  EXPECT_FALSE(board().arc());
  // The stop: every robot comes to rest, the grasps stay closed, and the wrench stays within
  // the contact limit the job carries.
  double worst = 0.0;
  for (int k = 0; k < 300; ++k) {
    run(1);
    for (int r = 0; r < 2; ++r) {
      const Vec6 w = board().plant().grasp_wrench_world(r);
      worst = std::max(worst, w.head<3>().norm() / lim.contact[0]);
    }
  }
  EXPECT_EQ(c().path().rate, 0.0);
  for (int r = 0; r < 2; ++r) EXPECT_TRUE(board().plant().attached(r)) << "robot " << r + 1 << " let go";
  EXPECT_LT(worst, 1.0) << "the grasp force during the stop reached that fraction of the contact limit";
  std::printf("blocked object: largest grasp force during the stop %.0f %% of the contact limit (%.1f N)\n",
              100.0 * worst, lim.contact[0]);
}

// The fault matrix (one fault per row, every phase): tests/integration/test_fault_matrix.cpp.

TEST_F(Running, LoadWhileWeldingIsBusyAndTheRunningJobIsUntouched) {
  ASSERT_TRUE(cycles_until(State::kWeld, 3000)) << describe(*rt_);
  const std::uint8_t active = rt_->store().active_slot();
  const std::uint64_t gen = rt_->store().generation();
  std::uint8_t slot = 0;
  std::string why;
  ASSERT_TRUE(stage(*rt_, paper_job_bytes(), slot, why)) << why;
  EXPECT_NE(slot, active);
  ASSERT_TRUE(c().post(Command{CommandKind::kLoad, 9, slot}));
  run(1);
  EXPECT_EQ(c().state(), State::kWeld);
  EXPECT_EQ(status().last_result, CommandResult::kBusy);
  EXPECT_EQ(rt_->store().active_slot(), active);
  EXPECT_EQ(rt_->store().generation(), gen);
  EXPECT_FALSE(rt_->store().load_pending());  // the staging slot is free again
  EXPECT_TRUE(cycles_until(State::kDone, 20000)) << describe(*rt_);
}

// The simulated cell's discrete I/O behind a (simulated) CiA 401 module, as on the linux board:
// the controller talks to firmware/fieldbus/cia401_io; outputs reach the cell's plant too (the grasp
// needs them) and only the module's inputs count.
class ModuleInFrontOfCell final : public board::BoardIo {
 public:
  static constexpr double kPeriod = 0.005;  // paper-sim's

  ModuleInFrontOfCell() : node_(node_config(), bus_.device()) {
    Cia401IoConfig c;
    c.node = 32;
    c.output_bytes = 2;
    c.input_bytes = 2;
    c.gripper[0] = {0, false};
    c.gripper[1] = {1, false};
    c.clamp = {2, false};
    c.arc = {3, false};
    c.part_present = {0, false};
    c.estop_chain_ok = {1, false};
    for (std::size_t r = 0; r < 3; ++r) c.collision[r] = {static_cast<std::int8_t>(4 + r), false};
    c.heartbeat_producer_ms = 20;
    c.tpdo_event_timer_ms = 20;
    configured_ = io_.configure(c, bus_.master()) == Cia401Status::kOk;
    node_.set_input(1, true);  // chain closed
  }
  static sim::SimCia401Config node_config() {
    sim::SimCia401Config s;
    s.node = 32;
    return s;
  }
  bool configured() const { return configured_; }
  void attach(sim::SimCellBoard& cell) { cell_ = &cell; }
  /// Before the controller runs: start the module and cycle it until it is up.
  bool bring_up() {
    io_.start();
    for (int k = 0; k < 200 && io_.estop_input(); ++k) cycle();
    return !io_.estop_input();
  }
  sim::SimCia401Node& node() { return node_; }
  Cia401Io& io() { return io_; }

  void cycle() noexcept override {
    node_.step(t_);  // answers what the driver sent last cycle
    t_ += kPeriod;
    io_.cycle();
  }
  void set_gripper(int robot, bool closed) noexcept override {
    io_.set_gripper(robot, closed);
    cell_->set_gripper(robot, closed);
  }
  void set_fixture_clamp(bool clamped) noexcept override {
    io_.set_fixture_clamp(clamped);
    cell_->set_fixture_clamp(clamped);
  }
  void set_arc(bool on) noexcept override {
    io_.set_arc(on);
    cell_->set_arc(on);
  }
  bool workpiece_at_start(const Pose& t_wo) noexcept override {
    return io_.workpiece_at_start(t_wo) && cell_->workpiece_at_start(t_wo);
  }
  bool estop_input() const noexcept override { return io_.estop_input(); }
  std::uint32_t collision_inputs() const noexcept override { return io_.collision_inputs(); }

 private:
  InprocCanBus bus_;
  Cia401Io io_;
  sim::SimCia401Node node_;
  sim::SimCellBoard* cell_ = nullptr;
  double t_ = 0.0;
  bool configured_ = false;
};

class ThroughIoModule : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(module_.configured());
    RuntimeOptions o;
    o.sim_io = &module_;
    rt_ = std::make_unique<FwRuntime>(read_fw_config(data_dir() / "controllers" / "paper-sim.yaml"), o);
    module_.attach(*rt_->sim_board());
    ASSERT_TRUE(module_.bring_up());
    rt_->start_inline();
    ASSERT_TRUE(until(State::kIdle, 400)) << describe(*rt_);
    std::uint8_t slot = 0;
    std::string why;
    ASSERT_TRUE(stage(*rt_, paper_job_bytes(), slot, why)) << why;
    ASSERT_TRUE(rt_->controller().post(Command{CommandKind::kLoad, 1, slot}));
    run(1);
    ASSERT_EQ(rt_->controller().state(), State::kJobLoaded) << describe(*rt_);
  }
  bool until(State s, int limit) {
    for (int k = 0; k < limit && rt_->controller().state() != s; ++k) run(1);
    return rt_->controller().state() == s;
  }
  void run(int n) {
    TelemetrySample t;
    for (int k = 0; k < n; ++k) {
      rt_->run_cycles(1);
      while (rt_->controller().pop_telemetry(t)) {}
    }
  }

  ModuleInFrontOfCell module_;  // outlives the runtime
  std::unique_ptr<FwRuntime> rt_;
};

TEST_F(ThroughIoModule, NoPartPresentNoApproach) {
  ASSERT_FALSE(module_.io().part_present());
  ASSERT_TRUE(rt_->controller().post(Command{CommandKind::kStart, 2, 0}));
  // Up through enabling and ready; the approach begins only with the part in the fixture.
  for (int k = 0; k < 2000 && rt_->controller().state() != State::kFault; ++k) {
    run(1);
    ASSERT_NE(rt_->controller().state(), State::kApproach) << "approach without a part";
  }
  EXPECT_EQ(rt_->controller().state(), State::kFault) << describe(*rt_);
  EXPECT_EQ(rt_->controller().machine().latched_cause().kind, FaultKind::kSoftware);
  EXPECT_FALSE(module_.node().output(3));  // no arc
}

TEST_F(ThroughIoModule, ChainOpeningMidJobStopsTheRobots) {
  module_.node().set_input(0, true);  // part present
  ASSERT_TRUE(rt_->controller().post(Command{CommandKind::kStart, 2, 0}));
  ASSERT_TRUE(until(State::kApproach, 2000)) << describe(*rt_);
  run(100);
  ASSERT_EQ(rt_->controller().state(), State::kApproach) << describe(*rt_);
  module_.node().set_input(1, false);  // E-stop pressed: the chain opens
  int n = 0;
  while (rt_->controller().state() != State::kEstop && n < 50) {
    run(1);
    ++n;
  }
  ASSERT_EQ(rt_->controller().state(), State::kEstop) << describe(*rt_);
  EXPECT_LE(n, 3);  // the module sends the change at once; the driver reads it the next cycle
  EXPECT_EQ(rt_->controller().machine().latched_cause().kind, FaultKind::kEstopInput);
  for (int r = 0; r < 3; ++r) EXPECT_EQ(rt_->controller().master(r).request(), DriveRequest::kQuickStop);
  run(2);
  EXPECT_FALSE(module_.node().output(3));  // arc off on the wire
  EXPECT_EQ(module_.io().trip(), Cia401Trip::kChainOpen);
}

TEST(FwBringUp, EveryDriveFromItsFactoryStateToIdleAllocatesNothing_alloc) {
  FwRuntime rt(read_fw_config(data_dir() / "controllers" / "paper-sim.yaml"), RuntimeOptions{});
  rt.start_inline();
  long allocations = 0;
  std::uint64_t cycles = 0;
  {
    test::AllocCounter counter;  // from the first cycle: reset communication, 18 SDO scripts
    while (rt.controller().state() != State::kIdle && cycles < 2000) {
      rt.run_cycles(1);
      ++cycles;
    }
    allocations = counter.count();
  }
  ASSERT_EQ(rt.controller().state(), State::kIdle);
  EXPECT_GT(cycles, 60u);  // 68 SDO round trips per drive (one per cycle), boot-up, NMT start
  for (int r = 0; r < 3; ++r)
    for (std::size_t a = 0; a < 6; ++a) EXPECT_TRUE(rt.controller().master(r).axis(a).report.configured);
  EXPECT_EQ(allocations, 0) << "over " << cycles << " cycles";
}

// A job carries its own copy of the joint limits; the controller's robot models are the law.
TEST(FwAdmission, RefusesAJobWhoseLimitsAreWiderThanTheControllers) {
  FwRuntime rt(read_fw_config(data_dir() / "controllers" / "paper-sim.yaml"), RuntimeOptions{});
  JobView view;
  ASSERT_TRUE(view.open(paper_job_bytes()).ok());
  std::uint8_t slot = 0;
  std::string why;
  {
    Job job = to_job(view);
    job.robots[2].limits.upper[3] = 20.0;
    EXPECT_FALSE(stage(rt, encode_job(job), slot, why));
    EXPECT_NE(why.find("robot3 axis 4: upper limit 20"), std::string::npos) << why;
    EXPECT_NE(why.find("never widen"), std::string::npos) << why;
  }
  {
    Job job = to_job(view);
    job.robots[0].limits.max_velocity[1] = 1000.0;
    EXPECT_FALSE(stage(rt, encode_job(job), slot, why));
    EXPECT_NE(why.find("robot1 axis 2: speed limit 1000"), std::string::npos) << why;
  }
  EXPECT_FALSE(rt.store().load_pending());
  // Narrower limits are the job's to set, and the supervisor takes them.
  Job job = to_job(view);
  job.robots[0].limits.max_velocity[1] *= 0.5;
  ASSERT_TRUE(stage(rt, encode_job(job), slot, why)) << why;
  rt.start_inline();
  for (int k = 0; k < 400 && rt.controller().state() != State::kIdle; ++k) rt.run_cycles(1);
  ASSERT_TRUE(rt.controller().post(Command{CommandKind::kLoad, 1, slot}));
  rt.run_cycles(1);
  ASSERT_EQ(rt.controller().state(), State::kJobLoaded) << describe(rt);
}

// --no-io: a controller without its discrete I/O (no E-stop chain) may bring the drives up
// and never enable one; a start is rejected whatever the state.
TEST(FwMotion, WithoutMotionAllowedNoStartIsTakenAndNoDriveIsEnabled) {
  RuntimeOptions ro;
  ro.allow_motion = false;
  FwRuntime rt(read_fw_config(data_dir() / "controllers" / "paper-sim.yaml"), ro);
  EXPECT_FALSE(rt.controller().motion_allowed());
  rt.start_inline();
  for (int k = 0; k < 400 && rt.controller().state() != State::kIdle; ++k) rt.run_cycles(1);
  ASSERT_EQ(rt.controller().state(), State::kIdle) << describe(rt);
  std::uint8_t slot = 0;
  std::string why;
  ASSERT_TRUE(stage(rt, paper_job_bytes(), slot, why)) << why;
  ASSERT_TRUE(rt.controller().post(Command{CommandKind::kLoad, 1, slot}));
  rt.run_cycles(1);
  ASSERT_EQ(rt.controller().state(), State::kJobLoaded) << describe(rt);
  for (std::uint32_t id = 2; id < 5; ++id) {
    ASSERT_TRUE(rt.controller().post(Command{CommandKind::kStart, id, 0}));
    rt.run_cycles(200);
    EXPECT_EQ(rt.controller().state(), State::kJobLoaded) << describe(rt);
    ControllerStatus st;
    rt.controller().read_status(st);
    EXPECT_EQ(st.last_command_id, id);
    EXPECT_EQ(st.last_result, CommandResult::kRejected);
    for (int r = 0; r < 3; ++r) {
      EXPECT_NE(rt.controller().master(r).request(), DriveRequest::kEnabled) << "robot " << r + 1;
      for (std::size_t a = 0; a < 6; ++a) {
        EXPECT_NE(rt.controller().master(r).axis(a).power, cia402::PowerState::kOperationEnabled) << r << ":" << a;
      }
    }
  }
  EXPECT_EQ(rt.controller().motion_refusals(), 3u);
}

// The linux board takes a UDP (cannelloni) bus only when the run says it is a bench test, and
// without discrete I/O it never lets anything move.
TEST(FwMotion, LinuxBoardRefusesAUdpBusWithoutTestBusAndNoIoNeverMoves) {
  test::TempDir dir;
  const std::string text =
      "format: coweld-fw/1\nname: bench\nperiod: 0.005\nrobots:\n"
      "  - name: a\n    model: er16-1600\n    can: {kind: udp, local_port: 29001, remote: \"127.0.0.1:29002\"}\n"
      "    nodes: [1, 2, 3, 4, 5, 6]\n    counts_per_rad: [1000, 1000, 1000, 1000, 1000, 1000]\n";
  const FwConfig config = read_fw_config(dir.write("bench.yaml", text));
  RuntimeOptions ro;
  ro.board = BoardKind::kLinux;
  ro.linux_io_absent_ok = true;
  try {
    FwRuntime rt(config, ro);
    ADD_FAILURE() << "a UDP bus on the linux board was taken without --test-bus";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("robot a: can kind udp"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--test-bus"), std::string::npos) << e.what();
  }
  ro.test_bus = true;
  FwRuntime rt(config, ro);  // sockets bound on loopback, nothing sent until started
  EXPECT_FALSE(rt.controller().motion_allowed());
}

TEST(FwAdmission, RefusesAJobForAnotherCell) {
  FwRuntime rt(read_fw_config(data_dir() / "controllers" / "paper-sim.yaml"), RuntimeOptions{});
  JobView view;
  ASSERT_TRUE(view.open(paper_job_bytes()).ok());
  Job job = to_job(view);
  job.robots[1].name = "robot9";
  const std::vector<std::uint8_t> other = encode_job(job);
  std::uint8_t slot = 0;
  std::string why;
  EXPECT_FALSE(stage(rt, other, slot, why));
  EXPECT_NE(why.find("robot9"), std::string::npos) << why;
  EXPECT_FALSE(rt.store().load_pending());
  job = to_job(view);
  job.header.period = 0.004;
  for (std::size_t k = 0; k < job.samples.size(); ++k) job.samples[k].t = 0.004 * static_cast<double>(k);
  EXPECT_FALSE(stage(rt, encode_job(job), slot, why));
  EXPECT_NE(why.find("period"), std::string::npos) << why;
}
