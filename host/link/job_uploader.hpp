#pragma once
// Host: uploads a job file to the controller over LCM (common/link/link_protocol.hpp) and returns
// its verdict. First the signed begin (header, sequence, a digest of every chunk), sent again
// every ack_timeout until the controller answers it (at most max_rounds times); a begin it
// refuses (busy, size) ends the upload as rejected with its reason; a replayed one (a used-up
// sequence) is not answered, so it ends as no_answer. Then
// rounds: each sends the chunks the controller reported missing plus at most `window` bytes of
// chunks not sent yet, then the signed commit, and waits for the answer: the chunks it still
// misses (next round), or its verdict. The commit doubles as the poll, and because the
// controller handles messages in order, its answer also paces the sender: never more than
// about a window is in flight, so a UDP receive buffer cannot overflow with a 10 MB burst. A
// round without an answer within ack_timeout only commits again (a commit is idempotent: after
// the verdict it returns the same verdict), so lost chunks, commits and acks all heal;
// max_rounds bounds the rounds that make no progress. If the controller answers that it holds
// nothing of the upload (restarted, released, or another begin replaced it), the upload stops
// with outcome no_answer and says so: beginning again needs a new sequence number (run again
// with resume, which sends what the controller lacks). A begin the controller cannot verify
// (another key) gets no answer at all, so that ends as no_answer too.
//
// The begin and the commit carry the same sequence number (the one given to upload()).
//
// Only the controller's answers count: every ack must verify with the controller's public key
// the host pins (common/link/answer_signing.hpp) and name the request it answers
// (request_digest of the begin while the begin is awaited, of the commit in the rounds; the
// COMPLETE notice: of the begin). An ack that does not verify (forged, unsigned, damaged) is
// counted in answers_forged, one of this upload that answers another request (a replayed or
// late genuine ack) in answers_stale, and neither ends a wait, decides the upload or makes the
// host give up: the upload goes on against the real controller.
//
// lcm::LCM is used directly: upload() calls lcm.handleTimeout() while it waits, so with
// memq:// the controller's handlers on the same instance run inside it (one-process tests).

#include "common/link/link_protocol.hpp"
#include "common/rt/loss_injector.hpp"
#include "common/link/signing.hpp"

#include <chrono>
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

namespace lcm {
class LCM;
class ReceiveBuffer;
class Subscription;
}  // namespace lcm
namespace coweld_lcm {
class job_ack_t;
}  // namespace coweld_lcm

namespace coweld::link {

struct UploadProgress {
  int round = 0;                 // 1-based
  std::size_t chunks_sent = 0;   // so far, resends included
  std::size_t chunks_acked = 0;  // received by the controller, from its last ack
  std::size_t chunk_count = 0;
};

struct UploadOptions {
  std::size_t chunk_size = kMaxChunkSize;  // bytes, 1..kMaxChunkSize
  /// New bytes sent per round (rounded up to whole chunks, at least one); 0: everything at
  /// once (fine for memq://, overflows UDP receive buffers with big jobs).
  std::size_t window = 2u << 20;
  std::chrono::milliseconds ack_timeout{2000};  // per round, from the commit (or the begin)
  int max_rounds = 10;           // rounds in a row without progress (or begins) before giving up
  std::uint64_t upload_id = 0;   // 0: a random one
  /// Resume an interrupted upload (same upload_id): the begin's answer says which chunks the
  /// controller still holds, and only the missing ones are sent.
  bool resume = false;
  // Loss injection (tests): seeded fractions of outgoing chunks and incoming acks dropped.
  double chunk_loss = 0.0;
  double ack_loss = 0.0;
  std::uint64_t loss_seed = 1;
  std::function<void(const UploadProgress&)> progress;  // optional, called once per round
};

enum class UploadOutcome : std::uint8_t {
  kAccepted,   // the controller validated and staged the job
  kRejected,   // the controller refused it: reason says why
  kNoAnswer,  // no verdict: none after max_rounds rounds, or the controller lost the upload
};
const char* to_string(UploadOutcome o) noexcept;

struct UploadResult {
  UploadOutcome outcome = UploadOutcome::kNoAnswer;
  std::string reason;              // the controller's (rejected), or what was last heard
  std::uint64_t upload_id = 0;
  std::uint64_t sequence = 0;
  std::uint32_t crc32 = 0;         // of the whole job
  std::size_t bytes = 0;
  std::size_t chunk_size = 0;
  std::size_t chunk_count = 0;
  std::size_t chunks_sent = 0;     // transmissions, resends included (injected losses too)
  std::size_t resends = 0;         // chunks_sent - chunk_count
  std::size_t begins_sent = 0;
  std::size_t commits_sent = 0;
  std::size_t acks_received = 0;   // acks of this upload, after injected loss
  std::size_t chunks_dropped = 0;  // injected
  std::size_t acks_dropped = 0;    // injected
  std::size_t answers_forged = 0;  // acks that did not verify with the controller key: ignored
  std::size_t answers_stale = 0;   // genuine acks of this upload answering another request: ignored
  std::size_t answers_foreign = 0; // acks of another cell's controller (same group): ignored
  int rounds = 0;                  // all rounds (window rounds included)
  double seconds = 0.0;            // wall time of upload()

  [[nodiscard]] bool accepted() const noexcept { return outcome == UploadOutcome::kAccepted; }
};

class JobUploader {
 public:
  /// Subscribes to the ack channel on `lcm` (which must outlive this). `key`: the host's
  /// secret key (signs begins and commits); `controller_key`: the controller's public key
  /// (every ack must verify with it). Throws std::invalid_argument on a bad chunk size,
  /// std::runtime_error if lcm is not good().
  /// `cell`: the cell uploaded to (carried and signed in the begin, commit and every chunk;
  /// an ack of another cell is ignored and counted in answers_foreign).
  JobUploader(lcm::LCM& lcm, const CellId& cell, const SecretKey& key,
              const PublicKey& controller_key, UploadOptions options);
  JobUploader(lcm::LCM& lcm, const CellId& cell, const SecretKey& key,
              const PublicKey& controller_key)
      : JobUploader(lcm, cell, key, controller_key, UploadOptions{}) {}
  ~JobUploader();
  JobUploader(const JobUploader&) = delete;
  JobUploader& operator=(const JobUploader&) = delete;

  /// Uploads `job`, its begin and commit signed with sequence number `sequence` (see
  /// sequence_file.hpp; one number per upload). Throws only
  /// on local errors (empty or oversized job, LCM publish failure); the controller's answer is
  /// in the result.
  UploadResult upload(std::span<const std::uint8_t> job, std::uint64_t sequence);

  [[nodiscard]] const UploadOptions& options() const noexcept { return options_; }

 private:
  struct Upload;  // one upload in progress (job_uploader.cpp)

  void handle_ack(const lcm::ReceiveBuffer* rbuf, const std::string& channel);

  // The stages of upload().
  /// Publishes raw bytes; throws std::runtime_error when LCM fails.
  void publish(const char* channel, const void* data, std::size_t n);
  /// Handles LCM until the awaited ack arrives (answered_) or ack_timeout passes.
  void wait_answer();
  /// The begin until answered; false: refused (outcome rejected) or never answered.
  bool begin_upload(Upload& u, const std::vector<std::uint8_t>& begin_wire);
  /// Chunk i, unless the injected loss drops it.
  void send_chunk(Upload& u, std::uint32_t i);
  /// The rounds after an answered begin; true when they reach a decision.
  bool send_rounds(Upload& u);
  /// A round's answer to the commit; true when it decides the upload, else `resend` gets the
  /// missing chunks below `next_new`.
  bool take_answer(Upload& u, std::uint32_t next_new, std::vector<std::uint32_t>& resend);

  lcm::LCM* lcm_;
  CellId cell_;
  SecretKey key_{};
  PublicKey controller_key_{};
  UploadOptions options_;
  lcm::Subscription* sub_ = nullptr;

  // The ack of the current upload that the wait loop is looking for.
  std::uint64_t waiting_for_ = 0;
  std::uint64_t waiting_sequence_ = 0;
  Digest begin_request_{};     // request_digest of this upload's begin
  Digest awaited_request_{};   // of the request whose answer ends the wait (begin, then commit)
  std::size_t answers_forged_ = 0;
  std::size_t answers_stale_ = 0;
  std::size_t answers_foreign_ = 0;
  bool answered_ = false;
  std::int8_t ack_state_ = 0;
  std::size_t ack_received_ = 0;
  std::size_t ack_count_ = 0;
  std::vector<std::uint32_t> ack_missing_;
  std::size_t ack_missing_total_ = 0;
  std::string ack_reason_;
  std::size_t acks_received_ = 0;
  LossInjector ack_loss_;
};

}  // namespace coweld::link
