#include "board/datagram.hpp"

namespace coweld::board {

const char* to_string(DatagramStatus s) noexcept {
  switch (s) {
    case DatagramStatus::kOk: return "ok";
    case DatagramStatus::kEmpty: return "empty";
    case DatagramStatus::kTruncated: return "datagram longer than the buffer";
    case DatagramStatus::kFull: return "transmit queue full";
    case DatagramStatus::kBadAddress: return "bad address";
    case DatagramStatus::kRefused: return "refused by the peer";
    case DatagramStatus::kNotOpen: return "not open";
    case DatagramStatus::kError: return "I/O error";
  }
  return "unknown datagram status";
}

}  // namespace coweld::board
