#pragma once
// What the controller derives from a job when it becomes active: the control pipeline's
// configuration (bases, grasps and gains from the job, kinematic models from the controller's
// configuration), the phase boundaries and the desired internal-force profile from its
// events. make_job_program is noexcept and allocation-free; the comms thread runs it when it
// admits a job (CellController::admit), so a job that would fail here is refused before it is
// staged, and the RT thread only copies the result at the swap.
//
// Phases (sample indices, from the events):
//   approach [0, grasp)   grasp [grasp, arc_on)   weld [arc_on, arc_off)
//   release [arc_off, release)   retreat [release, last]
// where grasp / arc_on are the first such events and arc_off / release the last ones. A job
// without grasp, arc_on, arc_off and release events is refused.

#include "common/control/impedance.hpp"
#include "common/control/internal_force_profile.hpp"
#include "common/job/job_view.hpp"
#include "common/control/control_pipeline.hpp"
#include "firmware/safety/state_machine.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace coweld::fw {

struct JobProgram {
  PipelineConfig pipeline;
  InternalForceProfile profile;  // times along the path (s = sample index * period)
  std::uint64_t grasp_sample = 0;
  std::uint64_t arc_on_sample = 0;
  std::uint64_t arc_off_sample = 0;
  std::uint64_t release_sample = 0;
  std::uint64_t last_sample = 0;
  std::uint32_t robot_count = 0;
  std::uint32_t transfer_mask = 0;  // bit r: robot r is a transfer robot
  double period = 0.0;
};

/// Sample index at which `phase` ends (the next phase begins); last_sample for retreat and
/// for states that are not job phases.
std::uint64_t phase_end(const JobProgram& p, State phase) noexcept;

/// Builds the program. `models[r]` is the controller's model of job robot r (same order and
/// count as the job). On failure returns false and writes the reason into why (NUL-ended).
bool make_job_program(const JobView& job, std::span<const RobotModel* const> models, ImpedanceMode mode,
                      JobProgram& out, char* why, std::size_t why_size) noexcept;

/// The impedance mode a job asks for.
ImpedanceMode mode_of(JobControllerMode m) noexcept;

}  // namespace coweld::fw
