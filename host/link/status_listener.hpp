#pragma once
// Host: the controller's status (and, when asked, its telemetry) as it arrives on an LCM
// instance, for `coweld status`, `monitor`, `--wait` and the demo. Subscribed raw: a message
// must first verify with the controller's public key (common/link/answer_signing.hpp), then
// decode (decode_message, lcm_decode.hpp), then be newer than the last one taken on its
// channel (answer_freshness.hpp). What fails is counted and dropped: a forged, unsigned or
// replayed status never shows, and one malformed message cannot end the program.
//
// request() asks the controller for its status with a fresh random nonce (status_request_t)
// and takes only the signed status that carries it back: that one is newer than the request,
// which a listener that has seen nothing yet cannot otherwise know (a replayed genuine status
// of the controller's current start verifies and, to a fresh listener, is the newest).
//
// One cell (cell_id.hpp): the request names it, and an answer of another cell (another
// controller on the same group, with its own key) is counted in foreign(), not in forged().

#include "common/link/cell_id.hpp"
#include "common/link/signing.hpp"
#include "host/link/answer_freshness.hpp"

#include <coweld_lcm/status_t.hpp>
#include <coweld_lcm/telemetry_t.hpp>

#include <cstdint>
#include <optional>
#include <string>

namespace lcm {
class LCM;
class ReceiveBuffer;
class Subscription;
}  // namespace lcm

namespace coweld::link {

class StatusListener {
 public:
  /// Subscribes to the status channel (and the telemetry channel when `telemetry`); `lcm`
  /// must outlive this. `controller_key`: the controller's public key every answer must
  /// verify with.
  /// `cell`: the cell listened to (a valid, non-empty id).
  StatusListener(lcm::LCM& lcm, const CellId& cell, const PublicKey& controller_key,
                 bool telemetry = false);
  ~StatusListener();
  StatusListener(const StatusListener&) = delete;
  StatusListener& operator=(const StatusListener&) = delete;

  /// The last status / telemetry taken (none yet: empty).
  const std::optional<coweld_lcm::status_t>& status() const noexcept { return status_; }
  const std::optional<coweld_lcm::telemetry_t>& telemetry() const noexcept { return telemetry_; }
  /// Messages on these channels that verified but did not decode.
  std::uint64_t undecodable() const noexcept { return undecodable_; }
  /// Messages that did not verify with the controller key (forged, unsigned, damaged).
  std::uint64_t forged() const noexcept { return forged_; }
  /// Genuine messages not newer than the last one taken (replayed, or out of order).
  std::uint64_t stale() const noexcept { return stale_; }
  /// Answers of another cell's controller (their cell id is not ours): ignored.
  std::uint64_t foreign() const noexcept { return foreign_; }

  /// Handles LCM until a status arrives (one newer than any before this call) or `seconds`
  /// pass; the status, or none.
  std::optional<coweld_lcm::status_t> wait(double seconds);

  /// Asks for the status (status_request_t with a fresh nonce, sent again every 0.25 s) and
  /// handles LCM until the status answering it arrives or `seconds` pass; that status, or none.
  /// Throws std::runtime_error when LCM cannot publish or receive.
  std::optional<coweld_lcm::status_t> request(double seconds);

 private:
  void on_status(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void on_telemetry(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  /// Verified, decoded and fresh: into `into`.
  template <class T>
  bool take(const lcm::ReceiveBuffer* rbuf, AnswerFreshness& freshness, std::optional<T>& into);

  lcm::LCM* lcm_;
  CellId cell_;
  PublicKey controller_key_{};
  lcm::Subscription* status_sub_ = nullptr;
  lcm::Subscription* telemetry_sub_ = nullptr;
  std::optional<coweld_lcm::status_t> status_;
  std::optional<coweld_lcm::telemetry_t> telemetry_;
  AnswerFreshness status_freshness_;
  AnswerFreshness telemetry_freshness_;
  std::uint64_t statuses_ = 0;
  std::uint64_t awaited_nonce_ = 0;                 // of the request() in progress
  std::optional<coweld_lcm::status_t> answered_;    // the status that carried it
  std::uint64_t undecodable_ = 0;
  std::uint64_t forged_ = 0;
  std::uint64_t stale_ = 0;
  std::uint64_t foreign_ = 0;
};

}  // namespace coweld::link
