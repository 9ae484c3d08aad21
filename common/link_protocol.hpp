#pragma once
// The job/command link between the host and the controller over LCM (message types in
// common/lcm/*.lcm, package coweld_lcm): channel names, limits, the exact bytes that the
// signatures cover, and a zero-copy reader of job_chunk_t.
//
// Upload (host/link/job_uploader.hpp -> firmware/job_receiver.hpp):
//   host: job_chunk_t x count on kChunkChannel, then job_commit_t on kCommitChannel
//   controller: job_ack_t on kAckChannel for every commit: RECEIVING + the missing chunks
//     (host resends those, commits again), or the verdict ACCEPTED / REJECTED + reason
// Commands: command_t on kCommandChannel (signed; stop and estop obeyed unsigned too).
//
// Signed messages start with a type tag so that a signature for one kind of message can never
// be passed off as another. Integers are little-endian.

#include "common/signing.hpp"

#include <array>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace coweld::link {

inline constexpr const char* kChunkChannel = "COWELD_JOB_CHUNK";
inline constexpr const char* kCommitChannel = "COWELD_JOB_COMMIT";
inline constexpr const char* kAckChannel = "COWELD_JOB_ACK";
inline constexpr const char* kCommandChannel = "COWELD_COMMAND";
inline constexpr const char* kStatusChannel = "COWELD_STATUS";
inline constexpr const char* kTelemetryChannel = "COWELD_TELEMETRY";

/// Largest chunk either end sends or takes (bytes).
inline constexpr std::size_t kMaxChunkSize = 256 * 1024;
/// Chunks per upload the receiver's bitmap holds (with 256 KiB chunks: 16 GiB).
inline constexpr std::size_t kMaxChunks = 65536;
/// Missing chunk indices one ack lists (job_ack_t.MAX_MISSING).
inline constexpr std::size_t kAckMaxMissing = 256;

inline constexpr std::string_view kCommitTag = "coweld/commit/v1";
inline constexpr std::string_view kCommandTag = "coweld/command/v1";
inline constexpr std::size_t kCommitMessageSize = 16 + 8 + 8 + 4 + 8 + kDigestSize;  // 76
inline constexpr std::size_t kCommandMessageSize = 17 + 1 + 8 + 8;                  // 34

using CommitMessage = std::array<std::uint8_t, kCommitMessageSize>;
using CommandMessage = std::array<std::uint8_t, kCommandMessageSize>;

/// What a job commit's signature covers: tag, upload_id, total_size, crc32, sequence, then
/// the BLAKE2b-256 digest of the whole job file (signing.hpp job_digest).
CommitMessage commit_message(std::uint64_t upload_id, std::uint64_t total_size,
                             std::uint32_t crc32, std::uint64_t sequence,
                             const Digest& digest) noexcept;

/// What a command's signature covers: tag, kind (command_t KIND value), sequence, upload_id.
CommandMessage command_message(std::uint8_t kind, std::uint64_t sequence,
                               std::uint64_t upload_id) noexcept;

/// A job_chunk_t read in place: `data` points into the received LCM buffer.
struct ChunkView {
  std::uint64_t upload_id = 0;
  std::uint32_t index = 0;
  std::uint32_t count = 0;
  std::uint32_t chunk_size = 0;
  std::uint64_t total_size = 0;
  std::uint64_t offset = 0;
  std::uint32_t crc32 = 0;
  std::span<const std::uint8_t> data;
};

enum class DecodeStatus : std::uint8_t {
  ok,
  wrong_type,  // the LCM fingerprint is not job_chunk_t's
  truncated,   // shorter than its header, or than its own size field says
  oversized,   // longer than its size field says, or size above kMaxChunkSize / negative
};
const char* to_string(DecodeStatus s) noexcept;

/// Reads an encoded job_chunk_t (LCM wire form: fingerprint, then big-endian fields) without
/// copying its data. The generated decoder would first resize a vector to whatever size the
/// wire claims; this one checks the size against the buffer and kMaxChunkSize first.
DecodeStatus decode_chunk(std::span<const std::uint8_t> raw, ChunkView& out) noexcept;

/// Host: `chunk` as an encoded job_chunk_t (what the generated encoder writes), into `out`
/// (resized; reuse it to avoid reallocating). Throws std::length_error above kMaxChunkSize.
void encode_chunk(const ChunkView& chunk, std::vector<std::uint8_t>& out);

}  // namespace coweld::link
