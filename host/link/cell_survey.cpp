#include "host/link/cell_survey.hpp"

#include "common/link/answer_signing.hpp"
#include "common/link/link_protocol.hpp"
#include "host/link/lcm_decode.hpp"

#include <coweld_lcm/status_request_t.hpp>
#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <chrono>
#include <span>
#include <stdexcept>

namespace coweld::link {

namespace {

struct Collector {
  const std::vector<PublicKey>* keys = nullptr;
  std::uint64_t nonce = 0;
  std::map<std::string, SurveyedCell> cells;
  std::uint64_t undecodable = 0;

  void on_status(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    const std::span<const std::uint8_t> raw(static_cast<const std::uint8_t*>(rbuf->data), rbuf->data_size);
    coweld_lcm::status_t m;
    if (!decode_message(rbuf->data, rbuf->data_size, m)) {
      ++undecodable;
      return;
    }
    if (static_cast<std::uint64_t>(m.request_nonce) != nonce) return;  // periodic, or another host's
    const bool verified = std::any_of(keys->begin(), keys->end(),
                                      [&](const PublicKey& k) { return verify_answer(raw, k); });
    const std::string id(CellId::from_wire(m.cell_id).name());
    SurveyedCell& c = cells[id];
    ++c.answers;
    // A verified answer is never replaced by an unverified one of the same cell id.
    if (c.answers > 1 && c.verified && !verified) return;
    if (c.answers > 1 && c.verified == verified && m.boot_id == c.status.boot_id &&
        m.answer_sequence <= c.status.answer_sequence)
      return;
    c.cell_id = id;
    c.verified = verified;
    c.status = std::move(m);
  }
};

}  // namespace

SurveyResult survey_cells(lcm::LCM& lcm, const std::vector<PublicKey>& keys, double seconds) {
  using Clock = std::chrono::steady_clock;
  Collector col;
  col.keys = &keys;
  while (col.nonce == 0) col.nonce = random_u64();
  lcm::Subscription* sub = lcm.subscribe(kStatusChannel, &Collector::on_status, &col);
  if (sub == nullptr) throw std::runtime_error("cannot subscribe to the status channel");
  coweld_lcm::status_request_t r{};
  r.nonce = static_cast<std::int64_t>(col.nonce);  // cell_id all zeros: every controller
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  auto next_send = Clock::now();
  try {
    for (;;) {
      const auto now = Clock::now();
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now).count();
      if (left <= 0) break;
      if (now >= next_send) {
        if (lcm.publish(kStatusRequestChannel, &r) != 0) throw std::runtime_error("LCM publish of the status request failed");
        next_send = now + std::chrono::milliseconds(250);
      }
      if (lcm.handleTimeout(static_cast<int>(std::min<long long>(left, 20))) < 0)
        throw std::runtime_error("LCM receive failed");
    }
  } catch (...) {
    lcm.unsubscribe(sub);
    throw;
  }
  lcm.unsubscribe(sub);
  SurveyResult out;
  out.undecodable = col.undecodable;
  for (auto& [id, c] : col.cells) out.cells.push_back(std::move(c));
  return out;
}

}  // namespace coweld::link
