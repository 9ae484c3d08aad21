#include "host/link/status_listener.hpp"

#include "common/link/answer_signing.hpp"
#include "common/link/link_protocol.hpp"
#include "host/link/lcm_decode.hpp"

#include <coweld_lcm/status_request_t.hpp>
#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <chrono>
#include <span>
#include <stdexcept>
#include <utility>

namespace coweld::link {

template <class T>
bool StatusListener::take(const lcm::ReceiveBuffer* rbuf, AnswerFreshness& freshness, std::optional<T>& into) {
  const std::span<const std::uint8_t> raw(static_cast<const std::uint8_t*>(rbuf->data), rbuf->data_size);
  CellId from;
  if (cell_of_message(raw, from) && !(from == cell_)) {
    ++foreign_;  // another controller on the group: its own key, its own host
    return false;
  }
  if (!verify_answer(raw, controller_key_)) {
    ++forged_;
    return false;
  }
  T m;
  if (!decode_message(rbuf->data, rbuf->data_size, m)) {
    ++undecodable_;
    return false;
  }
  const AnswerStamp stamp{static_cast<std::uint64_t>(m.boot_id), static_cast<std::uint64_t>(m.answer_sequence),
                          m.unix_time_ns};
  if (!freshness.accept(stamp)) {
    ++stale_;
    return false;
  }
  into = std::move(m);
  return true;
}

StatusListener::StatusListener(lcm::LCM& lcm, const CellId& cell, const PublicKey& controller_key,
                               bool telemetry)
    : lcm_(&lcm), cell_(cell), controller_key_(controller_key) {
  if (cell_.empty()) throw std::invalid_argument("status: no cell id");
  status_sub_ = lcm_->subscribe(kStatusChannel, &StatusListener::on_status, this);
  if (status_sub_ == nullptr) throw std::runtime_error("cannot subscribe to the status channel");
  if (telemetry) {
    telemetry_sub_ = lcm_->subscribe(kTelemetryChannel, &StatusListener::on_telemetry, this);
    if (telemetry_sub_ == nullptr) throw std::runtime_error("cannot subscribe to the telemetry channel");
  }
}

StatusListener::~StatusListener() {
  if (status_sub_ != nullptr) lcm_->unsubscribe(status_sub_);
  if (telemetry_sub_ != nullptr) lcm_->unsubscribe(telemetry_sub_);
}

void StatusListener::on_status(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (!take(rbuf, status_freshness_, status_)) return;
  ++statuses_;
  if (awaited_nonce_ != 0 && static_cast<std::uint64_t>(status_->request_nonce) == awaited_nonce_) answered_ = status_;
}

void StatusListener::on_telemetry(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  (void)take(rbuf, telemetry_freshness_, telemetry_);
}

std::optional<coweld_lcm::status_t> StatusListener::wait(double seconds) {
  using Clock = std::chrono::steady_clock;
  const std::uint64_t before = statuses_;
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  while (statuses_ == before) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) return std::nullopt;
    if (lcm_->handleTimeout(static_cast<int>(std::min<long long>(left, 20))) < 0)
      throw std::runtime_error("LCM receive failed");
  }
  return status_;
}

std::optional<coweld_lcm::status_t> StatusListener::request(double seconds) {
  using Clock = std::chrono::steady_clock;
  std::uint64_t nonce = 0;
  while (nonce == 0) nonce = random_u64();
  coweld_lcm::status_request_t r{};
  r.nonce = static_cast<std::int64_t>(nonce);
  cell_.to_wire(r.cell_id);
  awaited_nonce_ = nonce;
  answered_.reset();
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  auto next_send = Clock::now();
  while (!answered_) {
    const auto now = Clock::now();
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - now).count();
    if (left <= 0) break;
    if (now >= next_send) {
      if (lcm_->publish(kStatusRequestChannel, &r) != 0) throw std::runtime_error("LCM publish of the status request failed");
      next_send = now + std::chrono::milliseconds(250);
    }
    if (lcm_->handleTimeout(static_cast<int>(std::min<long long>(left, 20))) < 0)
      throw std::runtime_error("LCM receive failed");
  }
  awaited_nonce_ = 0;
  std::optional<coweld_lcm::status_t> got = std::move(answered_);
  answered_.reset();
  return got;
}

}  // namespace coweld::link
