#pragma once
// The controller's end of a job upload (common/link/link_protocol.hpp): takes a signed begin,
// assembles job_chunk_t pieces into one caller-provided buffer, tells the host which chunks are
// still missing, and on the commit checks the whole job (size, CRC-32, the host's Ed25519
// signature, that it names the begun upload's sequence, then JobView::open) before it calls
// the job accepted.
//
// An upload exists only after a begin that verifies (host key, sequence above the last one
// accepted: the ReplayGuard shared with the command verifier). The begin's table holds a
// 16-byte BLAKE2b digest of every chunk, so nobody but the host can put bytes in the buffer:
// a chunk of any other upload_id (or before any begin) is counted and ignored, never ending
// the upload; a chunk whose data does not match its digest is refused, and a later good copy
// of it is still taken. A forged or replayed begin is refused and changes nothing.
//
// Only what verifies with the host key is answered with a refusal (link_protocol.hpp): a begin
// or commit whose signature fails is counted (forged) and gets no ack at all, because its
// upload_id and sequence are whatever the sender chose and the host takes a REJECTED answer
// to them as final. A verified begin or commit that is refused (busy, header, a commit of
// another sequence) is answered REJECTED with the reason: the host must hear why. A verified
// begin with a used-up sequence (kReplayed) is answered by nobody: the link server sends nothing. Nothing unverified (forged
// messages, bad or forged chunks) changes the reason text of the upload's acks either;
// last_problem() keeps it for diagnosis.
//
// The receiver writes into its own buffer only, so an interrupted, refused or forged upload
// never touches another buffer; which buffer that is, is the caller's choice (the comms thread
// keeps the active job in one and receives into the other, see rebind()). An accepted job is
// held: a new begin is refused (busy) until the caller release()s the buffer or rebind()s the
// receiver to another one, so a new upload cannot overwrite a job the controller runs. A new
// verified begin does replace an upload that is still receiving (the host started over).
//
// Resumable: chunks may come in any order and any number of times (the first good copy is
// kept); a fresh begin of the same upload (same id, header and digest table) keeps the chunks
// already held; the same begin or commit sent again gets the current state / same verdict.
//
// Non-RT (comms thread), but noexcept, allocation-free and bounded: every check is against the
// fixed capacity given at construction; the digest table is a member (kMaxChunks x 16 B =
// 256 KiB), so allocate the receiver once at start-up. Not thread-safe: one thread calls
// everything.

#include "common/job/job_view.hpp"
#include "common/link/link_protocol.hpp"
#include "common/link/signing.hpp"
#include "firmware/link/link_counters.hpp"

#include <array>
#include <cstdint>
#include <span>

namespace coweld_lcm {
class job_ack_t;
class job_commit_t;
}  // namespace coweld_lcm

namespace coweld::fw {

/// Numeric values of receiving..rejected are job_ack_t's STATE values.
enum class UploadState : std::uint8_t {
  kReceiving = 0,  // chunks missing
  kComplete = 1,   // every chunk held, no verdict yet
  kAccepted = 2,   // committed and valid: job() is the job
  kRejected = 3,   // committed and refused by a genuine (signed) commit: final
  kIdle = 4,       // no upload
};
const char* to_string(UploadState s) noexcept;

/// The receiver's answer, fixed-size (to_lcm() turns it into a job_ack_t).
struct UploadAck {
  std::uint64_t upload_id = 0;
  UploadState state = UploadState::kIdle;
  std::uint32_t received = 0;
  std::uint32_t count = 0;
  std::uint64_t sequence = 0;  // of the begin or commit answered, 0 for none
  std::uint32_t missing_total = 0;
  std::uint16_t missing_count = 0;
  std::array<std::uint32_t, link::kAckMaxMissing> missing{};  // lowest missing indices
  std::array<char, 256> reason{};                              // NUL-terminated

  [[nodiscard]] const char* what() const noexcept { return reason.data(); }
};

/// A job_commit_t's fields (unsigned).
struct CommitView {
  link::CellId cell;  // checked against the controller's by the link server, signed
  std::uint64_t upload_id = 0;
  std::uint64_t total_size = 0;
  std::uint32_t crc32 = 0;
  std::uint64_t sequence = 0;
  Signature signature{};
};
CommitView to_commit_view(const coweld_lcm::job_commit_t& m) noexcept;

/// Fills `out` from `ack`. Allocation-free once `out` has held an ack with as many missing
/// entries and as long a reason (reserve them at start-up).
void to_lcm(const UploadAck& ack, coweld_lcm::job_ack_t& out) noexcept;

enum class ChunkStatus : std::uint8_t {
  kStored,     // new chunk kept
  kCompleted,  // new chunk kept, and it was the last missing one (send an ack now)
  kDuplicate,  // already held, or the upload is already decided: ignored
  kRefused,    // bounds, size, CRC, header or digest wrong: last_problem() says which
  kForeign,    // not a chunk of the begun upload (other upload_id, or no begin): ignored
};
const char* to_string(ChunkStatus s) noexcept;

enum class BeginStatus : std::uint8_t {
  kStarted,   // a new upload (any upload still receiving was dropped)
  kResumed,   // a fresh begin of the upload in progress: the chunks held are kept
  kRepeated,  // the begin of the current upload again (its ack lost): answered, nothing changed
  kRefused,   // header inconsistent or too big for the buffer / kMaxChunks
  kForged,    // signature does not verify with the host key
  kReplayed,  // sequence not above the last accepted
  kBusy,      // an accepted job is held
};
const char* to_string(BeginStatus s) noexcept;

class JobReceiver {
 public:
  struct Options {
    std::size_t max_chunk_size = link::kMaxChunkSize;  // larger chunks are refused
    bool hold_accepted = true;  // false: a new upload may overwrite an accepted job
  };

  /// `buffer`: the job buffer (its size is the largest job taken). `guard` is shared with the
  /// command verifier (one host sequence); both must outlive the receiver.
  JobReceiver(std::span<std::uint8_t> buffer, const PublicKey& host_key, ReplayGuard& guard,
              Options options) noexcept;
  JobReceiver(std::span<std::uint8_t> buffer, const PublicKey& host_key,
              ReplayGuard& guard) noexcept
      : JobReceiver(buffer, host_key, guard, Options{}) {}

  /// Answers a begin: fills `ack` (RECEIVING / COMPLETE with this begin's sequence, or
  /// REJECTED with the reason), except for `forged`, which leaves `ack` alone. Send nothing
  /// for `forged` nor for `replayed` (a genuine begin whose sequence is used up, and not the
  /// upload in progress begun again: link_server.hpp). Only started / resumed change anything.
  BeginStatus on_begin(const link::BeginView& begin, UploadAck& ack) noexcept;

  ChunkStatus on_chunk(const link::ChunkView& chunk) noexcept;

  /// Answers a commit: true and `ack` filled (the host waits for an answer to every commit),
  /// or false for a commit of the complete upload that does not verify (its signature, or
  /// the size / CRC it names, is not the held bytes'): counted as forged, `ack` left alone,
  /// send nothing. A commit while chunks are missing cannot be verified yet and is answered
  /// with what is missing (never a verdict); after the verdict, with the verdict.
  bool on_commit(const CommitView& commit, UploadAck& ack) noexcept;

  /// The current upload's state as an ack (sequence 0).
  void make_ack(UploadAck& ack) const noexcept;

  [[nodiscard]] UploadState state() const noexcept { return state_; }
  [[nodiscard]] std::uint64_t upload_id() const noexcept { return upload_id_; }
  [[nodiscard]] std::uint32_t received() const noexcept { return received_; }
  [[nodiscard]] std::uint32_t chunk_count() const noexcept { return count_; }
  /// Sequence number of the begin of the current upload (0: none); its commit carries it.
  [[nodiscard]] std::uint64_t begin_sequence() const noexcept { return begin_sequence_; }

  /// The accepted job (valid() only in state accepted), read in place in the buffer.
  [[nodiscard]] const JobView& job() const noexcept { return job_; }
  [[nodiscard]] std::span<const std::uint8_t> buffer() const noexcept { return buffer_; }

  /// True while an accepted job is held (new uploads are refused as busy).
  [[nodiscard]] bool holding() const noexcept {
    return state_ == UploadState::kAccepted && options_.hold_accepted;
  }
  /// Forget the upload (an accepted job too): the buffer may be written again.
  void release() noexcept;
  /// Receive into another buffer from now on (state idle). The old buffer is not touched.
  void rebind(std::span<std::uint8_t> buffer) noexcept;

  [[nodiscard]] const LinkCounters& counters() const noexcept { return counters_; }
  /// The last begin, chunk or commit problem ("chunk 3: CRC-32 ..."), "" if none, verified
  /// or not: for diagnosis only, the acks of the upload never carry it.
  [[nodiscard]] const char* last_problem() const noexcept { return problem_.data(); }

 private:
  bool check_begin(const link::BeginView& b) noexcept;
  bool check_chunk(const link::ChunkView& c) noexcept;
  void refuse_begin(const link::BeginView& b, UploadAck& ack) const noexcept;
  bool decide(const CommitView& commit, UploadAck& ack) noexcept;
  void fill_ack(UploadAck& ack, std::uint64_t sequence, const char* reason) const noexcept;
  [[gnu::format(printf, 2, 3)]] void problem(const char* fmt, ...) noexcept;
  [[nodiscard]] bool has(std::uint32_t i) const noexcept {
    return (bitmap_[i >> 6] >> (i & 63)) & 1u;
  }

  std::span<std::uint8_t> buffer_;
  PublicKey key_{};
  ReplayGuard* guard_ = nullptr;
  Options options_{};

  UploadState state_ = UploadState::kIdle;
  std::uint64_t upload_id_ = 0;
  std::uint64_t total_size_ = 0;
  std::uint32_t count_ = 0;
  std::uint32_t chunk_size_ = 0;
  std::uint32_t received_ = 0;
  std::uint64_t begin_sequence_ = 0;
  Digest table_hash_{};  // of the begin's digest table (a resume must bring the same one)
  std::array<std::uint64_t, link::kMaxChunks / 64> bitmap_{};
  std::array<link::ChunkDigest, link::kMaxChunks> digests_{};

  std::uint64_t verdict_sequence_ = 0;  // of the commit that decided accepted/rejected
  std::array<char, 256> verdict_{};     // its reason
  std::array<char, 256> problem_{};     // last_problem(): never sent in the upload's acks
  JobView job_;
  LinkCounters counters_;
};

}  // namespace coweld::fw
