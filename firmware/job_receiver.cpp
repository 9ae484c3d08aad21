#include "firmware/job_receiver.hpp"

#include "common/crc32.hpp"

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
    case UploadState::receiving: return "receiving";
    case UploadState::complete: return "complete";
    case UploadState::accepted: return "accepted";
    case UploadState::rejected: return "rejected";
    case UploadState::idle: return "idle";
  }
  return "?";
}

const char* to_string(ChunkStatus s) noexcept {
  switch (s) {
    case ChunkStatus::stored: return "stored";
    case ChunkStatus::completed: return "completed";
    case ChunkStatus::duplicate: return "duplicate";
    case ChunkStatus::refused: return "refused";
    case ChunkStatus::busy: return "busy";
  }
  return "?";
}

CommitView to_commit_view(const coweld_lcm::job_commit_t& m) noexcept {
  CommitView c;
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
  out.state = static_cast<std::int8_t>(ack.state == UploadState::idle ? UploadState::receiving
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

// Everything a chunk says about itself and its upload must hold before it may start an upload
// or be written: a bad chunk changes nothing but the counters.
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

void JobReceiver::start(const link::ChunkView& c) noexcept {
  job_ = JobView{};
  upload_id_ = c.upload_id;
  total_size_ = c.total_size;
  count_ = c.count;
  chunk_size_ = c.chunk_size;
  received_ = 0;
  std::fill(bitmap_.begin(), bitmap_.begin() + (count_ + 63) / 64, 0);
  verdict_sequence_ = 0;
  verdict_[0] = '\0';
  problem_[0] = '\0';
  state_ = UploadState::receiving;
}

ChunkStatus JobReceiver::on_chunk(const link::ChunkView& c) noexcept {
  const bool same = state_ != UploadState::idle && c.upload_id == upload_id_;
  if (same && (state_ == UploadState::accepted || state_ == UploadState::rejected)) {
    ++counters_.duplicate_chunks;  // a late repeat of a decided upload
    return ChunkStatus::duplicate;
  }
  if (!check_chunk(c)) return ChunkStatus::refused;
  if (same) {
    if (c.count != count_ || c.total_size != total_size_ || c.chunk_size != chunk_size_) {
      ++counters_.bad_chunks;
      problem("chunk %u: header (%u chunks of %u, %llu bytes) differs from the upload's "
              "(%u chunks of %u, %llu bytes)",
              c.index, c.count, c.chunk_size, static_cast<ull>(c.total_size), count_,
              chunk_size_, static_cast<ull>(total_size_));
      return ChunkStatus::refused;
    }
    if (has(c.index)) {
      ++counters_.duplicate_chunks;
      return ChunkStatus::duplicate;
    }
  } else {
    if (holding()) {
      problem("busy: the job buffer holds accepted upload %016llx (not released)",
              static_cast<ull>(upload_id_));
      return ChunkStatus::busy;
    }
    start(c);
  }
  std::memcpy(buffer_.data() + c.offset, c.data.data(), c.data.size());
  bitmap_[c.index >> 6] |= std::uint64_t{1} << (c.index & 63);
  ++received_;
  if (received_ < count_) return ChunkStatus::stored;
  state_ = UploadState::complete;
  return ChunkStatus::completed;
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
  if (state_ == UploadState::receiving) {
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

void JobReceiver::make_ack(UploadAck& ack) const noexcept {
  fill_ack(ack, 0, state_ == UploadState::receiving ? problem_.data() : verdict_.data());
}

void JobReceiver::on_commit(const CommitView& commit, UploadAck& ack) noexcept {
  if (state_ == UploadState::idle || commit.upload_id != upload_id_) {
    // Nothing of this upload here: say so (count 0) and the host sends every chunk.
    ack = UploadAck{};
    ack.upload_id = commit.upload_id;
    ack.sequence = commit.sequence;
    if (holding()) {
      ack.state = UploadState::rejected;
      std::snprintf(ack.reason.data(), ack.reason.size(),
                    "busy: the job buffer holds accepted upload %016llx (not released)",
                    static_cast<ull>(upload_id_));
    } else {
      ack.state = UploadState::idle;
      std::snprintf(ack.reason.data(), ack.reason.size(), "no chunk of upload %016llx held",
                    static_cast<ull>(commit.upload_id));
    }
    return;
  }
  switch (state_) {
    case UploadState::receiving: fill_ack(ack, commit.sequence, problem_.data()); return;
    case UploadState::accepted:
    case UploadState::rejected: fill_ack(ack, verdict_sequence_, verdict_.data()); return;
    case UploadState::complete: decide(commit, ack); return;
    case UploadState::idle: break;
  }
}

// Size and CRC first (cheap, and they name a damaged upload), then the signature, then the
// sequence, then the job itself. Only a commit that is the host's (signature) and fresh
// (sequence) decides the upload for good: a forged or replayed commit is answered REJECTED but
// leaves the upload complete, so that it cannot be used to spoil a genuine upload.
void JobReceiver::decide(const CommitView& commit, UploadAck& ack) noexcept {
  const auto refuse = [&](const char* why) {
    fill_ack(ack, commit.sequence, why);
    ack.state = UploadState::rejected;
  };
  const std::span<const std::uint8_t> bytes = buffer_.first(total_size_);
  if (commit.total_size != total_size_) {
    problem("size: the commit says %llu bytes, the chunks hold %llu",
            static_cast<ull>(commit.total_size), static_cast<ull>(total_size_));
    return refuse(problem_.data());
  }
  const std::uint32_t crc = crc32(bytes);
  if (crc != commit.crc32) {
    problem("job CRC-32 %08x of the assembled bytes, the commit says %08x", crc, commit.crc32);
    return refuse(problem_.data());
  }
  const link::CommitMessage message = link::commit_message(
      commit.upload_id, commit.total_size, commit.crc32, commit.sequence, job_digest(bytes));
  if (!verify(message, commit.signature, key_)) {
    ++counters_.forged;
    problem("signature: the commit (sequence %llu) does not verify with the host key",
            static_cast<ull>(commit.sequence));
    return refuse(problem_.data());
  }
  const std::uint64_t last = guard_->last();
  if (!guard_->accept(commit.sequence)) {
    ++counters_.replayed;
    problem("replay: sequence %llu is not above the last accepted %llu",
            static_cast<ull>(commit.sequence), static_cast<ull>(last));
    return refuse(problem_.data());
  }
  verdict_sequence_ = commit.sequence;
  const JobResult r = job_.open(bytes);
  if (!r.ok()) {
    state_ = UploadState::rejected;
    std::snprintf(verdict_.data(), verdict_.size(), "job: %.249s", r.what());
  } else {
    state_ = UploadState::accepted;
    verdict_[0] = '\0';
  }
  fill_ack(ack, verdict_sequence_, verdict_.data());
}

void JobReceiver::release() noexcept {
  job_ = JobView{};
  state_ = UploadState::idle;
  upload_id_ = 0;
  total_size_ = 0;
  count_ = 0;
  chunk_size_ = 0;
  received_ = 0;
  verdict_sequence_ = 0;
  verdict_[0] = '\0';
  problem_[0] = '\0';
}

void JobReceiver::rebind(std::span<std::uint8_t> buffer) noexcept {
  release();
  buffer_ = buffer;
}

}  // namespace coweld::fw
