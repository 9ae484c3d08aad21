#include "firmware/link/job_receiver.hpp"

#include "common/rt/crc32.hpp"

#include <coweld_lcm/job_ack_t.hpp>
#include <coweld_lcm/job_commit_t.hpp>

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <cstring>

namespace coweld::fw {

namespace {
using ull = unsigned long long;

void copy_text(std::array<char, 256>& dst, const char* src) noexcept {
  std::snprintf(dst.data(), dst.size(), "%s", src);
}
}  // namespace

const char* to_string(UploadState s) noexcept {
  switch (s) {
    case UploadState::kReceiving: return "receiving";
    case UploadState::kComplete: return "complete";
    case UploadState::kAccepted: return "accepted";
    case UploadState::kRejected: return "rejected";
    case UploadState::kIdle: return "idle";
  }
  return "?";
}

const char* to_string(ChunkStatus s) noexcept {
  switch (s) {
    case ChunkStatus::kStored: return "stored";
    case ChunkStatus::kCompleted: return "completed";
    case ChunkStatus::kDuplicate: return "duplicate";
    case ChunkStatus::kRefused: return "refused";
    case ChunkStatus::kForeign: return "foreign";
  }
  return "?";
}

const char* to_string(BeginStatus s) noexcept {
  switch (s) {
    case BeginStatus::kStarted: return "started";
    case BeginStatus::kResumed: return "resumed";
    case BeginStatus::kRepeated: return "repeated";
    case BeginStatus::kRefused: return "refused";
    case BeginStatus::kForged: return "forged";
    case BeginStatus::kReplayed: return "replayed";
    case BeginStatus::kBusy: return "busy";
  }
  return "?";
}

CommitView to_commit_view(const coweld_lcm::job_commit_t& m) noexcept {
  CommitView c;
  c.cell = link::CellId::from_wire(m.cell_id);
  c.upload_id = static_cast<std::uint64_t>(m.upload_id);
  c.total_size = static_cast<std::uint64_t>(m.total_size);
  c.crc32 = static_cast<std::uint32_t>(m.crc32);
  c.sequence = static_cast<std::uint64_t>(m.sequence);
  std::memcpy(c.signature.data(), m.signature, c.signature.size());
  return c;
}

void to_lcm(const UploadAck& ack, coweld_lcm::job_ack_t& out) noexcept {
  out.upload_id = static_cast<std::int64_t>(ack.upload_id);
  // idle: the controller has nothing of this upload; the host reads RECEIVING with count 0.
  out.state = static_cast<std::int8_t>(ack.state == UploadState::kIdle ? UploadState::kReceiving
                                                                      : ack.state);
  out.received = static_cast<std::int32_t>(ack.received);
  out.count = static_cast<std::int32_t>(ack.count);
  out.sequence = static_cast<std::int64_t>(ack.sequence);
  out.missing_total = static_cast<std::int32_t>(ack.missing_total);
  out.missing_count = static_cast<std::int16_t>(ack.missing_count);
  out.missing.assign(ack.missing.begin(), ack.missing.begin() + ack.missing_count);
  out.reason.assign(ack.reason.data());
}

JobReceiver::JobReceiver(std::span<std::uint8_t> buffer, const PublicKey& host_key,
                         ReplayGuard& guard, Options options) noexcept
    : buffer_(buffer), key_(host_key), guard_(&guard), options_(options) {
  options_.max_chunk_size = std::min(options_.max_chunk_size, link::kMaxChunkSize);
}

void JobReceiver::problem(const char* fmt, ...) noexcept {
  va_list args;
  va_start(args, fmt);
  std::vsnprintf(problem_.data(), problem_.size(), fmt, args);
  va_end(args);
}

// Everything a chunk says about itself must hold before it may be written: a bad chunk changes
// nothing but the counters.
bool JobReceiver::check_chunk(const link::ChunkView& c) noexcept {
  const auto refuse = [this] {
    ++counters_.bad_chunks;
    return false;
  };
  if (c.total_size == 0 || c.total_size > buffer_.size()) {
    problem("chunk %u: upload of %llu bytes does not fit the job buffer (%llu bytes)", c.index,
            static_cast<ull>(c.total_size), static_cast<ull>(buffer_.size()));
    return refuse();
  }
  if (c.chunk_size == 0 || c.chunk_size > options_.max_chunk_size) {
    problem("chunk %u: chunk size %u outside 1..%llu", c.index, c.chunk_size,
            static_cast<ull>(options_.max_chunk_size));
    return refuse();
  }
  const std::uint64_t count = (c.total_size + c.chunk_size - 1) / c.chunk_size;
  if (c.count != count || count > link::kMaxChunks) {
    problem("chunk %u: count %u, but %llu bytes in chunks of %u make %llu (at most %llu)",
            c.index, c.count, static_cast<ull>(c.total_size), c.chunk_size,
            static_cast<ull>(count), static_cast<ull>(link::kMaxChunks));
    return refuse();
  }
  if (c.index >= c.count) {
    problem("chunk %u: index beyond the chunk count %u", c.index, c.count);
    return refuse();
  }
  const std::uint64_t offset = std::uint64_t{c.index} * c.chunk_size;
  if (c.offset != offset) {
    problem("chunk %u: offset %llu, expected %llu", c.index, static_cast<ull>(c.offset),
            static_cast<ull>(offset));
    return refuse();
  }
  const std::uint64_t size = std::min<std::uint64_t>(c.chunk_size, c.total_size - offset);
  if (c.data.size() != size) {
    problem("chunk %u: %s: %llu bytes, expected %llu", c.index,
            c.data.size() < size ? "truncated" : "oversized",
            static_cast<ull>(c.data.size()), static_cast<ull>(size));
    return refuse();
  }
  const std::uint32_t crc = crc32(c.data);
  if (crc != c.crc32) {
    problem("chunk %u: CRC-32 %08x of the data, the chunk says %08x", c.index, crc, c.crc32);
    return refuse();
  }
  return true;
}

// The header a (verified) begin announces must be one the receiver can hold.
bool JobReceiver::check_begin(const link::BeginView& b) noexcept {
  if (b.total_size == 0 || b.total_size > buffer_.size()) {
    problem("begin: upload of %llu bytes does not fit the job buffer (%llu bytes)",
            static_cast<ull>(b.total_size), static_cast<ull>(buffer_.size()));
    return false;
  }
  if (b.chunk_size == 0 || b.chunk_size > options_.max_chunk_size) {
    problem("begin: chunk size %u outside 1..%llu", b.chunk_size,
            static_cast<ull>(options_.max_chunk_size));
    return false;
  }
  const std::uint64_t count = (b.total_size + b.chunk_size - 1) / b.chunk_size;
  if (count > link::kMaxChunks) {
    problem("begin: %llu bytes in chunks of %u make %llu chunks, more than the %llu an upload "
            "may have (use bigger chunks)",
            static_cast<ull>(b.total_size), b.chunk_size, static_cast<ull>(count),
            static_cast<ull>(link::kMaxChunks));
    return false;
  }
  if (b.count != count) {
    problem("begin: count %u, but %llu bytes in chunks of %u make %llu", b.count,
            static_cast<ull>(b.total_size), b.chunk_size, static_cast<ull>(count));
    return false;
  }
  if (b.digests.size() != std::size_t{b.count} * link::kChunkDigestSize) {
    problem("begin: digest table of %llu bytes, %u chunks need %llu",
            static_cast<ull>(b.digests.size()), b.count,
            static_cast<ull>(std::size_t{b.count} * link::kChunkDigestSize));
    return false;
  }
  return true;
}

void JobReceiver::refuse_begin(const link::BeginView& b, UploadAck& ack) const noexcept {
  ack = UploadAck{};
  ack.upload_id = b.upload_id;
  ack.sequence = b.sequence;
  ack.state = UploadState::kRejected;
  copy_text(ack.reason, problem_.data());
}

// Signature first: a begin that does not verify is counted and not answered (its id and
// sequence are the sender's choice; a REJECTED ack to them would end the host's upload). The
// table hash runs over at most kMaxChunks digests (decode_begin bounds it). Then: the header,
// the current begin again (answered), the sequence, busy. Only a begin that passes all of them
// changes the receiver; a refused one leaves the upload in progress (and the guard) exactly as
// they were.
BeginStatus JobReceiver::on_begin(const link::BeginView& b, UploadAck& ack) noexcept {
  const Digest table = link::table_digest(b.digests);
  const link::BeginMessage message = link::begin_message(b.cell, b.upload_id, b.total_size,
                                                         b.chunk_size, b.count, b.sequence, table);
  if (!verify(message, b.signature, key_)) {
    ++counters_.forged;
    problem("signature: the begin (sequence %llu) does not verify with the host key "
            "(not answered)",
            static_cast<ull>(b.sequence));
    return BeginStatus::kForged;
  }
  if (!check_begin(b)) {
    refuse_begin(b, ack);
    return BeginStatus::kRefused;
  }
  if (state_ != UploadState::kIdle && b.upload_id == upload_id_ && b.sequence == begin_sequence_) {
    make_ack(ack);
    ack.sequence = b.sequence;
    return BeginStatus::kRepeated;
  }
  if (!guard_->would_accept(b.sequence)) {
    ++counters_.replayed;
    problem("replay: begin sequence %llu is not above the last accepted %llu",
            static_cast<ull>(b.sequence), static_cast<ull>(guard_->last()));
    refuse_begin(b, ack);
    return BeginStatus::kReplayed;
  }
  if (holding()) {
    problem("busy: the job buffer holds accepted upload %016llx (not released)",
            static_cast<ull>(upload_id_));
    refuse_begin(b, ack);
    return BeginStatus::kBusy;
  }
  (void)guard_->accept(b.sequence);
  const bool resume = (state_ == UploadState::kReceiving || state_ == UploadState::kComplete) &&
                      b.upload_id == upload_id_ && b.total_size == total_size_ &&
                      b.chunk_size == chunk_size_ && b.count == count_ && table == table_hash_;
  begin_sequence_ = b.sequence;
  if (!resume) {
    job_ = JobView{};
    upload_id_ = b.upload_id;
    total_size_ = b.total_size;
    count_ = b.count;
    chunk_size_ = b.chunk_size;
    received_ = 0;
    table_hash_ = table;
    std::fill(bitmap_.begin(), bitmap_.begin() + (count_ + 63) / 64, 0);
    std::memcpy(digests_.data(), b.digests.data(), b.digests.size());
    verdict_sequence_ = 0;
    verdict_[0] = '\0';
    state_ = UploadState::kReceiving;
  }
  fill_ack(ack, b.sequence, "");
  return resume ? BeginStatus::kResumed : BeginStatus::kStarted;
}

ChunkStatus JobReceiver::on_chunk(const link::ChunkView& c) noexcept {
  if (state_ == UploadState::kIdle || c.upload_id != upload_id_) {
    ++counters_.foreign_chunks;  // no begin says it is ours: it cannot touch the upload
    return ChunkStatus::kForeign;
  }
  if (state_ == UploadState::kAccepted || state_ == UploadState::kRejected) {
    ++counters_.duplicate_chunks;  // a late repeat of a decided upload
    return ChunkStatus::kDuplicate;
  }
  if (!check_chunk(c)) return ChunkStatus::kRefused;
  if (c.count != count_ || c.total_size != total_size_ || c.chunk_size != chunk_size_) {
    ++counters_.bad_chunks;
    problem("chunk %u: header (%u chunks of %u, %llu bytes) differs from the upload's "
            "(%u chunks of %u, %llu bytes)",
            c.index, c.count, c.chunk_size, static_cast<ull>(c.total_size), count_, chunk_size_,
            static_cast<ull>(total_size_));
    return ChunkStatus::kRefused;
  }
  if (has(c.index)) {
    ++counters_.duplicate_chunks;
    return ChunkStatus::kDuplicate;
  }
  // The CRC only catches damage; the begin's digest (signed by the host) catches forgery.
  const link::ChunkDigest d = link::chunk_digest(c.data);
  if (d != digests_[c.index]) {
    ++counters_.bad_chunks;
    ++counters_.digest_mismatch;
    problem("chunk %u: data does not match its digest in the begin (forged or damaged)",
            c.index);
    return ChunkStatus::kRefused;
  }
  std::memcpy(buffer_.data() + c.offset, c.data.data(), c.data.size());
  bitmap_[c.index >> 6] |= std::uint64_t{1} << (c.index & 63);
  ++received_;
  if (received_ < count_) return ChunkStatus::kStored;
  state_ = UploadState::kComplete;
  return ChunkStatus::kCompleted;
}

void JobReceiver::fill_ack(UploadAck& ack, std::uint64_t sequence,
                           const char* reason) const noexcept {
  ack.upload_id = upload_id_;
  ack.state = state_;
  ack.received = received_;
  ack.count = count_;
  ack.sequence = sequence;
  ack.missing_total = 0;
  ack.missing_count = 0;
  if (state_ == UploadState::kReceiving) {
    ack.missing_total = count_ - received_;
    for (std::uint32_t i = 0; i < count_ && ack.missing_count < ack.missing.size(); ++i) {
      if (bitmap_[i >> 6] == ~std::uint64_t{0}) {  // skip full words
        i |= 63;
        continue;
      }
      if (!has(i)) ack.missing[ack.missing_count++] = i;
    }
  }
  copy_text(ack.reason, reason);
}

// The reason is the verdict's (empty before it): never what a chunk or forged message made
// last_problem() say, since anybody on the link can send those.
void JobReceiver::make_ack(UploadAck& ack) const noexcept { fill_ack(ack, 0, verdict_.data()); }

// Until every chunk is held a commit cannot be verified (its signature covers the whole file),
// so the answers before that only list what is missing or say that nothing is held, never a
// verdict; after the verdict, the verdict is repeated with its own sequence.
bool JobReceiver::on_commit(const CommitView& commit, UploadAck& ack) noexcept {
  if (state_ == UploadState::kIdle || commit.upload_id != upload_id_) {
    // Nothing of this upload here: say so (count 0) and the host sends every chunk.
    ack = UploadAck{};
    ack.upload_id = commit.upload_id;
    ack.sequence = commit.sequence;
    if (holding()) {
      ack.state = UploadState::kRejected;
      std::snprintf(ack.reason.data(), ack.reason.size(),
                    "busy: the job buffer holds accepted upload %016llx (not released)",
                    static_cast<ull>(upload_id_));
    } else {
      ack.state = UploadState::kIdle;
      std::snprintf(ack.reason.data(), ack.reason.size(),
                    "no upload %016llx here (no begin, or another begin replaced it)",
                    static_cast<ull>(commit.upload_id));
    }
    return true;
  }
  switch (state_) {
    case UploadState::kReceiving: fill_ack(ack, commit.sequence, ""); return true;
    case UploadState::kAccepted:
    case UploadState::kRejected: fill_ack(ack, verdict_sequence_, verdict_.data()); return true;
    case UploadState::kComplete: return decide(commit, ack);
    case UploadState::kIdle: break;
  }
  return true;
}

// Every chunk held matched the signed begin's digest, so the bytes are the host's: a commit
// whose size or CRC is not theirs cannot carry the host's signature over them. Such commits
// and those whose signature fails are counted (forged) and not answered, as a forged begin:
// their id and sequence are the sender's choice, and a REJECTED ack would end the host's
// upload. Size and CRC first only because they are cheaper than the file's digest. A verified
// commit that names another sequence than the begin's (the begin took it from the guard) is
// answered REJECTED but leaves the upload complete; only then is the job itself checked, and
// that verdict is final.
bool JobReceiver::decide(const CommitView& commit, UploadAck& ack) noexcept {
  const auto unverified = [this] {
    ++counters_.forged;
    return false;
  };
  const std::span<const std::uint8_t> bytes = buffer_.first(total_size_);
  if (commit.total_size != total_size_) {
    problem("size: the commit says %llu bytes, the chunks hold %llu (not answered)",
            static_cast<ull>(commit.total_size), static_cast<ull>(total_size_));
    return unverified();
  }
  const std::uint32_t crc = crc32(bytes);
  if (crc != commit.crc32) {
    problem("job CRC-32 %08x of the assembled bytes, the commit says %08x (not answered)", crc,
            commit.crc32);
    return unverified();
  }
  const link::CommitMessage message = link::commit_message(
      commit.cell, commit.upload_id, commit.total_size, commit.crc32, commit.sequence, job_digest(bytes));
  if (!verify(message, commit.signature, key_)) {
    problem("signature: the commit (sequence %llu) does not verify with the host key "
            "(not answered)",
            static_cast<ull>(commit.sequence));
    return unverified();
  }
  if (commit.sequence != begin_sequence_) {
    ++counters_.replayed;
    problem("replay: commit sequence %llu is not the sequence %llu of the upload's begin",
            static_cast<ull>(commit.sequence), static_cast<ull>(begin_sequence_));
    fill_ack(ack, commit.sequence, problem_.data());
    ack.state = UploadState::kRejected;
    return true;
  }
  verdict_sequence_ = commit.sequence;
  const JobResult r = job_.open(bytes);
  if (!r.ok()) {
    state_ = UploadState::kRejected;
    std::snprintf(verdict_.data(), verdict_.size(), "job: %.249s", r.what());
  } else {
    state_ = UploadState::kAccepted;
    verdict_[0] = '\0';
  }
  fill_ack(ack, verdict_sequence_, verdict_.data());
  return true;
}

void JobReceiver::release() noexcept {
  job_ = JobView{};
  state_ = UploadState::kIdle;
  upload_id_ = 0;
  total_size_ = 0;
  count_ = 0;
  chunk_size_ = 0;
  received_ = 0;
  begin_sequence_ = 0;
  table_hash_ = Digest{};
  verdict_sequence_ = 0;
  verdict_[0] = '\0';
  problem_[0] = '\0';
}

void JobReceiver::rebind(std::span<std::uint8_t> buffer) noexcept {
  release();
  buffer_ = buffer;
}

}  // namespace coweld::fw
