#include "host/link/signed_messages.hpp"

#include "common/crc32.hpp"
#include "common/link_protocol.hpp"

#include <cstring>

namespace coweld::link {

coweld_lcm::job_commit_t make_commit(std::span<const std::uint8_t> job, std::uint64_t upload_id,
                                     std::uint64_t sequence, const SecretKey& key) {
  init_sodium();
  coweld_lcm::job_commit_t m{};
  const std::uint32_t crc = crc32(job);
  m.upload_id = static_cast<std::int64_t>(upload_id);
  m.total_size = static_cast<std::int64_t>(job.size());
  m.crc32 = static_cast<std::int32_t>(crc);
  m.sequence = static_cast<std::int64_t>(sequence);
  const Signature s =
      sign(commit_message(upload_id, job.size(), crc, sequence, job_digest(job)), key);
  std::memcpy(m.signature, s.data(), s.size());
  return m;
}

coweld_lcm::command_t make_command(fw::CommandKind kind, std::uint64_t sequence,
                                   std::uint64_t upload_id, const SecretKey* key) {
  coweld_lcm::command_t m{};
  m.kind = static_cast<std::int8_t>(kind);
  m.sequence = static_cast<std::int64_t>(sequence);
  m.upload_id = static_cast<std::int64_t>(upload_id);
  m.is_signed = key != nullptr;
  if (key != nullptr) {
    init_sodium();
    const Signature s =
        sign(command_message(static_cast<std::uint8_t>(kind), sequence, upload_id), *key);
    std::memcpy(m.signature, s.data(), s.size());
  }
  return m;
}

}  // namespace coweld::link
