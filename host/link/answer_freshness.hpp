#pragma once
// Host: is a signed controller answer (status_t, telemetry_t) newer than the last one verified
// on its channel? A replayed genuine status (captured earlier, sent again) verifies, so its
// stamp decides: within one start of the controller (the same boot_id) its answer_sequence must
// be above the last one taken; an answer of another start is taken only when its wall-clock
// stamp is later than the last one's (a restarted controller answers later, a replay of an
// older start earlier). Pure logic, no clock of its own.
//
// What it cannot do: tell the first answer a fresh listener sees from a replay (a new
// `coweld status` run has seen nothing yet); for that the host asks with a nonce
// (status_listener.hpp request(), status_request_t).

#include <cstdint>

namespace coweld::link {

/// The stamp every signed answer carries (job_ack_t, status_t, telemetry_t).
struct AnswerStamp {
  std::uint64_t boot_id = 0;
  std::uint64_t sequence = 0;      // answer_sequence
  std::int64_t unix_time_ns = 0;   // the controller's wall clock when it signed
};

class AnswerFreshness {
 public:
  /// True (and remembered) when `s` is newer than the last stamp accepted, or the first one.
  [[nodiscard]] bool accept(const AnswerStamp& s) noexcept;

  [[nodiscard]] bool seen() const noexcept { return seen_; }
  [[nodiscard]] const AnswerStamp& last() const noexcept { return last_; }

 private:
  bool seen_ = false;
  AnswerStamp last_{};
};

}  // namespace coweld::link
