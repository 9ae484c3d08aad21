#include "host/link/signed_messages.hpp"

#include "common/rt/crc32.hpp"
#include "common/link/link_protocol.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string>

namespace coweld::link {

coweld_lcm::job_begin_t make_begin(const CellId& cell, std::span<const std::uint8_t> job, std::uint64_t upload_id,
                                   std::size_t chunk_size, std::uint64_t sequence,
                                   const SecretKey& key) {
  if (cell.empty()) throw std::invalid_argument("begin: no cell id");
  if (job.empty()) throw std::invalid_argument("begin: the job is empty");
  if (chunk_size == 0 || chunk_size > kMaxChunkSize)
    throw std::invalid_argument("begin: chunk size " + std::to_string(chunk_size) + " outside 1.." +
                                std::to_string(kMaxChunkSize));
  const std::size_t count = (job.size() + chunk_size - 1) / chunk_size;
  if (count > kMaxChunks)
    throw std::invalid_argument("begin: " + std::to_string(job.size()) + " bytes in chunks of " +
                                std::to_string(chunk_size) + " make " + std::to_string(count) +
                                " chunks, more than the controller takes (" +
                                std::to_string(kMaxChunks) + ")");
  init_sodium();
  coweld_lcm::job_begin_t m{};
  cell.to_wire(m.cell_id);
  m.upload_id = static_cast<std::int64_t>(upload_id);
  m.total_size = static_cast<std::int64_t>(job.size());
  m.chunk_size = static_cast<std::int32_t>(chunk_size);
  m.count = static_cast<std::int32_t>(count);
  m.sequence = static_cast<std::int64_t>(sequence);
  m.digests_size = static_cast<std::int32_t>(count * kChunkDigestSize);
  m.digests.resize(count * kChunkDigestSize);
  for (std::size_t i = 0; i < count; ++i) {
    const std::size_t at = i * chunk_size;
    const ChunkDigest d = chunk_digest(job.subspan(at, std::min(chunk_size, job.size() - at)));
    std::memcpy(m.digests.data() + i * kChunkDigestSize, d.data(), d.size());
  }
  const Signature s =
      sign(begin_message(cell, upload_id, job.size(), static_cast<std::uint32_t>(chunk_size),
                         static_cast<std::uint32_t>(count), sequence, table_digest(m.digests)),
           key);
  std::memcpy(m.signature, s.data(), s.size());
  return m;
}

coweld_lcm::job_commit_t make_commit(const CellId& cell, std::span<const std::uint8_t> job, std::uint64_t upload_id,
                                     std::uint64_t sequence, const SecretKey& key) {
  init_sodium();
  coweld_lcm::job_commit_t m{};
  cell.to_wire(m.cell_id);
  const std::uint32_t crc = crc32(job);
  m.upload_id = static_cast<std::int64_t>(upload_id);
  m.total_size = static_cast<std::int64_t>(job.size());
  m.crc32 = static_cast<std::int32_t>(crc);
  m.sequence = static_cast<std::int64_t>(sequence);
  const Signature s =
      sign(commit_message(cell, upload_id, job.size(), crc, sequence, job_digest(job)), key);
  std::memcpy(m.signature, s.data(), s.size());
  return m;
}

coweld_lcm::command_t make_command(const CellId& cell, CommandKind kind, std::uint64_t sequence,
                                   std::uint64_t upload_id, const SecretKey* key) {
  coweld_lcm::command_t m{};
  cell.to_wire(m.cell_id);
  m.kind = static_cast<std::int8_t>(kind);
  m.sequence = static_cast<std::int64_t>(sequence);
  m.upload_id = static_cast<std::int64_t>(upload_id);
  m.is_signed = key != nullptr;
  if (key != nullptr) {
    init_sodium();
    const Signature s =
        sign(command_message(cell, static_cast<std::uint8_t>(kind), sequence, upload_id), *key);
    std::memcpy(m.signature, s.data(), s.size());
  }
  return m;
}

}  // namespace coweld::link
