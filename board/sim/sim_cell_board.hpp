#pragma once
// The simulated board: the whole simulated cell behind the board port, so the firmware runs
// on it unchanged (the port is board/port.hpp).
//
//  - clock: virtual time (ns). sleep_until_ns(t) is where the world moves: it hands the
//    frames the controller sent to the simulated CiA 402 drives (at SYNC each enabled drive
//    takes its target, commands the plant's servo and answers TPDO1 with the plant's
//    encoder), then integrates the plant up to t in steps of one F/T sample period, pumping
//    each simulated F/T sensor with the plant's sensor reading after each step. So the
//    controller sees what a real CSP cell shows: actual positions sampled at SYNC (one cycle
//    old when read), wrenches streamed over UDP at the sensor's rate.
//  - I/O: grippers close and open the plant's grasps, the fixture clamp holds the part,
//    workpiece_at_start() loads the part into the fixture at the job's pose and starts the
//    disturbance clock; the arc output is recorded; E-stop and collision inputs can be set
//    by tests (fault injection).
//  - pacing: speed = 0 runs as fast as the CPU allows; speed = s > 0 keeps virtual time at
//    most s times the wall time since the first sleep (1 = real time).
// The drives and sensors keep their own fault injection (drive(r, a), ft_server(r)).
//
// Threads: everything is the RT thread's (the controller calls the clock and the I/O), except
// set_estop_input / set_collision_inputs, which are atomic and may come from any thread.
// sleep_until_ns allocates nothing (the plant and drives are allocation-free per step; the F/T
// server's sendto is a system call on loopback).

#include "board/port.hpp"
#include "board/sim/cell_plant.hpp"
#include "board/sim/sim_cia402_drive.hpp"
#include "board/sim/inproc_datagram.hpp"
#include "board/sim/sim_ft_server.hpp"
#include "board/can_bus.hpp"
#include "common/model/cell_model.hpp"

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <vector>

namespace coweld::sim {

struct SimBoardRobot {
  PlantRobotSetup setup;            // model (with tool), real base, q0, F/T, grip point
  CanBus* device_bus = nullptr;     // the drives' end of this robot's bus
  std::array<std::uint8_t, kAxes> nodes{1, 2, 3, 4, 5, 6};
  Joints counts_per_rad = Joints::Constant(1048576.0 / (2.0 * kPi));
  std::array<std::int32_t, kAxes> zero_counts{};
  double heartbeat_period = 0.0;    // s: the drives' factory 0x1017 (the controller writes its own)
  std::array<SimDriveFaultKind, kAxes> drive_faults{};  // a misbehaving drive per axis (commissioning tests)
  // This robot's F/T sensor scaling (counts per N and per N m), as its controller expects.
  double ft_counts_per_force = etherdaq::kDefaultCountsPerForce;
  double ft_counts_per_torque = etherdaq::kDefaultCountsPerTorque;
};

struct SimBoardConfig {
  PlantConfig plant;                // object_pose0: where the part waits before a job
  std::vector<SimBoardRobot> robots;
  SimFtServerConfig ft;             // every simulated sensor (rate = the plant's F/T rate,
                                    // scaling = the robot's)
  double speed = 0.0;               // max virtual/wall time ratio; 0 = unpaced
};

/// The plant as a cell file describes it (cell_plant.hpp): servos, grasps, sensors, encoders
/// exact (the drives quantise to counts), disturbance, mass properties of the workpiece,
/// every robot at its home joints with its real base (calibration error included).
/// Throws std::runtime_error when a transfer robot has no grasp.
PlantConfig plant_config_from_cell(const CellModel& cell, double period, double substep);
std::vector<PlantRobotSetup> plant_robots_from_cell(const CellModel& cell);

class SimCellBoard final : public board::BoardClock, public board::BoardIo {
 public:
  /// Throws std::runtime_error on a bad configuration (bus missing, F/T socket).
  explicit SimCellBoard(const SimBoardConfig& config);
  ~SimCellBoard() override;
  SimCellBoard(const SimCellBoard&) = delete;
  SimCellBoard& operator=(const SimCellBoard&) = delete;

  // ---- BoardClock ----
  std::int64_t now_ns() noexcept override { return now_ns_; }
  void sleep_until_ns(std::int64_t t) noexcept override;

  // ---- BoardIo ----
  /// The start of a controller cycle: an injected stall or clock step takes effect here.
  void cycle() noexcept override;
  void set_gripper(int robot, bool closed) noexcept override;
  void set_fixture_clamp(bool clamped) noexcept override;
  void set_arc(bool on) noexcept override { arc_ = on; }
  bool workpiece_at_start(const Pose& t_wo) noexcept override;
  bool estop_input() const noexcept override { return estop_.load(std::memory_order_acquire); }
  std::uint32_t collision_inputs() const noexcept override {
    return collisions_.load(std::memory_order_acquire);
  }

  // ---- fault injection and observation ----
  void set_estop_input(bool open) noexcept { estop_.store(open, std::memory_order_release); }
  void set_collision_inputs(std::uint32_t bits) noexcept { collisions_.store(bits, std::memory_order_release); }
  /// Each of the next `cycles` controller cycles takes `ns` longer than it computes: the
  /// controller is preempted at the cycle's start while the cell (plant, drives, sensors)
  /// goes on (an overrun burst).
  void stall_cycles(int cycles, std::int64_t ns) noexcept {
    stall_cycles_ = cycles;
    stall_ns_ = ns;
  }
  /// At the next cycle's start the board clock jumps `ns` ahead while the cell stands still
  /// (a clock fault: the time the controller reads is wrong, not the world).
  void step_clock(std::int64_t ns) noexcept { clock_step_ns_ = ns; }
  bool arc() const noexcept { return arc_; }
  int robot_count() const noexcept { return static_cast<int>(robots_.size()); }
  /// The controller's end of robot r's simulated F/T sensor link (nullptr: it has none). The
  /// F/T driver opens and connects it like a socket; nothing leaves the process.
  board::Datagram* ft_link(int robot) noexcept;
  SimFtServer* ft_server(int robot) noexcept;
  SimCia402Drives& drives(int robot) noexcept { return *robots_[static_cast<std::size_t>(robot)].drives; }
  CellPlant& plant() noexcept { return plant_; }
  const CellPlant& plant() const noexcept { return plant_; }
  double time() const noexcept { return static_cast<double>(now_ns_) * 1e-9; }

 private:
  struct Robot {
    SimBoardRobot config;
    std::unique_ptr<SimCia402Drives> drives;
    std::unique_ptr<InprocDatagramPipe> ft_pipe;  // a(): the controller's end, b(): the sensor's
    std::unique_ptr<SimFtServer> ft;
    Joints pending = Joints::Zero();  // targets taken at this SYNC
    bool synced = false;
  };
  void step_once(std::int64_t until) noexcept;

  SimBoardConfig config_;
  CellPlant plant_;
  std::vector<Robot> robots_;
  std::int64_t now_ns_ = 0;
  std::int64_t ft_step_ns_ = 1'000'000;
  bool arc_ = false;
  std::atomic<bool> estop_{false};
  std::atomic<std::uint32_t> collisions_{0};
  int stall_cycles_ = 0;
  std::int64_t stall_ns_ = 0;
  std::int64_t clock_step_ns_ = 0;
  bool paced_ = false;
  std::chrono::steady_clock::time_point wall0_{};
  std::int64_t virt0_ns_ = 0;
};

}  // namespace coweld::sim
