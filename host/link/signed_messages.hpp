#pragma once
// Host: signed job_commit_t and command_t messages (common/link_protocol.hpp says what the
// signatures cover). Pure functions; the uploader and the command sender publish them, tests
// build forged, unsigned and replayed ones from them.

#include "common/signing.hpp"
#include "firmware/controller_api.hpp"

#include <coweld_lcm/command_t.hpp>
#include <coweld_lcm/job_commit_t.hpp>

#include <cstdint>
#include <span>

namespace coweld::link {

/// The commit of `job` (size, CRC-32, BLAKE2b digest) signed with `key`.
coweld_lcm::job_commit_t make_commit(std::span<const std::uint8_t> job, std::uint64_t upload_id,
                                     std::uint64_t sequence, const SecretKey& key);

/// A command; `key` nullptr makes it unsigned (only stop and estop are obeyed then).
coweld_lcm::command_t make_command(fw::CommandKind kind, std::uint64_t sequence,
                                   std::uint64_t upload_id, const SecretKey* key);

}  // namespace coweld::link
