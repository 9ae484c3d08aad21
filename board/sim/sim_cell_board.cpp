#include "board/sim/sim_cell_board.hpp"

#include "common/model/workpiece.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <thread>

namespace coweld::sim {

PlantConfig plant_config_from_cell(const CellModel& cell, double period, double substep) {
  PlantConfig pc;
  pc.substep = substep;
  pc.command_period = period;
  pc.servo = {cell.sim.servo_bandwidth, cell.sim.servo_damping};
  pc.grasp = cell.sim.grasp;
  pc.ft = cell.sim.ft;
  pc.encoder_resolution = 0.0;  // the drives report whole counts
  const Disturbance& d = cell.sim.disturbance;
  pc.disturbance.step = d.step_force;
  pc.disturbance.step_on = d.step_time;
  pc.disturbance.wave_amplitude = d.wave_amplitude;
  pc.disturbance.wave_frequency = d.wave_frequency;
  pc.disturbance.wave_start = d.wave_start;
  const MassProperties mass = mass_properties(cell.workpiece);
  pc.object_mass = mass.mass;
  pc.object_com = mass.com;
  pc.object_inertia = mass.inertia;
  pc.seed = cell.sim.seed;
  return pc;
}

std::vector<PlantRobotSetup> plant_robots_from_cell(const CellModel& cell) {
  std::vector<PlantRobotSetup> out;
  for (const CellRobot& r : cell.robots) {
    PlantRobotSetup s;
    s.model = r.model;
    s.real_base = r.base;
    for (const auto& be : cell.sim.base_errors) {
      if (be.robot == r.name) s.real_base = s.real_base * be.error;
    }
    s.q0 = r.home;
    s.has_ft_sensor = r.role == RobotRole::kTransfer;
    if (s.has_ft_sensor) {
      if (!r.grasp) throw std::runtime_error("cell " + cell.name + ": transfer robot " + r.name + " has no grasp");
      s.grip_in_object = r.grasp->tcp_in_object;
    }
    out.push_back(std::move(s));
  }
  return out;
}

namespace {

std::vector<PlantRobotSetup> setups_of(const SimBoardConfig& c) {
  std::vector<PlantRobotSetup> s;
  s.reserve(c.robots.size());
  for (const auto& r : c.robots) s.push_back(r.setup);
  return s;
}

std::int32_t to_counts(const SimBoardRobot& r, std::size_t a, double q) noexcept {
  return static_cast<std::int32_t>(std::lround(q * r.counts_per_rad[static_cast<Eigen::Index>(a)])) + r.zero_counts[a];
}

}  // namespace

SimCellBoard::SimCellBoard(const SimBoardConfig& config) : config_(config), plant_(config.plant, setups_of(config)) {
  const double ft_rate = config.plant.ft.rate;
  if (!(ft_rate > 0.0 && ft_rate <= 1e4)) throw std::runtime_error("sim board: F/T rate must be in (0, 10000] Hz");
  ft_step_ns_ = static_cast<std::int64_t>(std::llround(1e9 / ft_rate));
  robots_.reserve(config.robots.size());
  for (std::size_t i = 0; i < config.robots.size(); ++i) {
    const SimBoardRobot& rc = config.robots[i];
    if (rc.device_bus == nullptr) throw std::runtime_error("sim board: robot " + std::to_string(i + 1) + " has no bus");
    Robot r;
    r.config = rc;
    r.pending = rc.setup.q0;
    r.drives = std::make_unique<SimCia402Drives>(*rc.device_bus);
    for (std::size_t a = 0; a < kAxes; ++a) {
      SimDriveConfig d;
      d.node = rc.nodes[a];
      d.initial_counts = to_counts(rc, a, rc.setup.q0[static_cast<Eigen::Index>(a)]);
      d.heartbeat_period = rc.heartbeat_period;
      // The factor group as a real drive of this scaling would report it (0x6092 feed per revolution).
      d.counts_per_rev = static_cast<std::uint32_t>(
          std::llround(std::abs(rc.counts_per_rad[static_cast<Eigen::Index>(a)]) * 2.0 * kPi));
      d.fault = rc.drive_faults[a];
      d.seed = static_cast<std::uint32_t>(config.plant.seed + 7 * i + a);
      if (!r.drives->add(d)) throw std::runtime_error("sim board: robot " + std::to_string(i + 1) + " has a repeated node id");
    }
    if (rc.setup.has_ft_sensor) {
      SimFtServerConfig fc = config.ft;
      fc.rate_hz = ft_rate;
      fc.counts_per_force = rc.ft_counts_per_force;
      fc.counts_per_torque = rc.ft_counts_per_torque;
      fc.seed = config.plant.seed * 31 + i;
      r.ft_pipe = std::make_unique<InprocDatagramPipe>();
      // The sensor's end "listens" on the EtherDAQ port; the addresses are the pipe's only.
      (void)r.ft_pipe->b().open("127.0.0.1", etherdaq::kSensorPort);
      r.ft = std::make_unique<SimFtServer>(r.ft_pipe->b(), fc);
    }
    robots_.push_back(std::move(r));
  }
  // Position sources after robots_ is final (the lambdas keep the index, not a pointer).
  for (std::size_t i = 0; i < robots_.size(); ++i) {
    robots_[i].drives->set_position_source([this, i](std::size_t axis, std::int32_t target, double) {
      Robot& r = robots_[i];
      const auto a = static_cast<Eigen::Index>(axis);
      r.pending[a] = static_cast<double>(target - r.config.zero_counts[axis]) / r.config.counts_per_rad[a];
      r.synced = true;
      return to_counts(r.config, axis, plant_.encoder(static_cast<int>(i))[a]);
    });
  }
}

SimCellBoard::~SimCellBoard() = default;

board::Datagram* SimCellBoard::ft_link(int robot) noexcept {
  Robot& r = robots_[static_cast<std::size_t>(robot)];
  return r.ft_pipe ? &r.ft_pipe->a() : nullptr;
}

SimFtServer* SimCellBoard::ft_server(int robot) noexcept { return robots_[static_cast<std::size_t>(robot)].ft.get(); }

void SimCellBoard::step_once(std::int64_t until) noexcept {
  const double now = static_cast<double>(now_ns_) * 1e-9;
  for (std::size_t i = 0; i < robots_.size(); ++i) {
    Robot& r = robots_[i];
    r.synced = false;
    r.drives->step(now);
    if (r.synced) plant_.command(static_cast<int>(i), r.pending);
  }
  // Integrate to the next F/T sample instant (or `until`).
  const std::int64_t next = std::min(until, (now_ns_ / ft_step_ns_ + 1) * ft_step_ns_);
  plant_.advance(static_cast<double>(next - now_ns_) * 1e-9);
  now_ns_ = next;
  const double t = static_cast<double>(now_ns_) * 1e-9;
  for (std::size_t i = 0; i < robots_.size(); ++i) {
    Robot& r = robots_[i];
    if (!r.ft) continue;
    Vec6 mean;
    if (plant_.read_ft(static_cast<int>(i), mean) > 0) r.ft->set_wrench(mean);
    try {
      r.ft->pump(t);
    } catch (...) {
      // The simulated sensor failed to send: to the controller that is a silent sensor,
      // which its F/T timeout reports.
    }
  }
}

void SimCellBoard::sleep_until_ns(std::int64_t t) noexcept {
  if (config_.speed > 0.0 && !paced_) {
    paced_ = true;
    wall0_ = std::chrono::steady_clock::now();
    virt0_ns_ = now_ns_;
  }
  while (now_ns_ < t) step_once(t);
  if (config_.speed > 0.0) {
    const auto wall = wall0_ + std::chrono::nanoseconds(static_cast<std::int64_t>(
                                   static_cast<double>(now_ns_ - virt0_ns_) / config_.speed));
    std::this_thread::sleep_until(wall);
  }
}

void SimCellBoard::cycle() noexcept {
  if (clock_step_ns_ != 0) {
    now_ns_ += clock_step_ns_;
    virt0_ns_ += clock_step_ns_;  // pacing: the jump is not time to wait for
    clock_step_ns_ = 0;
  }
  if (stall_cycles_ > 0) {
    --stall_cycles_;
    sleep_until_ns(now_ns_ + stall_ns_);
  }
}

void SimCellBoard::set_gripper(int robot, bool closed) noexcept {
  if (robot < 0 || robot >= robot_count()) return;
  if (closed) {
    if (!plant_.attached(robot)) plant_.attach(robot);
  } else {
    plant_.release(robot);
  }
}

void SimCellBoard::set_fixture_clamp(bool clamped) noexcept { plant_.set_fixture(clamped); }

bool SimCellBoard::workpiece_at_start(const Pose& t_wo) noexcept {
  plant_.set_fixture(true);
  if (!plant_.place_object(t_wo)) return false;
  plant_.start_disturbance_clock();
  return true;
}

}  // namespace coweld::sim
