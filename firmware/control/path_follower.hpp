#pragma once
// Progress along the job's path. The job is sampled at the controller period, so at full
// speed the path parameter s (a fractional sample index) advances by one sample per cycle;
// pausing and stopping slow it down to zero along the same path (state Stopping in
// firmware/safety/state_machine.hpp), resuming speeds it up again, with a bounded change of
// rate per cycle so the joints never see a step in velocity.
//
// The setpoint at a fractional s interpolates the two neighbouring samples: joints and
// positions linearly, the object's orientation by slerp, its planned velocity scaled by the
// rate and its acceleration by the rate squared (the time scaling t' = rate * t of the plan).
// Pure functions, noexcept, no allocation.

#include "common/job/job_view.hpp"
#include "common/control/control_pipeline.hpp"

#include <cstdint>

namespace coweld::fw {

struct PathState {
  double s = 0.0;            // fractional sample index
  double rate = 0.0;         // samples per cycle (1 = as planned)
  double target_rate = 0.0;  // where rate is heading (0: stop, 1: run)
};

/// One cycle: the rate moves towards its target by at most `rate_step` (samples/cycle per
/// cycle), then s advances by the rate and is clamped to [0, last]. At `last` the rate is 0.
void advance_path(PathState& p, double last, double rate_step) noexcept;

/// Per-cycle rate step that brings the rate from 1 to 0 in `seconds` at period `dt`.
constexpr double rate_step_for(double seconds, double dt) noexcept {
  return seconds > dt ? dt / seconds : 1.0;
}

/// The job's setpoint at path parameter s (0 <= s <= sample_count - 1) moving at `rate`:
/// object pose, centre-of-mass motion, each robot's planned joints (robots beyond the job's
/// count untouched). Leaves closed_chain and internal_scale alone.
void interpolate_setpoint(const JobView& job, double s, double rate, PipelineSetpoint& sp) noexcept;

/// The planned joints of one robot at s.
Joints interpolate_joints(const JobView& job, double s, std::uint32_t robot) noexcept;

}  // namespace coweld::fw
