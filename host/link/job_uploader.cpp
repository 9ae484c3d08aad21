#include "host/link/job_uploader.hpp"

#include "common/link/answer_signing.hpp"
#include "common/rt/crc32.hpp"
#include "host/link/lcm_decode.hpp"
#include "host/link/signed_messages.hpp"

#include <coweld_lcm/job_ack_t.hpp>
#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <stdexcept>

namespace coweld::link {

namespace {
using Clock = std::chrono::steady_clock;
constexpr std::uint64_t kAckLossSalt = 0xA5A5'5A5A'C3C3'3C3Cull;
}  // namespace

const char* to_string(UploadOutcome o) noexcept {
  switch (o) {
    case UploadOutcome::kAccepted: return "accepted";
    case UploadOutcome::kRejected: return "rejected";
    case UploadOutcome::kNoAnswer: return "no answer";
  }
  return "?";
}

JobUploader::JobUploader(lcm::LCM& lcm, const CellId& cell, const SecretKey& key,
                         const PublicKey& controller_key, UploadOptions options)
    : lcm_(&lcm), cell_(cell), key_(key), controller_key_(controller_key), options_(std::move(options)) {
  if (options_.chunk_size == 0 || options_.chunk_size > kMaxChunkSize)
    throw std::invalid_argument("upload: chunk size " + std::to_string(options_.chunk_size) +
                                " outside 1.." + std::to_string(kMaxChunkSize));
  if (cell_.empty()) throw std::invalid_argument("upload: no cell id");
  if (options_.max_rounds < 1) throw std::invalid_argument("upload: max_rounds must be >= 1");
  if (!lcm_->good()) throw std::runtime_error("upload: the LCM instance is not usable");
  sub_ = lcm_->subscribe(kAckChannel, &JobUploader::handle_ack, this);
  if (sub_ == nullptr) throw std::runtime_error("upload: cannot subscribe to the ack channel");
}

JobUploader::~JobUploader() {
  if (sub_ != nullptr) lcm_->unsubscribe(sub_);
}

void JobUploader::handle_ack(const lcm::ReceiveBuffer* rbuf, const std::string&) {
  if (waiting_for_ == 0) return;
  // Another cell's controller answers its own host on the same group, signed with its own key:
  // not forged, only not ours (its cell id is signed: re-labelled, it would not verify).
  const std::span<const std::uint8_t> raw(static_cast<const std::uint8_t*>(rbuf->data), rbuf->data_size);
  CellId from;
  if (cell_of_message(raw, from) && !(from == cell_)) {
    ++answers_foreign_;
    return;
  }
  // The controller's signature first: nothing that does not verify is even decoded.
  if (!verify_answer(raw, controller_key_)) {
    ++answers_forged_;
    return;
  }
  coweld_lcm::job_ack_t ack;
  if (!decode_message(rbuf->data, rbuf->data_size, ack)) return;
  if (static_cast<std::uint64_t>(ack.upload_id) != waiting_for_) return;  // another upload's
  if (ack_loss_.drop()) return;
  const auto names = [&ack](const Digest& d) {
    return std::equal(d.begin(), d.end(), std::begin(ack.request_digest));
  };
  // The COMPLETE notice (sequence 0) only informs, and only about this begin's upload.
  if (ack.sequence == 0) {
    if (!names(begin_request_)) {
      ++answers_stale_;
      return;
    }
    ++acks_received_;
    ack_received_ = static_cast<std::size_t>(std::max(ack.received, 0));
    return;
  }
  // An answer ends the wait only when it answers the request awaited: a genuine ack of another
  // begin or commit (replayed, or late) says nothing about this one.
  if (static_cast<std::uint64_t>(ack.sequence) != waiting_sequence_ || !names(awaited_request_)) {
    ++answers_stale_;
    return;
  }
  ++acks_received_;
  ack_received_ = static_cast<std::size_t>(std::max(ack.received, 0));
  answered_ = true;
  ack_state_ = ack.state;
  ack_count_ = static_cast<std::size_t>(std::max(ack.count, 0));
  ack_missing_.clear();
  for (std::int32_t i : ack.missing)
    if (i >= 0) ack_missing_.push_back(static_cast<std::uint32_t>(i));
  ack_missing_total_ = static_cast<std::size_t>(std::max(ack.missing_total, 0));
  ack_reason_ = ack.reason;
}

/// One upload in progress: the job in chunks, what sending them needs, the signed commit, and
/// the result so far.
struct JobUploader::Upload {
  std::span<const std::uint8_t> job;
  std::size_t chunk_size;
  std::size_t count;
  std::vector<std::uint32_t> crcs;  // per chunk
  LossInjector chunk_loss;
  std::vector<std::uint8_t> wire;  // a chunk's encoding, reused
  const std::vector<std::uint8_t>& commit_wire;  // the signed commit, encoded
  UploadResult& r;
};

namespace {

/// The CRC-32 of each of the `count` chunks of `job`.
std::vector<std::uint32_t> chunk_crcs(std::span<const std::uint8_t> job, std::size_t chunk_size,
                                      std::size_t count) {
  std::vector<std::uint32_t> crcs(count);
  for (std::size_t i = 0; i < count; ++i)
    crcs[i] = crc32(job.subspan(i * chunk_size, std::min(chunk_size, job.size() - i * chunk_size)));
  return crcs;
}

}  // namespace

void JobUploader::publish(const char* channel, const void* data, std::size_t n) {
  if (lcm_->publish(channel, data, static_cast<unsigned>(n)) != 0)
    throw std::runtime_error(std::string("upload: LCM publish on ") + channel + " failed");
}

void JobUploader::wait_answer() {
  answered_ = false;
  const auto deadline = Clock::now() + options_.ack_timeout;
  while (!answered_) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) break;
    if (lcm_->handleTimeout(static_cast<int>(left)) < 0)
      throw std::runtime_error("upload: LCM receive failed");
  }
}

// The begin, until the controller answers it (a begin is idempotent: the same begin again
// gets the upload's current state). False: refused (outcome rejected) or never answered.
bool JobUploader::begin_upload(Upload& u, const std::vector<std::uint8_t>& begin_wire) {
  UploadResult& r = u.r;
  const std::size_t count = u.count;
  awaited_request_ = begin_request_;
  for (int k = 0; k < options_.max_rounds; ++k) {
    publish(kBeginChannel, begin_wire.data(), begin_wire.size());
    ++r.begins_sent;
    wait_answer();
    if (!answered_) continue;
    // An answer to this begin describes this upload. "No upload" (count 0) with our id and
    // sequence is the controller's answer to a commit it cannot place, e.g. one forged while
    // this begin was lost on the way: not an answer to the begin, so send it again.
    if (ack_state_ != coweld_lcm::job_ack_t::REJECTED && ack_count_ != count) continue;
    r.reason = ack_reason_;
    if (ack_state_ == coweld_lcm::job_ack_t::REJECTED) {
      r.outcome = UploadOutcome::kRejected;
      return false;
    }
    return true;
  }
  // The controller does not answer a begin whose signature it cannot verify (a refusal of
  // an unverified begin would let anybody end an upload), so say that this may be why.
  r.reason = "no answer to the begin within " + std::to_string(options_.ack_timeout.count()) +
             " ms (" + std::to_string(r.begins_sent) +
             " sent): no controller there, or it does not verify the begin's signature "
             "(does its host public key match this secret key?), or the begin's sequence number " +
             std::to_string(r.sequence) +
             " is used up there (a replay, not answered: is this key's .seq file older than the "
             "controller's state? coweld status shows the replays it counted)";
  return false;
}

void JobUploader::send_chunk(Upload& u, std::uint32_t i) {
  ChunkView c;
  c.cell = cell_;
  c.upload_id = u.r.upload_id;
  c.index = i;
  c.count = static_cast<std::uint32_t>(u.count);
  c.chunk_size = static_cast<std::uint32_t>(u.chunk_size);
  c.total_size = u.job.size();
  c.offset = std::uint64_t{i} * u.chunk_size;
  c.data = u.job.subspan(c.offset, std::min<std::size_t>(u.chunk_size, u.job.size() - c.offset));
  c.crc32 = u.crcs[i];
  ++u.r.chunks_sent;
  if (u.chunk_loss.drop()) return;
  encode_chunk(c, u.wire);
  publish(kChunkChannel, u.wire.data(), u.wire.size());
}

bool JobUploader::send_rounds(Upload& u) {
  UploadResult& r = u.r;
  const std::size_t chunk_size = u.chunk_size;
  const std::size_t count = u.count;
  bool decided = false;  // the begin was answered

  // Chunks below `next_new` have been sent at least once; `resend` are those of them the
  // controller reported missing. resume: the begin's answer lists what it still lacks.
  std::uint32_t next_new = 0;
  std::vector<std::uint32_t> resend;
  if (options_.resume && ack_count_ == count && ack_received_ > 0) {
    next_new = static_cast<std::uint32_t>(count);
    for (std::uint32_t i : ack_missing_)
      if (i < count) resend.push_back(i);
  }
  const std::size_t window_chunks =
      options_.window == 0 ? count
                           : std::max<std::size_t>(1, (options_.window + chunk_size - 1) / chunk_size);

  awaited_request_ = request_digest(u.commit_wire);
  int idle_rounds = 0;
  std::size_t last_received = 0;
  std::uint32_t high_water = next_new;  // chunks sent once so far
  while (!decided && idle_rounds < options_.max_rounds) {
    ++r.rounds;
    for (std::uint32_t i : resend) send_chunk(u, i);
    for (std::size_t k = 0; k < window_chunks && next_new < count; ++k) send_chunk(u, next_new++);
    resend.clear();
    publish(kCommitChannel, u.commit_wire.data(), u.commit_wire.size());
    ++r.commits_sent;
    wait_answer();

    if (options_.progress) {
      UploadProgress p;
      p.round = r.rounds;
      p.chunks_sent = r.chunks_sent;
      p.chunks_acked = ack_received_;
      p.chunk_count = count;
      options_.progress(p);
    }
    // Progress: chunks went out for the first time, or the controller holds more than before.
    const bool progress = next_new > high_water || (answered_ && ack_received_ > last_received);
    high_water = std::max(high_water, next_new);
    if (answered_) last_received = std::max(last_received, ack_received_);
    idle_rounds = progress ? 0 : idle_rounds + 1;
    if (!answered_) {
      // Commit or ack lost (or nobody there): the next round commits again and the answer
      // says what is missing.
      r.reason = "no answer to the commit within " +
                 std::to_string(options_.ack_timeout.count()) + " ms";
      continue;
    }
    decided = take_answer(u, next_new, resend);
  }
  return decided;
}

bool JobUploader::take_answer(Upload& u, std::uint32_t next_new,
                              std::vector<std::uint32_t>& resend) {
  UploadResult& r = u.r;
  bool decided = false;
  r.reason = ack_reason_;
  switch (ack_state_) {
    case coweld_lcm::job_ack_t::ACCEPTED:
      r.outcome = UploadOutcome::kAccepted;
      decided = true;
      break;
    case coweld_lcm::job_ack_t::REJECTED:
      r.outcome = UploadOutcome::kRejected;
      decided = true;
      break;
    case coweld_lcm::job_ack_t::RECEIVING:
      if (ack_count_ == 0) {
        // The controller holds nothing of it (restarted, released, or another begin replaced
        // it). Beginning again would need a new sequence number: this upload's is used up
        // (the begin took it), so stop and let the caller run again with a fresh one.
        r.outcome = UploadOutcome::kNoAnswer;
        r.reason = "controller no longer holds upload " + std::to_string(r.upload_id) +
                   " (restarted, released or replaced): run again with --resume " +
                   std::to_string(r.upload_id);
        decided = true;
      } else {
        // The lowest missing ones (at most kAckMaxMissing); more are listed once these are in.
        for (std::uint32_t i : ack_missing_)
          if (i < next_new) resend.push_back(i);
      }
      break;
    default: break;  // COMPLETE: commit again
  }
  return decided;
}

UploadResult JobUploader::upload(std::span<const std::uint8_t> job, std::uint64_t sequence) {
  const auto t0 = Clock::now();
  if (job.empty()) throw std::invalid_argument("upload: the job is empty");
  const std::size_t chunk_size = options_.chunk_size;
  const std::size_t count = (job.size() + chunk_size - 1) / chunk_size;
  if (count > kMaxChunks)
    throw std::invalid_argument("upload: " + std::to_string(job.size()) + " bytes in chunks of " +
                                std::to_string(chunk_size) + " make " + std::to_string(count) +
                                " chunks, more than the controller takes (" +
                                std::to_string(kMaxChunks) + ")");

  UploadResult r;
  r.upload_id = options_.upload_id;
  while (r.upload_id == 0) r.upload_id = random_u64();
  r.sequence = sequence;
  r.bytes = job.size();
  r.chunk_size = chunk_size;
  r.chunk_count = count;
  const coweld_lcm::job_begin_t begin = make_begin(cell_, job, r.upload_id, chunk_size, sequence, key_);
  const coweld_lcm::job_commit_t commit = make_commit(cell_, job, r.upload_id, sequence, key_);
  r.crc32 = static_cast<std::uint32_t>(commit.crc32);

  std::vector<std::uint8_t> commit_wire(static_cast<std::size_t>(commit.getEncodedSize()));
  if (commit.encode(commit_wire.data(), 0, static_cast<int>(commit_wire.size())) !=
      static_cast<int>(commit_wire.size()))
    throw std::runtime_error("upload: cannot encode the commit");
  Upload u{job, chunk_size, count, chunk_crcs(job, chunk_size, count),
           LossInjector(options_.chunk_loss, options_.loss_seed), {}, commit_wire, r};
  ack_loss_ = LossInjector(options_.ack_loss, options_.loss_seed ^ kAckLossSalt);
  waiting_for_ = r.upload_id;
  waiting_sequence_ = sequence;
  acks_received_ = 0;
  ack_received_ = 0;
  answers_forged_ = 0;
  answers_stale_ = 0;
  answers_foreign_ = 0;

  std::vector<std::uint8_t> begin_wire(static_cast<std::size_t>(begin.getEncodedSize()));
  if (begin.encode(begin_wire.data(), 0, static_cast<int>(begin_wire.size())) !=
      static_cast<int>(begin_wire.size()))
    throw std::runtime_error("upload: cannot encode the begin");
  begin_request_ = request_digest(begin_wire);
  // A refused or unanswered begin decides the upload; otherwise the rounds do, or run out.
  const bool decided = !begin_upload(u, begin_wire) || send_rounds(u);
  if (!decided && r.reason.empty()) r.reason = "no verdict";

  waiting_for_ = 0;
  r.resends = r.chunks_sent > count ? r.chunks_sent - count : 0;
  r.acks_received = acks_received_;
  r.answers_forged = answers_forged_;
  r.answers_stale = answers_stale_;
  r.answers_foreign = answers_foreign_;
  r.chunks_dropped = u.chunk_loss.dropped();
  r.acks_dropped = ack_loss_.dropped();
  r.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
  return r;
}

}  // namespace coweld::link
