#pragma once
// What the controller's end of the host link refused, by reason (published in status_t).

#include <cstdint>

namespace coweld::fw {

struct LinkCounters {
  std::uint64_t unsigned_messages = 0;  // commands without a signature (stop/estop obeyed anyway)
  std::uint64_t forged = 0;             // signature does not verify with the host key (begins
                                        // and commits: not answered; a commit whose size or CRC
                                        // is not the held bytes' counts here too)
  std::uint64_t replayed = 0;           // sequence number not above the last accepted one
  std::uint64_t truncated = 0;          // could not be decoded (short, malformed, wrong type)
  std::uint64_t bad_chunks = 0;         // chunk refused: bounds, size, CRC, inconsistent header
  std::uint64_t duplicate_chunks = 0;   // chunk already held (ignored, not an error)
  std::uint64_t foreign_chunks = 0;     // chunk of no begun upload (other upload_id, or no begin)
  std::uint64_t digest_mismatch = 0;    // chunk whose data is not the begin's digest (also bad)
  std::uint64_t foreign_cell = 0;       // any message for another cell (not acted on)

  LinkCounters& operator+=(const LinkCounters& o) noexcept {
    unsigned_messages += o.unsigned_messages;
    forged += o.forged;
    replayed += o.replayed;
    truncated += o.truncated;
    bad_chunks += o.bad_chunks;
    duplicate_chunks += o.duplicate_chunks;
    foreign_chunks += o.foreign_chunks;
    digest_mismatch += o.digest_mismatch;
    foreign_cell += o.foreign_cell;
    return *this;
  }
};

}  // namespace coweld::fw
