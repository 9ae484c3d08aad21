#pragma once
// Host: which controllers answer on this LCM group, by cell (`coweld status --all`). Sends one
// status_request_t with no cell id (all zeros: every controller answers, cell_id.hpp) and a
// fresh nonce, again every 0.25 s, and for `seconds` collects the statuses that carry that
// nonce back, one per cell id (the newest by its stamp). Each cell's controller signs with its
// own key: an answer is marked verified when it verifies with one of the public keys given,
// and is listed unverified otherwise (the host has not pinned that controller: anybody could
// have sent it, so nothing but a discovery list may be built on it).

#include "common/link/cell_id.hpp"
#include "common/link/signing.hpp"

#include <coweld_lcm/status_t.hpp>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace lcm {
class LCM;
class ReceiveBuffer;
}  // namespace lcm

namespace coweld::link {

struct SurveyedCell {
  std::string cell_id;           // as it came (the bytes up to the first zero)
  bool verified = false;         // with one of the keys given
  coweld_lcm::status_t status;   // the newest answer of that cell
  std::uint64_t answers = 0;     // answers of it heard in the window
};

struct SurveyResult {
  std::vector<SurveyedCell> cells;  // sorted by cell id
  std::uint64_t undecodable = 0;    // answers to the request that did not decode
};

/// Asks every controller on `lcm` for its status for `seconds` (see above). Throws
/// std::runtime_error when LCM cannot publish or receive.
SurveyResult survey_cells(lcm::LCM& lcm, const std::vector<PublicKey>& keys, double seconds);

}  // namespace coweld::link
