#include "board/null/null_board.hpp"

namespace coweld::board {

void ManualClock::sleep_until_ns(std::int64_t t) noexcept {
  if (t <= now_ns_) return;  // already past: return at once, as the port requires
  const std::int64_t from = now_ns_;
  if (hook_ != nullptr) hook_(context_, from, t);
  now_ns_ = t;
}

void NullIo::set_gripper(int robot, bool closed) noexcept {
  if (robot >= 0 && robot < kMaxRobots) grippers_[static_cast<std::size_t>(robot)] = closed;
}

bool NullIo::gripper_closed(int robot) const noexcept {
  return robot >= 0 && robot < kMaxRobots && grippers_[static_cast<std::size_t>(robot)];
}

}  // namespace coweld::board
