#pragma once
// The controller's end of a job upload (common/link_protocol.hpp): assembles job_chunk_t
// pieces into one caller-provided buffer, tells the host which chunks are still missing, and
// on the commit checks the whole job (size, CRC-32, the host's Ed25519 signature, the replay
// guard, then JobView::open) before it calls the job accepted.
//
// The receiver writes into its own buffer only, so an interrupted, refused or forged upload
// never touches another buffer; which buffer that is, is the caller's choice (the comms thread
// keeps the active job in one and receives into the other, see rebind()). An accepted job is
// held: the next upload is refused (busy) until the caller release()s the buffer or rebind()s
// the receiver to another one, so a new upload cannot overwrite a job the controller runs.
//
// Resumable: chunks may come in any order and any number of times (the first good copy is
// kept); a chunk of a new upload_id drops the upload in progress and starts the new one; a
// commit sent again after its verdict gets the same verdict.
//
// Non-RT (comms thread), but noexcept, allocation-free and bounded: every check is against the
// fixed capacity given at construction. Not thread-safe: one thread calls everything.

#include "common/job_format.hpp"
#include "common/link_protocol.hpp"
#include "common/signing.hpp"
#include "firmware/link_counters.hpp"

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
  receiving = 0,  // chunks missing
  complete = 1,   // every chunk held, no verdict yet
  accepted = 2,   // committed and valid: job() is the job
  rejected = 3,   // committed and refused by a genuine (signed) commit: final
  idle = 4,       // no upload
};
const char* to_string(UploadState s) noexcept;

/// The receiver's answer, fixed-size (to_lcm() turns it into a job_ack_t).
struct UploadAck {
  std::uint64_t upload_id = 0;
  UploadState state = UploadState::idle;
  std::uint32_t received = 0;
  std::uint32_t count = 0;
  std::uint64_t sequence = 0;  // of the commit answered, 0 for none
  std::uint32_t missing_total = 0;
  std::uint16_t missing_count = 0;
  std::array<std::uint32_t, link::kAckMaxMissing> missing{};  // lowest missing indices
  std::array<char, 256> reason{};                              // NUL-terminated

  [[nodiscard]] const char* what() const noexcept { return reason.data(); }
};

/// A job_commit_t's fields (unsigned).
struct CommitView {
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
  stored,     // new chunk kept
  completed,  // new chunk kept, and it was the last missing one (send an ack now)
  duplicate,  // already held, or the upload is already decided: ignored
  refused,    // bounds, size, CRC or header wrong: last_problem() says which
  busy,       // a new upload while an accepted job is held: refused
};
const char* to_string(ChunkStatus s) noexcept;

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

  ChunkStatus on_chunk(const link::ChunkView& chunk) noexcept;

  /// Answers a commit (always fills `ack`: the host waits for an answer to every commit).
  void on_commit(const CommitView& commit, UploadAck& ack) noexcept;

  /// The current upload's state as an ack (sequence 0).
  void make_ack(UploadAck& ack) const noexcept;

  [[nodiscard]] UploadState state() const noexcept { return state_; }
  [[nodiscard]] std::uint64_t upload_id() const noexcept { return upload_id_; }
  [[nodiscard]] std::uint32_t received() const noexcept { return received_; }
  [[nodiscard]] std::uint32_t chunk_count() const noexcept { return count_; }

  /// The accepted job (valid() only in state accepted), read in place in the buffer.
  [[nodiscard]] const JobView& job() const noexcept { return job_; }
  [[nodiscard]] std::span<const std::uint8_t> buffer() const noexcept { return buffer_; }

  /// True while an accepted job is held (new uploads are refused as busy).
  [[nodiscard]] bool holding() const noexcept {
    return state_ == UploadState::accepted && options_.hold_accepted;
  }
  /// Forget the upload (an accepted job too): the buffer may be written again.
  void release() noexcept;
  /// Receive into another buffer from now on (state idle). The old buffer is not touched.
  void rebind(std::span<std::uint8_t> buffer) noexcept;

  [[nodiscard]] const LinkCounters& counters() const noexcept { return counters_; }
  /// The last chunk or commit problem ("chunk 3: CRC-32 ..."), "" if none.
  [[nodiscard]] const char* last_problem() const noexcept { return problem_.data(); }

 private:
  bool check_chunk(const link::ChunkView& c) noexcept;
  void start(const link::ChunkView& c) noexcept;
  void decide(const CommitView& commit, UploadAck& ack) noexcept;
  void fill_ack(UploadAck& ack, std::uint64_t sequence, const char* reason) const noexcept;
  [[gnu::format(printf, 2, 3)]] void problem(const char* fmt, ...) noexcept;
  [[nodiscard]] bool has(std::uint32_t i) const noexcept {
    return (bitmap_[i >> 6] >> (i & 63)) & 1u;
  }

  std::span<std::uint8_t> buffer_;
  PublicKey key_{};
  ReplayGuard* guard_ = nullptr;
  Options options_{};

  UploadState state_ = UploadState::idle;
  std::uint64_t upload_id_ = 0;
  std::uint64_t total_size_ = 0;
  std::uint32_t count_ = 0;
  std::uint32_t chunk_size_ = 0;
  std::uint32_t received_ = 0;
  std::array<std::uint64_t, link::kMaxChunks / 64> bitmap_{};

  std::uint64_t verdict_sequence_ = 0;  // of the commit that decided accepted/rejected
  std::array<char, 256> verdict_{};     // its reason
  std::array<char, 256> problem_{};
  JobView job_;
  LinkCounters counters_;
};

}  // namespace coweld::fw
