#include "common/link/link_protocol.hpp"

#include <coweld_lcm/job_begin_t.hpp>
#include <coweld_lcm/job_chunk_t.hpp>
#include <sodium.h>

#include <cstring>
#include <string>
#include <stdexcept>
#include <type_traits>

namespace coweld::link {

namespace {
template <class T>
std::size_t put_le(std::uint8_t* p, T v) noexcept {
  for (std::size_t i = 0; i < sizeof(T); ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
  return sizeof(T);
}

std::size_t put_tag(std::uint8_t* p, std::string_view tag) noexcept {
  std::memcpy(p, tag.data(), tag.size());
  return tag.size();
}

std::size_t put_cell(std::uint8_t* p, const CellId& cell) noexcept {
  std::memcpy(p, cell.bytes().data(), kCellIdSize);
  return kCellIdSize;
}

CellId get_cell(const std::uint8_t* p) noexcept {
  std::uint8_t wire[kCellIdSize];
  std::memcpy(wire, p, kCellIdSize);
  return CellId::from_wire(wire);
}

template <class T>
std::uint8_t* put_be(std::uint8_t* p, T v) noexcept {
  using U = std::make_unsigned_t<T>;
  const auto u = static_cast<U>(v);
  for (std::size_t i = 0; i < sizeof(T); ++i)
    p[i] = static_cast<std::uint8_t>(u >> (8 * (sizeof(T) - 1 - i)));
  return p + sizeof(T);
}

template <class T>
T get_be(const std::uint8_t* p) noexcept {
  using U = std::make_unsigned_t<T>;
  U v = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) v = static_cast<U>(v << 8 | p[i]);
  return static_cast<T>(v);
}

// job_chunk_t on the wire: fingerprint, cell_id[32], upload_id, index, count, chunk_size, total_size,
// offset, crc32, size, data. Checked against the generated encoder in test_lcm_link.
constexpr std::size_t kChunkHeaderSize = 8 + kCellIdSize + 8 + 4 + 4 + 4 + 8 + 8 + 4 + 4;  // 84
// job_begin_t: fingerprint, cell_id[32], upload_id, total_size, chunk_size, count, sequence, signature[64],
// digests_size, digests. Also checked against the generated encoder in test_lcm_link.
constexpr std::size_t kBeginHeaderSize = 8 + kCellIdSize + 8 + 8 + 4 + 4 + 8 + kSignatureSize + 4;  // 140
}  // namespace

BeginMessage begin_message(const CellId& cell, std::uint64_t upload_id, std::uint64_t total_size,
                           std::uint32_t chunk_size, std::uint32_t count, std::uint64_t sequence,
                           const Digest& table) noexcept {
  BeginMessage m{};
  std::uint8_t* p = m.data();
  p += put_tag(p, kBeginTag);
  p += put_cell(p, cell);
  p += put_le(p, upload_id);
  p += put_le(p, total_size);
  p += put_le(p, chunk_size);
  p += put_le(p, count);
  p += put_le(p, sequence);
  std::memcpy(p, table.data(), table.size());
  return m;
}

ChunkDigest chunk_digest(std::span<const std::uint8_t> data) noexcept {
  ChunkDigest d{};
  crypto_generichash(d.data(), d.size(), data.data(), data.size(), nullptr, 0);
  return d;
}

Digest table_digest(std::span<const std::uint8_t> table) noexcept { return job_digest(table); }

CommitMessage commit_message(const CellId& cell, std::uint64_t upload_id, std::uint64_t total_size,
                             std::uint32_t crc32, std::uint64_t sequence,
                             const Digest& digest) noexcept {
  CommitMessage m{};
  std::uint8_t* p = m.data();
  p += put_tag(p, kCommitTag);
  p += put_cell(p, cell);
  p += put_le(p, upload_id);
  p += put_le(p, total_size);
  p += put_le(p, crc32);
  p += put_le(p, sequence);
  std::memcpy(p, digest.data(), digest.size());
  return m;
}

CommandMessage command_message(const CellId& cell, std::uint8_t kind, std::uint64_t sequence,
                               std::uint64_t upload_id) noexcept {
  CommandMessage m{};
  std::uint8_t* p = m.data();
  p += put_tag(p, kCommandTag);
  p += put_cell(p, cell);
  p += put_le(p, kind);
  p += put_le(p, sequence);
  put_le(p, upload_id);
  return m;
}

const char* to_string(DecodeStatus s) noexcept {
  switch (s) {
    case DecodeStatus::kOk: return "ok";
    case DecodeStatus::kWrongType: return "wrong message type";
    case DecodeStatus::kTruncated: return "truncated";
    case DecodeStatus::kOversized: return "oversized";
  }
  return "?";
}

DecodeStatus decode_chunk(std::span<const std::uint8_t> raw, ChunkView& out) noexcept {
  if (raw.size() < 8) return DecodeStatus::kTruncated;
  const std::uint8_t* p = raw.data();
  if (get_be<std::int64_t>(p) != coweld_lcm::job_chunk_t::getHash())
    return DecodeStatus::kWrongType;
  if (raw.size() < kChunkHeaderSize) return DecodeStatus::kTruncated;
  p += 8;
  out.cell = get_cell(p);
  p += kCellIdSize;
  out.upload_id = get_be<std::uint64_t>(p);
  out.index = get_be<std::uint32_t>(p + 8);
  out.count = get_be<std::uint32_t>(p + 12);
  out.chunk_size = get_be<std::uint32_t>(p + 16);
  out.total_size = get_be<std::uint64_t>(p + 20);
  out.offset = get_be<std::uint64_t>(p + 28);
  out.crc32 = get_be<std::uint32_t>(p + 36);
  const std::int32_t size = get_be<std::int32_t>(p + 40);
  if (size < 0 || static_cast<std::size_t>(size) > kMaxChunkSize) return DecodeStatus::kOversized;
  const std::size_t have = raw.size() - kChunkHeaderSize;
  if (have < static_cast<std::size_t>(size)) return DecodeStatus::kTruncated;
  if (have > static_cast<std::size_t>(size)) return DecodeStatus::kOversized;
  out.data = raw.subspan(kChunkHeaderSize, static_cast<std::size_t>(size));
  return DecodeStatus::kOk;
}

DecodeStatus decode_begin(std::span<const std::uint8_t> raw, BeginView& out) noexcept {
  if (raw.size() < 8) return DecodeStatus::kTruncated;
  const std::uint8_t* p = raw.data();
  if (get_be<std::int64_t>(p) != coweld_lcm::job_begin_t::getHash())
    return DecodeStatus::kWrongType;
  if (raw.size() < kBeginHeaderSize) return DecodeStatus::kTruncated;
  p += 8;
  out.cell = get_cell(p);
  p += kCellIdSize;
  out.upload_id = get_be<std::uint64_t>(p);
  out.total_size = get_be<std::uint64_t>(p + 8);
  out.chunk_size = get_be<std::uint32_t>(p + 16);
  out.count = get_be<std::uint32_t>(p + 20);
  out.sequence = get_be<std::uint64_t>(p + 24);
  std::memcpy(out.signature.data(), p + 32, out.signature.size());
  const std::int32_t size = get_be<std::int32_t>(p + 32 + kSignatureSize);
  if (size < 0 || static_cast<std::size_t>(size) > kMaxChunks * kChunkDigestSize)
    return DecodeStatus::kOversized;
  const std::size_t have = raw.size() - kBeginHeaderSize;
  if (have < static_cast<std::size_t>(size)) return DecodeStatus::kTruncated;
  if (have > static_cast<std::size_t>(size)) return DecodeStatus::kOversized;
  out.digests = raw.subspan(kBeginHeaderSize, static_cast<std::size_t>(size));
  return DecodeStatus::kOk;
}

void encode_chunk(const ChunkView& c, std::vector<std::uint8_t>& out) {
  if (c.data.size() > kMaxChunkSize)
    throw std::length_error("job chunk of " + std::to_string(c.data.size()) +
                            " bytes exceeds the limit of " + std::to_string(kMaxChunkSize));
  out.resize(kChunkHeaderSize + c.data.size());
  std::uint8_t* p = out.data();
  p = put_be(p, coweld_lcm::job_chunk_t::getHash());
  p += put_cell(p, c.cell);
  p = put_be(p, c.upload_id);
  p = put_be(p, c.index);
  p = put_be(p, c.count);
  p = put_be(p, c.chunk_size);
  p = put_be(p, c.total_size);
  p = put_be(p, c.offset);
  p = put_be(p, c.crc32);
  p = put_be(p, static_cast<std::uint32_t>(c.data.size()));
  if (!c.data.empty()) std::memcpy(p, c.data.data(), c.data.size());
}

}  // namespace coweld::link
