#include "firmware/safety/safety_supervisor.hpp"

#include "firmware/fieldbus/canopen_fault.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace coweld::fw {

namespace {

// `!(x <= limit)` rather than `x > limit`: a NaN measurement must trip, not pass.
constexpr bool exceeds(double x, double limit) noexcept { return !(x <= limit); }

int clamp_count(int n, int max) noexcept { return std::clamp(n, 0, max); }

std::int16_t idx(int i) noexcept { return static_cast<std::int16_t>(i); }

FaultCause cause(FaultKind k, const SafetyInputs& in, int robot, int axis, int sensor, double measured,
                 double limit) noexcept {
  return make_fault(k, in.cycle, idx(robot), idx(axis), idx(sensor), measured, limit);
}

bool armed(const SafetyInputs& in, std::uint32_t group) noexcept { return (in.checks & group) != 0; }

// The first axis of `value` whose magnitude exceeds `limit`, or -1.
int first_exceeding(const Vec6& value, const Vec6& limit) noexcept {
  for (int a = 0; a < kWrenchAxes; ++a) {
    if (exceeds(std::abs(value[a]), limit[a])) return a;
  }
  return -1;
}

// The first sensor whose wrench (or wrench rate) exceeds `limit` on an axis, as a cause naming
// the sensor, the robot it is mounted on and the axis.
std::optional<FaultCause> first_sensor_exceeding(FaultKind k, const SafetyInputs& in,
                                                 const std::array<Vec6, kMaxFtSensors>& values, const Vec6& limit,
                                                 const SafetyLimits& lim, int sensors) noexcept {
  for (int s = 0; s < sensors; ++s) {
    const auto si = static_cast<std::size_t>(s);
    const int a = first_exceeding(values[si], limit);
    if (a >= 0) return cause(k, in, lim.ft_robot[si], a, s, std::abs(values[si][a]), limit[a]);
  }
  return std::nullopt;
}

bool is_count_kind(FaultKind k) noexcept {
  return k == FaultKind::kFtTimeout || k == FaultKind::kDriveTimeout || k == FaultKind::kCycleOverrun;
}

const char* unit_of(const FaultCause& c) noexcept {
  switch (c.kind) {
    case FaultKind::kJointPosition:
    case FaultKind::kFollowingError: return "rad";
    case FaultKind::kJointSpeed: return "rad/s";
    case FaultKind::kContactForce:
    case FaultKind::kInternalForceError:
    case FaultKind::kExternalForceError: return c.axis >= 3 ? "N m" : "N";
    case FaultKind::kWrenchRate: return c.axis >= 3 ? "N m/s" : "N/s";
    case FaultKind::kFtTimeout:
    case FaultKind::kDriveTimeout:
    case FaultKind::kCycleOverrun: return "cycles";
    default: return "";
  }
}

constexpr std::array<const char*, kWrenchAxes> kWrenchAxisNames{"fx", "fy", "fz", "mx", "my", "mz"};

// Appends to buf at *used, keeping the snprintf contract of the caller.
void append(char* buf, std::size_t n, std::size_t* used, const char* text) noexcept {
  const int w = std::snprintf(*used < n ? buf + *used : nullptr, *used < n ? n - *used : 0, "%s", text);
  if (w > 0) *used += static_cast<std::size_t>(w);
}

}  // namespace

SafetyInputs::SafetyInputs() noexcept {
  for (auto& q : q_measured) q.setZero();
  for (auto& q : q_commanded) q.setZero();
  for (auto& q : qd_commanded) q.setZero();
  for (auto& q : q_previous) q.setZero();
  for (auto& w : ft_wrench) w.setZero();
  for (auto& w : ft_wrench_rate) w.setZero();
  for (auto& w : internal_error) w.setZero();
}

void set_robot_limits(SafetyLimits& limits, int robot, const JointLimits& joints, double speed_factor,
                      const FollowingWindow& following) noexcept {
  if (robot < 0 || robot >= kMaxRobots) return;
  RobotSafetyLimits& r = limits.robots[static_cast<std::size_t>(robot)];
  r.lower = joints.lower;
  r.upper = joints.upper;
  r.speed = joints.max_velocity * speed_factor;
  r.following_window = following.at_rest;
  for (int a = 0; a < kAxes; ++a) {
    const double growth = std::max(0.0, following.at_speed[a] - following.at_rest[a]);
    r.following_gain[a] = r.speed[a] > 0.0 ? growth / r.speed[a] : 0.0;
  }
}

JointLimits narrower_limits(const JointLimits& a, const JointLimits& b) noexcept {
  JointLimits n = a;
  n.lower = a.lower.cwiseMax(b.lower);
  n.upper = a.upper.cwiseMin(b.upper);
  n.max_velocity = a.max_velocity.cwiseMin(b.max_velocity);
  n.max_acceleration = a.max_acceleration.cwiseMin(b.max_acceleration);
  return n;
}

std::optional<FaultCause> check_safety(const SafetyLimits& lim, const SafetyInputs& in) noexcept {
  const int robots = clamp_count(lim.robot_count, kMaxRobots);
  const int sensors = clamp_count(lim.ft_count, kMaxFtSensors);

  // EStop class first: they decide the reaction.
  if (in.estop_input) return cause(FaultKind::kEstopInput, in, -1, -1, -1, 1.0, 0.0);
  for (int r = 0; r < robots; ++r) {
    if ((in.collision_inputs >> r) & 1u) return cause(FaultKind::kCollision, in, r, -1, -1, 1.0, 0.0);
  }
  const std::uint32_t overrun_limit = std::max<std::uint32_t>(lim.overrun_limit, 1u);
  if (in.overrun_streak >= overrun_limit) {
    return cause(FaultKind::kCycleOverrun, in, -1, -1, -1, in.overrun_streak, overrun_limit);
  }
  if (armed(in, kCheckDriveTimeout)) {
    for (int r = 0; r < robots; ++r) {
      for (int a = 0; a < kAxes; ++a) {
        const std::uint32_t age = in.drive_age[static_cast<std::size_t>(r)][static_cast<std::size_t>(a)];
        if (age > lim.drive_timeout_cycles) {
          return cause(FaultKind::kDriveTimeout, in, r, a, -1, age, lim.drive_timeout_cycles);
        }
      }
    }
  }

  if (armed(in, kCheckFtTimeout)) {
    for (int s = 0; s < sensors; ++s) {
      const std::uint32_t age = in.ft_age[static_cast<std::size_t>(s)];
      if (age > lim.ft_timeout_cycles) {
        return cause(FaultKind::kFtTimeout, in, lim.ft_robot[static_cast<std::size_t>(s)], -1, s, age,
                     lim.ft_timeout_cycles);
      }
    }
  }

  for (int r = 0; r < robots; ++r) {
    const auto ri = static_cast<std::size_t>(r);
    const RobotSafetyLimits& rl = lim.robots[ri];
    const Joints& q = in.q_measured[ri];
    if (armed(in, kCheckJointPosition)) {
      for (int a = 0; a < kAxes; ++a) {
        const double hi = rl.upper[a] + lim.position_margin;
        const double lo = rl.lower[a] - lim.position_margin;
        if (exceeds(q[a], hi)) return cause(FaultKind::kJointPosition, in, r, a, -1, q[a], hi);
        if (q[a] < lo) return cause(FaultKind::kJointPosition, in, r, a, -1, q[a], lo);
      }
    }
    if (armed(in, kCheckJointSpeed) && in.previous_valid && in.dt > 0.0) {
      for (int a = 0; a < kAxes; ++a) {
        const double v = std::abs(q[a] - in.q_previous[ri][a]) / in.dt;
        if (exceeds(v, rl.speed[a])) return cause(FaultKind::kJointSpeed, in, r, a, -1, v, rl.speed[a]);
      }
    }
    if (armed(in, kCheckFollowing)) {
      for (int a = 0; a < kAxes; ++a) {
        const double e = std::abs(in.q_commanded[ri][a] - q[a]);
        const double window = following_window_at(rl, a, in.qd_commanded[ri][a]);
        if (exceeds(e, window)) return cause(FaultKind::kFollowingError, in, r, a, -1, e, window);
      }
    }
  }

  if (armed(in, kCheckContactForce)) {
    if (auto c = first_sensor_exceeding(FaultKind::kContactForce, in, in.ft_wrench, lim.contact, lim, sensors)) return c;
  }
  if (armed(in, kCheckWrenchRate)) {
    if (auto c = first_sensor_exceeding(FaultKind::kWrenchRate, in, in.ft_wrench_rate, lim.wrench_rate, lim, sensors)) {
      return c;
    }
  }
  if (armed(in, kCheckInternalForce)) {
    for (int r = 0; r < robots; ++r) {
      if (((lim.internal_force_robots >> r) & 1u) == 0) continue;
      const auto ri = static_cast<std::size_t>(r);
      const int a = first_exceeding(in.internal_error[ri], lim.robots[ri].internal_error);
      if (a >= 0) {
        return cause(FaultKind::kInternalForceError, in, r, a, -1, std::abs(in.internal_error[ri][a]),
                     lim.robots[ri].internal_error[a]);
      }
    }
  }
  if (armed(in, kCheckExternalForce)) {
    const int a = first_exceeding(in.external_error, lim.external_error);
    if (a >= 0) {
      return cause(FaultKind::kExternalForceError, in, -1, a, -1, std::abs(in.external_error[a]),
                   lim.external_error[a]);
    }
  }
  return std::nullopt;
}

std::optional<FaultCause> SafetySupervisor::check(SafetyInputs& in, bool overrun_this_cycle) noexcept {
  overrun_streak_ = next_streak(overrun_streak_, overrun_this_cycle);
  in.overrun_streak = overrun_streak_;
  in.previous_valid = previous_valid_;
  in.q_previous = previous_;
  // The wrench rate over wrench_rate_cycles; none (zero) until that many cycles are remembered.
  const int span = std::clamp(limits_.wrench_rate_cycles, 1, kWrenchRateMaxCycles);
  const int sensors = clamp_count(limits_.ft_count, kMaxFtSensors);
  for (int s = 0; s < kMaxFtSensors; ++s) in.ft_wrench_rate[static_cast<std::size_t>(s)].setZero();
  if (wrench_count_ >= span && in.dt > 0.0) {
    const int old = (wrench_head_ - span + kWrenchRateMaxCycles) % kWrenchRateMaxCycles;
    for (int s = 0; s < sensors; ++s) {
      const auto si = static_cast<std::size_t>(s);
      in.ft_wrench_rate[si] = (in.ft_wrench[si] - wrenches_[static_cast<std::size_t>(old)][si]) / (span * in.dt);
    }
  }
  const std::optional<FaultCause> c = check_safety(limits_, in);
  previous_ = in.q_measured;
  previous_valid_ = true;
  wrenches_[static_cast<std::size_t>(wrench_head_)] = in.ft_wrench;
  wrench_head_ = (wrench_head_ + 1) % kWrenchRateMaxCycles;
  wrench_count_ = std::min(wrench_count_ + 1, kWrenchRateMaxCycles);
  if (c) ++trips_;
  return c;
}

void SafetySupervisor::reset_history() noexcept {
  previous_valid_ = false;
  overrun_streak_ = 0;
  wrench_count_ = 0;
}

std::size_t format_fault(const FaultCause& c, char* buf, std::size_t n) noexcept {
  if (n > 0) buf[0] = '\0';
  std::size_t used = 0;
  char part[96];
  append(buf, n, &used, to_string(c.kind));
  if (c.robot >= 0) {
    std::snprintf(part, sizeof part, " robot%d", c.robot + 1);
    append(buf, n, &used, part);
  }
  if (c.sensor >= 0) {
    std::snprintf(part, sizeof part, " sensor %d", c.sensor + 1);
    append(buf, n, &used, part);
  }
  if (c.axis >= 0) {
    if (is_force_fault(c.kind) && c.axis < kWrenchAxes) {
      std::snprintf(part, sizeof part, " %s", kWrenchAxisNames[static_cast<std::size_t>(c.axis)]);
    } else {
      std::snprintf(part, sizeof part, " axis %d", c.axis + 1);
    }
    append(buf, n, &used, part);
  }
  const char* unit = unit_of(c);
  const CanopenFault bus = unpack_detail(c.limit, c.measured);
  if (bus.kind != CanopenFaultKind::kNone) {
    // A CANopen master's fault (cell_controller.cpp cause_of): node, object, code and meaning.
    char detail[160];
    format_canopen_fault(bus, detail, sizeof detail);
    append(buf, n, &used, ": ");
    append(buf, n, &used, detail);
  } else if (is_count_kind(c.kind)) {
    const char* op = c.kind == FaultKind::kCycleOverrun ? ">=" : ">";
    std::snprintf(part, sizeof part, ": %.0f %s %s %.0f %s", c.measured, unit, op, c.limit, unit);
    append(buf, n, &used, part);
  } else if (c.kind == FaultKind::kDriveFault) {
    const bool codeable = c.measured >= 0.0 && c.measured <= 65535.0;  // a CiA 402 error code is 16 bits
    std::snprintf(part, sizeof part, ": error code 0x%04X", codeable ? static_cast<unsigned>(c.measured) : 0u);
    append(buf, n, &used, part);
  } else if (unit[0] != '\0') {
    const char* op = c.measured < c.limit ? "<" : ">";
    const int digits = is_force_fault(c.kind) ? 2 : 4;
    std::snprintf(part, sizeof part, ": %.*f %s %s %.*f %s", digits, c.measured, unit, op, digits, c.limit,
                  unit);
    append(buf, n, &used, part);
  }
  std::snprintf(part, sizeof part, " at cycle %llu", static_cast<unsigned long long>(c.cycle));
  append(buf, n, &used, part);
  return used;
}

}  // namespace coweld::fw
