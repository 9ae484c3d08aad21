#include "host/link/answer_freshness.hpp"

namespace coweld::link {

bool AnswerFreshness::accept(const AnswerStamp& s) noexcept {
  if (seen_) {
    const bool newer = s.boot_id == last_.boot_id ? s.sequence > last_.sequence
                                                  : s.unix_time_ns > last_.unix_time_ns;
    if (!newer) return false;
  }
  seen_ = true;
  last_ = s;
  return true;
}

}  // namespace coweld::link
