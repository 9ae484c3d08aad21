#pragma once
// What the controller's end of the host link refused, by reason (published in status_t).

#include <cstdint>

namespace coweld::fw {

struct LinkCounters {
  std::uint64_t unsigned_messages = 0;  // commands without a signature (stop/estop obeyed anyway)
  std::uint64_t forged = 0;             // signature does not verify with the host key
  std::uint64_t replayed = 0;           // sequence number not above the last accepted one
  std::uint64_t truncated = 0;          // could not be decoded (short, malformed, wrong type)
  std::uint64_t bad_chunks = 0;         // chunk refused: bounds, size, CRC, inconsistent header
  std::uint64_t duplicate_chunks = 0;   // chunk already held (ignored, not an error)

  LinkCounters& operator+=(const LinkCounters& o) noexcept {
    unsigned_messages += o.unsigned_messages;
    forged += o.forged;
    replayed += o.replayed;
    truncated += o.truncated;
    bad_chunks += o.bad_chunks;
    duplicate_chunks += o.duplicate_chunks;
    return *this;
  }
};

}  // namespace coweld::fw
