#pragma once
// A board with no operating system behind it: the smallest complete implementation of the
// port's clock and discrete I/O (board/port.hpp), written without a single OS call, so the
// RT core can be run (and built for a bare-metal target) against it.
//
//  - ManualClock: virtual time that only moves when the executive sleeps. sleep_until_ns(t)
//    jumps to t and first calls the step hook, which is where a test advances what stands
//    in for the cell (drives answering on an in-memory bus, a sensor's datagrams).
//  - NullIo: the discrete I/O as plain memory: outputs are recorded, inputs are what the
//    test sets (E-stop chain closed, no collision, part present by default).
//
// Everything here is noexcept, allocation-free and lock-free; a single thread drives it.

#include "board/port.hpp"

#include <array>
#include <cstdint>

namespace coweld::board {

class ManualClock final : public BoardClock {
 public:
  /// Called from sleep_until_ns with the time before and after the jump (ns).
  using StepHook = void (*)(void* context, std::int64_t from_ns, std::int64_t to_ns);

  explicit ManualClock(std::int64_t start_ns = 0) noexcept : now_ns_(start_ns) {}

  std::int64_t now_ns() noexcept override { return now_ns_; }
  void sleep_until_ns(std::int64_t t) noexcept override;

  void set_step_hook(StepHook hook, void* context) noexcept {
    hook_ = hook;
    context_ = context;
  }
  /// Moves time forward by `ns` (a late wake-up, for tests), calling the hook.
  void advance(std::int64_t ns) noexcept { sleep_until_ns(now_ns_ + ns); }

 private:
  std::int64_t now_ns_;
  StepHook hook_ = nullptr;
  void* context_ = nullptr;
};

class NullIo final : public BoardIo {
 public:
  static constexpr int kMaxRobots = 8;

  void set_gripper(int robot, bool closed) noexcept override;
  void set_fixture_clamp(bool clamped) noexcept override { fixture_clamped_ = clamped; }
  void set_arc(bool on) noexcept override { arc_ = on; }
  bool workpiece_at_start(const Pose& /*t_wo*/) noexcept override { return part_present_; }
  bool estop_input() const noexcept override { return estop_open_; }
  std::uint32_t collision_inputs() const noexcept override { return collisions_; }

  // ---- the test's side ----
  void set_part_present(bool present) noexcept { part_present_ = present; }
  void set_estop_open(bool open) noexcept { estop_open_ = open; }
  void set_collision_inputs(std::uint32_t bits) noexcept { collisions_ = bits; }
  bool gripper_closed(int robot) const noexcept;
  bool fixture_clamped() const noexcept { return fixture_clamped_; }
  bool arc() const noexcept { return arc_; }

 private:
  std::array<bool, kMaxRobots> grippers_{};
  bool fixture_clamped_ = false;
  bool arc_ = false;
  bool part_present_ = true;
  bool estop_open_ = false;
  std::uint32_t collisions_ = 0;
};

}  // namespace coweld::board
