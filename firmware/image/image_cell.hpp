#pragma once
// The cell the bare-metal image runs: the controller configuration of the paper cell's
// simulated controller (data/controllers/paper-sim.yaml: period, robots, their OPW models and
// limits, drive nodes and encoder scaling, F/T scaling) and the first samples of the paper
// job, as plain data compiled into the image. The image has no file system and no YAML
// reader: tests/support/make_image_data.cpp writes image_data.cpp from those files at build
// time, so the image never drifts from them.

#include "common/model/robot_model.hpp"
#include "firmware/control/cell_controller.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace coweld::fw {

inline constexpr std::size_t kImageMaxRobots = 4;

struct ImageCell {
  std::array<RobotModel, kImageMaxRobots> models{};
  ControllerConfig controller;  // its robots point into models
  std::span<const std::uint8_t> job;
  std::size_t job_capacity = 0;  // the job store's buffers (>= the job)
};

/// Fills `cell` (start-up: allocates the robots' names and the controller's robot list).
void load_image_cell(ImageCell& cell);

/// What a platform gives the image run: arming its allocator trap after start-up, and the
/// number of allocations seen since (the bare-metal runtime traps at the first one instead).
struct ImageHooks {
  void (*arm_alloc_trap)() = nullptr;
  long (*allocations)() = nullptr;
};

struct ImageResult {
  bool ok = false;
  const char* what = "";  // why not, when !ok
  State state = State::kBoot;
  std::uint64_t cycles = 0;
  long allocations = 0;   // after start-up
  std::uint64_t overruns = 0;
  char fault[160] = {};   // the latched fault, formatted
};

/// The RT core on board/null with in-memory drives and F/T sensors: boots the buses, loads
/// the job, starts it and runs `cycles` cycles of the approach. Everything before the first
/// cycle is start-up; the hooks are armed from then on. With COWELD_IMAGE_INJECT_ALLOC the
/// cycle function allocates once per cycle (to prove the trap and its test can fail).
ImageResult run_image(std::uint64_t cycles, const ImageHooks& hooks);

}  // namespace coweld::fw
