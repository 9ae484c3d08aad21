#include "board/can_bus.hpp"

namespace coweld {

const char* to_string(CanStatus s) noexcept {
  switch (s) {
    case CanStatus::kOk: return "ok";
    case CanStatus::kEmpty: return "empty";
    case CanStatus::kFull: return "transmit queue full";
    case CanStatus::kInvalid: return "invalid frame or argument";
    case CanStatus::kNotOpen: return "bus not open";
    case CanStatus::kIoError: return "I/O error";
    case CanStatus::kUnsupported: return "not supported by this system";
  }
  return "unknown CAN status";
}

}  // namespace coweld
