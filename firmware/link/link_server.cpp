#include "firmware/link/link_server.hpp"

#include <array>
#include <cstdio>
#include <cstring>

#include "common/link/answer_signing.hpp"
#include "common/link/link_protocol.hpp"

#include <coweld_lcm/status_t.hpp>
#include <coweld_lcm/telemetry_t.hpp>
#include <lcm/lcm-cpp.hpp>

#include <span>

namespace coweld::fw {

LinkServer::LinkServer(lcm::LCM& lcm, const link::CellId& cell, JobReceiver& receiver,
                       CommandVerifier& verifier, AnswerSigner& signer, Options options)
    : lcm_(&lcm),
      cell_(cell),
      receiver_(&receiver),
      verifier_(&verifier),
      signer_(&signer),
      chunk_loss_(options.chunk_loss, options.loss_seed),
      ack_loss_(options.ack_loss, options.loss_seed ^ 0x5DEECE66Dull) {
  // Reserve the ack's variable parts once, so that filling it later never allocates.
  ack_msg_.missing.reserve(link::kAckMaxMissing);
  ack_msg_.reason.reserve(ack_.reason.size());
  subs_[0] = lcm_->subscribe(link::kChunkChannel, &LinkServer::handle_chunk, this);
  subs_[1] = lcm_->subscribe(link::kCommitChannel, &LinkServer::handle_commit, this);
  subs_[2] = lcm_->subscribe(link::kCommandChannel, &LinkServer::handle_command, this);
  subs_[3] = lcm_->subscribe(link::kBeginChannel, &LinkServer::handle_begin, this);
  subs_[4] = lcm_->subscribe(link::kStatusRequestChannel, &LinkServer::handle_status_request, this);
  if (subs_[0] != nullptr) subs_[0]->setQueueCapacity(options.chunk_queue);
}

LinkServer::~LinkServer() {
  for (lcm::Subscription* s : subs_)
    if (s != nullptr) lcm_->unsubscribe(s);
}

int LinkServer::handle(int timeout_ms) { return lcm_->handleTimeout(timeout_ms); }

bool LinkServer::mine(const link::CellId& wire) noexcept {
  if (wire == cell_) return true;
  ++decode_counters_.foreign_cell;
  return false;
}

template <class M>
void LinkServer::publish_signed(const char* channel, M& m) {
  cell_.to_wire(m.cell_id);
  const std::span<const std::uint8_t> bytes = signer_->seal(m);
  if (bytes.empty()) return;
  lcm_->publish(channel, bytes.data(), static_cast<unsigned>(bytes.size()));
}

void LinkServer::send_ack(const Digest& request) {
  if (ack_loss_.drop()) {
    ++stats_.acks_dropped;
    return;
  }
  to_lcm(ack_, ack_msg_);
  std::memcpy(ack_msg_.request_digest, request.data(), request.size());
  publish_signed(link::kAckChannel, ack_msg_);
  ++stats_.acks_sent;
}

void LinkServer::handle_begin(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  ++stats_.begins;
  link::BeginView begin;
  const std::span<const std::uint8_t> raw(static_cast<const std::uint8_t*>(rbuf->data),
                                          rbuf->data_size);
  if (link::decode_begin(raw, begin) != link::DecodeStatus::kOk) {
    ++decode_counters_.truncated;
    return;
  }
  if (!mine(begin.cell)) return;
  // A begin that does not verify gets no answer (counted by the receiver): see
  // link_protocol.hpp, only what the host signed is answered. Nor does a genuine begin whose
  // sequence is used up (a replay, counted): its host is long done with it, and a refusal
  // would only tell whoever replays it that the controller is there.
  const BeginStatus status = receiver_->on_begin(begin, ack_);
  if (status == BeginStatus::kForged || status == BeginStatus::kReplayed) return;
  const Digest request = link::request_digest(raw);
  if (status == BeginStatus::kStarted || status == BeginStatus::kResumed ||
      status == BeginStatus::kRepeated)
    begin_request_ = request;
  send_ack(request);
}

void LinkServer::handle_chunk(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (chunk_loss_.drop()) {
    ++stats_.chunks_dropped;
    return;
  }
  ++stats_.chunks;
  link::ChunkView chunk;
  const std::span<const std::uint8_t> raw(static_cast<const std::uint8_t*>(rbuf->data),
                                          rbuf->data_size);
  if (link::decode_chunk(raw, chunk) != link::DecodeStatus::kOk) {
    ++decode_counters_.truncated;
    return;
  }
  if (!mine(chunk.cell)) return;
  if (receiver_->on_chunk(chunk) == ChunkStatus::kCompleted) {
    receiver_->make_ack(ack_);
    send_ack(begin_request_);  // answers no request: bound to the upload's begin
  }
}

void LinkServer::handle_commit(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  ++stats_.commits;
  if (commit_msg_.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) !=
      static_cast<int>(rbuf->data_size)) {
    ++decode_counters_.truncated;
    return;
  }
  const CommitView commit = to_commit_view(commit_msg_);
  if (!mine(commit.cell)) return;
  const Digest request = link::request_digest(
      std::span<const std::uint8_t>(static_cast<const std::uint8_t*>(rbuf->data), rbuf->data_size));
  // The host repeats a commit whose verdict ack it lost; the receiver may have been rebound
  // or released since (accept handler), so the verdict is kept here too.
  if (commit.upload_id != receiver_->upload_id() && last_verdict_.upload_id == commit.upload_id &&
      last_verdict_.state != UploadState::kIdle) {
    ack_ = last_verdict_;
    send_ack(request);
    return;
  }
  const UploadState before = receiver_->state();
  if (!receiver_->on_commit(commit, ack_)) return;  // did not verify: no answer (counted)
  const bool decided = receiver_->state() == UploadState::kAccepted ||
                       receiver_->state() == UploadState::kRejected;
  const bool accepted_now =
      before != UploadState::kAccepted && receiver_->state() == UploadState::kAccepted;
  // The caller takes the job first, so that the host hears ACCEPTED only once it is staged;
  // a job the caller refuses (another cell's, say) is answered REJECTED with its reason.
  if (accepted_now && accept_handler_) {
    std::array<char, 200> why{};
    if (!accept_handler_(*receiver_, why.data(), why.size())) {
      ack_.state = UploadState::kRejected;
      std::snprintf(ack_.reason.data(), ack_.reason.size(), "controller: %s", why.data());
      receiver_->release();
    }
  }
  if (decided) last_verdict_ = ack_;
  send_ack(request);
}

void LinkServer::handle_command(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  ++stats_.commands;
  if (command_msg_.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) !=
      static_cast<int>(rbuf->data_size)) {
    ++decode_counters_.truncated;
    return;
  }
  const CommandView view = to_command_view(command_msg_);
  if (!mine(view.cell)) return;  // not even a stop: another cell's stop is that cell's
  const CommandCheck check = verifier_->check(view);
  if (command_handler_) command_handler_(check);
}

// status_request_t is all fixed-size: the generated decoder reads 48 bytes and never
// allocates or throws; anything else than exactly one message is counted and dropped.
void LinkServer::handle_status_request(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (status_request_msg_.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) !=
      static_cast<int>(rbuf->data_size)) {
    ++decode_counters_.truncated;
    return;
  }
  // No cell id: a request to every controller on the group (not counted as foreign).
  const link::CellId asked = link::CellId::from_wire(status_request_msg_.cell_id);
  if (!asked.empty() && !mine(asked)) return;
  if (status_request_msg_.nonce == 0) return;  // "no request": the periodic statuses' value
  if (status_request_handler_) status_request_handler_(static_cast<std::uint64_t>(status_request_msg_.nonce));
}

void LinkServer::publish(coweld_lcm::status_t& status) { publish_signed(link::kStatusChannel, status); }

void LinkServer::publish(coweld_lcm::telemetry_t& telemetry) {
  publish_signed(link::kTelemetryChannel, telemetry);
}

LinkCounters LinkServer::counters() const noexcept {
  LinkCounters c = decode_counters_;
  c += receiver_->counters();
  c += verifier_->counters();
  return c;
}

}  // namespace coweld::fw
