#pragma once
// Host: signed job_begin_t, job_commit_t and command_t messages (common/link/link_protocol.hpp says
// what the signatures cover). Pure functions; the uploader and the command sender publish
// them, tests build forged, unsigned and replayed ones from them.

#include "common/link/cell_id.hpp"
#include "common/link/signing.hpp"
#include "common/link/controller_api.hpp"

#include <coweld_lcm/command_t.hpp>
#include <coweld_lcm/job_begin_t.hpp>
#include <coweld_lcm/job_commit_t.hpp>

#include <cstdint>
#include <span>

namespace coweld::link {

/// The begin of `job` cut into chunks of `chunk_size` (header, a 16-byte BLAKE2b digest per
/// chunk) signed with `key`. Throws std::invalid_argument on an empty job, a chunk size outside
/// 1..kMaxChunkSize, or more than kMaxChunks chunks.
/// Every message is for one cell (`cell`, carried and signed; a valid non-empty id).
coweld_lcm::job_begin_t make_begin(const CellId& cell, std::span<const std::uint8_t> job, std::uint64_t upload_id,
                                   std::size_t chunk_size, std::uint64_t sequence,
                                   const SecretKey& key);

/// The commit of `job` (size, CRC-32, BLAKE2b digest) signed with `key`.
coweld_lcm::job_commit_t make_commit(const CellId& cell, std::span<const std::uint8_t> job, std::uint64_t upload_id,
                                     std::uint64_t sequence, const SecretKey& key);

/// A command; `key` nullptr makes it unsigned (only stop and estop are obeyed then).
coweld_lcm::command_t make_command(const CellId& cell, CommandKind kind, std::uint64_t sequence,
                                   std::uint64_t upload_id, const SecretKey* key);

}  // namespace coweld::link
