// The RT core (coweld_fw_rt: executive, state machine, supervisor, CANopen master, F/T driver,
// cell controller) composed by hand on board/null, the port with no operating system: a
// manual clock, discrete I/O in memory, in-process CAN buses and datagram pipes. No socket,
// no thread, no file is touched while it runs. This is what a new RTOS port does in its
// composition root, and the proof that the core needs nothing else from a board.
//
// The job is the paper job the build planned (COWELD_PAPER_JOB), read through the RT job
// view only; the drives are board/sim's CiA 402 devices following their targets at SYNC, the
// F/T sensors board/sim's EtherDAQ devices reading no load. The core must boot its buses,
// admit and load the job, enable the drives and follow the approach, without allocating.

#include "board/null/null_board.hpp"
#include "board/sim/inproc_can_bus.hpp"
#include "board/sim/inproc_datagram.hpp"
#include "board/sim/sim_cia402_drive.hpp"
#include "board/sim/sim_ft_server.hpp"
#include "common/files/data_paths.hpp"
#include "common/job/job_view.hpp"
#include "firmware/app/fw_config.hpp"
#include "firmware/app/fw_runtime.hpp"  // controller_config(): FwConfig -> ControllerConfig
#include "firmware/control/cell_controller.hpp"
#include "firmware/runtime/executive.hpp"
#include "firmware/safety/safety_supervisor.hpp"
#include "support/alloc_counter.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <memory>
#include <vector>

#ifndef COWELD_PAPER_JOB
#error "COWELD_PAPER_JOB is defined by tests/CMakeLists.txt"
#endif

namespace coweld::fw {
namespace {

std::vector<std::uint8_t> read_paper_job() {
  std::ifstream in(COWELD_PAPER_JOB, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// What stands in for the cell: per robot a bus with six drives, and an F/T sensor on a pipe
/// for the transfer robots. Stepped from the manual clock's hook, as a board's interrupt or
/// its bus driver would be.
struct NullCell {
  struct Robot {
    sim::InprocCanBus bus;
    std::unique_ptr<sim::SimCia402Drives> drives;
    sim::InprocDatagramPipe ft_pipe;
    std::unique_ptr<sim::SimFtServer> ft;
    std::array<std::int32_t, kAxes> reached{};  // counts the servo stands at (last SYNC's target)
  };
  std::vector<std::unique_ptr<Robot>> robots;

  static void step(void* self, std::int64_t /*from_ns*/, std::int64_t to_ns) {
    auto* cell = static_cast<NullCell*>(self);
    const double t = static_cast<double>(to_ns) * 1e-9;
    for (auto& r : cell->robots) {
      r->drives->step(t);
      if (r->ft) r->ft->pump(t);
    }
  }
};

class RtCoreOnNullBoard : public ::testing::Test {
 protected:
  void SetUp() override {
    config_ = read_fw_config(data_dir() / "controllers" / "paper-sim.yaml");
    job_bytes_ = read_paper_job();
    ASSERT_FALSE(job_bytes_.empty()) << COWELD_PAPER_JOB;
    JobView job;
    ASSERT_TRUE(job.open(job_bytes_).ok());

    ControllerConfig cc = controller_config(config_);
    for (std::size_t r = 0; r < config_.robots.size(); ++r) {
      const FwRobotConfig& fr = config_.robots[r];
      auto robot = std::make_unique<NullCell::Robot>();
      robot->drives = std::make_unique<sim::SimCia402Drives>(robot->bus.device());
      // The drives power up where the job starts (the core refuses a start far from it).
      const JobRobotSample s0 = job.robot_sample(0, static_cast<std::uint32_t>(r));
      for (std::size_t a = 0; a < kAxes; ++a) {
        sim::SimDriveConfig d;
        d.following_window = 1 << 30;  // the servo's lag is the controller's to judge
        d.node = fr.nodes[a];
        d.counts_per_rev = static_cast<std::uint32_t>(
            std::llround(std::abs(fr.counts_per_rad[static_cast<Eigen::Index>(a)]) * 2.0 * kPi));
        d.initial_counts = static_cast<std::int32_t>(
            std::lround(s0.q[static_cast<Eigen::Index>(a)] * fr.counts_per_rad[static_cast<Eigen::Index>(a)])) +
            fr.zero_counts[a];
        ASSERT_TRUE(robot->drives->add(d));
        robot->reached[a] = d.initial_counts;
      }
      // A servo that reaches each target by the next SYNC: the drive reports the position of
      // the previous target, the one-period transport delay a real axis adds.
      NullCell::Robot* rp = robot.get();
      robot->drives->set_position_source([rp](std::size_t axis, std::int32_t target, double) {
        const std::int32_t at = rp->reached[axis];
        rp->reached[axis] = target;
        return at;
      });
      cc.robots[r].bus = &robot->bus.master();
      if (cc.robots[r].has_ft) {
        ASSERT_EQ(robot->ft_pipe.b().open(nullptr, etherdaq::kSensorPort), board::DatagramStatus::kOk);
        sim::SimFtServerConfig fc;
        fc.counts_per_force = fr.ft->counts_per_force;
        fc.counts_per_torque = fr.ft->counts_per_torque;
        robot->ft = std::make_unique<sim::SimFtServer>(robot->ft_pipe.b(), fc);
        // No load, but a live sensor's noise (a few counts of Tz): the controller refuses a
        // sensor whose counts froze.
        robot->ft->set_wrench_source([](double t) {
          Vec6 w = Vec6::Zero();
          w[5] = 1e-4 * std::sin(2.0 * 3.141592653589793 * 37.0 * t);
          return w;
        });
        cc.robots[r].ft_link = &robot->ft_pipe.a();
        cc.robots[r].ft.port = etherdaq::kSensorPort;
      }
      cell_.robots.push_back(std::move(robot));
    }
    clock_.set_step_hook(&NullCell::step, &cell_);
    store_ = std::make_unique<JobStore>(config_.job_capacity);
    controller_ = std::make_unique<CellController>(cc, io_, *store_);
    char why[256] = {};
    ASSERT_TRUE(controller_->configure(why, sizeof why)) << why;
    ExecutiveConfig ec;
    ec.period_ns = static_cast<std::int64_t>(std::llround(config_.period * 1e9));
    ec.overrun_limit = config_.overrun_limit;
    executive_ = std::make_unique<Executive>(clock_, ec, CycleFunction::bind(*controller_));
    controller_->set_executive(executive_.get());
    const std::int64_t t0 = clock_.now_ns();
    ASSERT_TRUE(controller_->start(t0, why, sizeof why)) << why;
    executive_->start_at(t0 + ec.period_ns);
  }

  std::uint64_t run_until(State s, std::uint64_t limit) {
    std::uint64_t n = 0;
    while (controller_->state() != s && n < limit) {
      executive_->run_cycles(1);
      ++n;
    }
    return n;
  }

  void load_job() {
    const std::uint8_t slot = store_->staging_slot();
    ASSERT_NE(slot, kNoSlot);
    auto buf = store_->buffer(slot);
    ASSERT_LE(job_bytes_.size(), buf.size());
    std::memcpy(buf.data(), job_bytes_.data(), job_bytes_.size());
    JobView view;
    ASSERT_TRUE(view.open(buf.first(job_bytes_.size())).ok());
    char why[256] = {};
    ASSERT_TRUE(controller_->admit(slot, view, why, sizeof why)) << why;
    ASSERT_TRUE(controller_->post(Command{CommandKind::kLoad, 1, slot}));
  }

  FwConfig config_;
  std::vector<std::uint8_t> job_bytes_;
  NullCell cell_;
  board::ManualClock clock_;
  board::NullIo io_;
  std::unique_ptr<JobStore> store_;
  std::unique_ptr<CellController> controller_;
  std::unique_ptr<Executive> executive_;
};

TEST_F(RtCoreOnNullBoard, BootsLoadsEnablesAndFollowsTheApproach) {
  ASSERT_LT(run_until(State::kIdle, 2000), 2000u) << to_string(controller_->state());
  load_job();
  ASSERT_LT(run_until(State::kJobLoaded, 10), 10u) << to_string(controller_->state());
  ASSERT_TRUE(controller_->post(Command{CommandKind::kStart, 2, 0}));
  ASSERT_LT(run_until(State::kApproach, 2000), 2000u) << to_string(controller_->state());

  // The approach moves every drive along the job: after 100 cycles the commanded joints have
  // left the first sample, the drives followed (one period behind), and nothing faulted.
  {
    test::AllocCounter counter;  // the cycle allocates nothing
    executive_->run_cycles(100);
    EXPECT_EQ(counter.count(), 0);
  }
  char cause[256] = {};
  format_fault(controller_->machine().latched_cause(), cause, sizeof cause);
  EXPECT_EQ(controller_->state(), State::kApproach) << to_string(controller_->state()) << ": " << cause;
  JobView job;
  ASSERT_TRUE(job.open(job_bytes_).ok());
  double moved = 0.0;
  for (std::size_t r = 0; r < cell_.robots.size(); ++r) {
    const auto& drives = *cell_.robots[r]->drives;
    const FwRobotConfig& fr = config_.robots[r];
    const JobRobotSample s0 = job.robot_sample(0, static_cast<std::uint32_t>(r));
    for (std::size_t a = 0; a < kAxes; ++a) {
      const auto ai = static_cast<Eigen::Index>(a);
      const double q = static_cast<double>(drives.drive(a).actual() - fr.zero_counts[a]) / fr.counts_per_rad[ai];
      moved = std::max(moved, std::abs(q - s0.q[ai]));
      EXPECT_EQ(drives.drive(a).state(), cia402::PowerState::kOperationEnabled) << "robot " << r << " axis " << a;
    }
  }
  EXPECT_GT(moved, 1e-4);  // rad: the robots are under way
  EXPECT_EQ(executive_->stats().overruns(), 0u);  // virtual time: a cycle never overruns
}

}  // namespace
}  // namespace coweld::fw
