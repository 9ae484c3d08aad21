#pragma once
// A synthetic closed-chain scenario for the control pipeline, independent of the planner and
// the data files (so its outputs only change when the pipeline does): the paper cell's layout
// with the robots built in code, the object moving a few millimetres and a degree, measured
// joints a little off the commands, wrist wrenches that vary, the chain closing at cycle 20 and
// opening at cycle 260 (then the release blend). Run() hashes every output bit (FNV-1a over
// q_cmd, status and T_mr of every cycle) for a bit-exact comparison with another build of the
// pipeline.

#include "common/math/opw_kinematics.hpp"
#include "common/control/control_pipeline.hpp"
#include "test_robots.hpp"

#include <bit>
#include <cmath>
#include <cstdint>

namespace coweld::test {

struct PipelineScenario {
  RobotModel er16 = er16_1600();
  RobotModel ier8 = ier8_720();
  PipelineConfig config;
  Pose t_wo0 = translation(Vec3(0.5, -0.75, 0.45));
  std::array<Joints, 3> home{};
  static constexpr int kCycles = 400;
  static constexpr int kClose = 20;
  static constexpr int kOpen = 260;

  PipelineScenario(const PipelineScenario&) = delete;  // config points at the members
  PipelineScenario& operator=(const PipelineScenario&) = delete;
  PipelineScenario() {
    er16.tool = translation(Vec3(0.0, 0.0, 0.15));
    ier8.tool = translation(Vec3(0.0, 0.0, 0.30));
    for (auto& h : home) h << 0.0, 0.1, -0.1, 0.0, deg2rad(80.0), 0.0;
    PipelineConfig& c = config;
    c.robot_count = 3;
    const std::array<Pose, 3> bases{Pose::Identity(), translation(Vec3(0.0, -1.5, 0.0)),
                                    make_pose(rot_z(kPi), Vec3(0.95, -0.75, 0.30))};
    for (int i = 0; i < 3; ++i) {
      PipelineRobot& r = c.robots[static_cast<std::size_t>(i)];
      r.model = i < 2 ? &er16 : &ier8;
      r.base = bases[static_cast<std::size_t>(i)];
      r.transfer = i < 2;
      r.transfer_index = i < 2 ? i : -1;
      // The planned grasps are where the home TCPs are on the object at its start pose.
      r.grip_in_object = t_wo0.inverse() * r.base * tool_pose(*r.model, home[static_cast<std::size_t>(i)]);
    }
    c.object.mass = 0.18;
    c.object.inertia_body = Mat3::Identity() * 2e-4;
    c.com_in_object = Vec3(0.01, 0.0, 0.02);
    const ImpedanceGains outer{(Vec6() << 1, 1, 1, 0, 0, 0).finished(), (Vec6() << 65, 65, 65, 0, 0, 0).finished(), 0.0,
                               0.005, (Vec6() << 2000, 2000, 2000, 0, 0, 0).finished()};
    const ImpedanceGains inner{(Vec6() << 1, 1, 1, 0, 0, 0).finished(), (Vec6() << 90, 90, 90, 0, 0, 0).finished(), 0.01,
                               0.005};
    c.gains.outer = gains_for_mode(outer, ImpedanceMode::kAdaptive);
    c.gains.inner = gains_for_mode(inner, ImpedanceMode::kAdaptive);
    set_default_correction_limits(c.gains);
    c.internal_object[0] << 0.0, 0.0, 15.0, 0.0, 0.0, 0.0;
    c.dt = 0.005;
  }

  Pose object_at(int k) const {
    const double t = 0.005 * k;
    return translation(Vec3(0.003 * std::sin(1.3 * t), 0.002 * std::sin(0.7 * t), 0.001 * t)) * t_wo0 *
           rotation(rot_y(deg2rad(1.0) * std::sin(0.9 * t)));
  }

  /// Setpoint of cycle k; q_plan by IK of the planned grasps and torch on the planned object.
  void setpoint(int k, std::array<Joints, 3>& seed, PipelineSetpoint& sp) const {
    sp.t_wo = object_at(k);
    sp.com_velocity.setZero();
    sp.com_acceleration.setZero();
    for (int i = 0; i < 3; ++i) {
      const auto iu = static_cast<std::size_t>(i);
      const PipelineRobot& r = config.robots[iu];
      const Pose target = sp.t_wo * r.grip_in_object;
      Joints q;
      if (ik_nearest(*r.model, r.base.inverse() * target, seed[iu], q)) seed[iu] = q;
      sp.q_plan[iu] = seed[iu];
    }
    sp.closed_chain = k >= kClose && k < kOpen;
    sp.internal_scale = sp.closed_chain ? std::min(1.0, 0.02 * (k - kClose)) : 0.0;
  }

  /// Runs the scenario through `p` (configured by the caller); returns the FNV-1a hash of the
  /// outputs. `each` (optional) sees every cycle.
  template <class Each>
  std::uint64_t run(ControlPipeline& p, Each&& each) const {
    std::array<Joints, 3> seed = home;
    std::array<Joints, kMaxCellRobots> q0{};
    for (std::size_t i = 0; i < 3; ++i) q0[i] = home[i];
    p.reset(q0);
    PipelineSetpoint sp;
    PipelineMeasurement m;
    PipelineOutput out;
    std::array<Joints, kMaxCellRobots> last = q0;
    std::uint64_t h = 1469598103934665603ull;
    const auto mix = [&h](double v) {
      const auto u = std::bit_cast<std::uint64_t>(v);
      for (int b = 0; b < 8; ++b) {
        h ^= (u >> (8 * b)) & 0xFFu;
        h *= 1099511628211ull;
      }
    };
    for (int k = 0; k < kCycles; ++k) {
      setpoint(k, seed, sp);
      const double t = 0.005 * k;
      for (std::size_t i = 0; i < 3; ++i) {
        for (int a = 0; a < kAxes; ++a) m.q[i][a] = last[i][a] + 2e-5 * std::sin(3.0 * t + static_cast<double>(a + 3 * i));
        for (int a = 0; a < 6; ++a) {
          m.wrench_tcp[i][a] = i < 2 ? (a < 3 ? 4.0 : 0.05) * std::sin(0.8 * t + static_cast<double>(a) + static_cast<double>(i)) : 0.0;
        }
      }
      p.step(sp, m, out);
      each(k, sp, m, out);
      for (std::size_t i = 0; i < 3; ++i) {
        for (int a = 0; a < kAxes; ++a) mix(out.q_cmd[i][a]);
      }
      mix(static_cast<double>(static_cast<int>(out.status)));
      for (int e = 0; e < 16; ++e) mix(out.t_wo_corrected.matrix()(e / 4, e % 4));
      last = out.q_cmd;
    }
    return h;
  }
  std::uint64_t run(ControlPipeline& p) const {
    return run(p, [](int, const PipelineSetpoint&, const PipelineMeasurement&, const PipelineOutput&) {});
  }
};

}  // namespace coweld::test
