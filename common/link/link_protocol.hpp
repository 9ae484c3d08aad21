#pragma once
// The job/command link between the host and the controller over LCM (message types in
// common/lcm/*.lcm, package coweld_lcm): channel names, limits, the exact bytes that the
// signatures cover, and zero-copy readers of job_chunk_t and job_begin_t.
//
// Upload (host/link/job_uploader.hpp -> firmware/link/job_receiver.hpp):
//   host: job_begin_t on kBeginChannel (signed: header, sequence and a 16-byte BLAKE2b digest
//     of every chunk), then job_chunk_t x count on kChunkChannel, then job_commit_t on
//     kCommitChannel (signed: the whole file's BLAKE2b-256, the begin's sequence number)
//   controller: job_ack_t on kAckChannel for the begin (RECEIVING + the chunks missing,
//     COMPLETE when a finished upload is resumed, or REJECTED + reason) and for every commit:
//     RECEIVING + the missing chunks (host resends those, commits again), or the verdict
//     ACCEPTED / REJECTED + reason
// Only what verifies is refused out loud: a begin or commit whose signature does not verify
// with the host key (for a commit: over the bytes held) gets NO ack, only a count (forged).
// Its upload_id and sequence are whatever its sender chose (both are visible on the wire), and
// the host takes a REJECTED answer to them as final, so answering would let anybody end the
// host's upload. A verified begin or commit that is refused (busy, a header the controller
// cannot hold, a commit of another begin) is answered REJECTED with the reason: the host must
// hear why. A verified begin whose sequence is used up (a replay; unless it is the begin of the
// upload in progress sent again) gets no answer either, only a count.
// Every answer is signed with the controller's own key and bound to its request
// (answer_signing.hpp). Chunks are not signed: what a bad one says never reaches an ack's reason.
// An upload exists on the controller only after a begin that verifies: chunks of any other
// upload_id are ignored (they cannot end the upload), and a chunk whose data does not match
// its digest in the begin is refused (it cannot spoil the upload); a later good copy is taken.
// Commands: command_t on kCommandChannel (signed; stop and estop obeyed unsigned too).
//
// Sequence numbers: begins and commands each take a number above the last one the controller
// accepted (one ReplayGuard); an upload takes one number, its begin's, which its commit
// repeats (the commit is fresh because it must name the upload begun with that number).
//
// Signed messages start with a type tag so that a signature for one kind of message can never
// be passed off as another, then the cell id (cell_id.hpp, 32 bytes) so that a message signed
// for one cell never verifies on another. Integers are little-endian.
//
// Several cells on one group: every message carries its cell id as its first field; the link
// server of each controller drops (and counts) what is for another cell before anything else.

#include "common/link/cell_id.hpp"
#include "common/link/signing.hpp"

#include <array>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace coweld::link {

inline constexpr const char* kBeginChannel = "COWELD_JOB_BEGIN";
inline constexpr const char* kChunkChannel = "COWELD_JOB_CHUNK";
inline constexpr const char* kCommitChannel = "COWELD_JOB_COMMIT";
inline constexpr const char* kAckChannel = "COWELD_JOB_ACK";
inline constexpr const char* kCommandChannel = "COWELD_COMMAND";
inline constexpr const char* kStatusChannel = "COWELD_STATUS";
inline constexpr const char* kTelemetryChannel = "COWELD_TELEMETRY";
/// status_request_t: a status now, answered with the request's nonce (unsigned requests).
inline constexpr const char* kStatusRequestChannel = "COWELD_STATUS_REQUEST";

/// Largest chunk either end sends or takes (bytes).
inline constexpr std::size_t kMaxChunkSize = 256 * 1024;
/// Chunks per upload. The receiver keeps a digest per chunk in a fixed table (16 B x 16384 =
/// 256 KiB) and the begin carries that table, so it is bounded by a chunk's size too. With
/// 64 KiB chunks (the CLI's default) that is 1 GiB, the largest job_capacity_mb.
inline constexpr std::size_t kMaxChunks = 16384;
/// Bytes of a chunk's digest in the begin (BLAKE2b with a 16-byte output).
inline constexpr std::size_t kChunkDigestSize = 16;
/// Missing chunk indices one ack lists (job_ack_t.MAX_MISSING).
inline constexpr std::size_t kAckMaxMissing = 256;

inline constexpr std::string_view kBeginTag = "coweld/begin/v2";
inline constexpr std::string_view kCommitTag = "coweld/commit/v2";
inline constexpr std::string_view kCommandTag = "coweld/command/v2";
inline constexpr std::size_t kBeginMessageSize = 15 + kCellIdSize + 8 + 8 + 4 + 4 + 8 + kDigestSize;  // 111
inline constexpr std::size_t kCommitMessageSize = 16 + kCellIdSize + 8 + 8 + 4 + 8 + kDigestSize;  // 108
inline constexpr std::size_t kCommandMessageSize = 17 + kCellIdSize + 1 + 8 + 8;                  // 66

using BeginMessage = std::array<std::uint8_t, kBeginMessageSize>;
using CommitMessage = std::array<std::uint8_t, kCommitMessageSize>;
using ChunkDigest = std::array<std::uint8_t, kChunkDigestSize>;

/// What an upload begin's signature covers: tag, cell id, upload_id, total_size, chunk_size, count,
/// sequence, then the BLAKE2b-256 of the digest table (table_digest()).
BeginMessage begin_message(const CellId& cell, std::uint64_t upload_id, std::uint64_t total_size,
                           std::uint32_t chunk_size, std::uint32_t count, std::uint64_t sequence,
                           const Digest& table_digest) noexcept;

/// A chunk's entry in the begin's table: BLAKE2b with a 16-byte output (libsodium
/// crypto_generichash, no key) of the chunk's data.
ChunkDigest chunk_digest(std::span<const std::uint8_t> data) noexcept;

/// BLAKE2b-256 of the begin's whole digest table (what begin_message signs instead of it).
Digest table_digest(std::span<const std::uint8_t> table) noexcept;
using CommandMessage = std::array<std::uint8_t, kCommandMessageSize>;

/// What a job commit's signature covers: tag, cell id, upload_id, total_size, crc32, sequence, then
/// the BLAKE2b-256 digest of the whole job file (signing.hpp job_digest).
CommitMessage commit_message(const CellId& cell, std::uint64_t upload_id, std::uint64_t total_size,
                             std::uint32_t crc32, std::uint64_t sequence,
                             const Digest& digest) noexcept;

/// What a command's signature covers: tag, cell id, kind (command_t KIND value), sequence, upload_id.
CommandMessage command_message(const CellId& cell, std::uint8_t kind, std::uint64_t sequence,
                               std::uint64_t upload_id) noexcept;

/// A job_chunk_t read in place: `data` points into the received LCM buffer.
struct ChunkView {
  CellId cell;
  std::uint64_t upload_id = 0;
  std::uint32_t index = 0;
  std::uint32_t count = 0;
  std::uint32_t chunk_size = 0;
  std::uint64_t total_size = 0;
  std::uint64_t offset = 0;
  std::uint32_t crc32 = 0;
  std::span<const std::uint8_t> data;
};

/// A job_begin_t read in place: `digests` (16 bytes per chunk) points into the LCM buffer.
struct BeginView {
  CellId cell;
  std::uint64_t upload_id = 0;
  std::uint64_t total_size = 0;
  std::uint32_t chunk_size = 0;
  std::uint32_t count = 0;
  std::uint64_t sequence = 0;
  Signature signature{};
  std::span<const std::uint8_t> digests;
};

enum class DecodeStatus : std::uint8_t {
  kOk,
  kWrongType,  // the LCM fingerprint is not the expected message type's
  kTruncated,   // shorter than its header, or than its own size field says
  kOversized,   // longer than its size field says, or size above the limit / negative
};
const char* to_string(DecodeStatus s) noexcept;

/// Reads an encoded job_chunk_t (LCM wire form: fingerprint, then big-endian fields) without
/// copying its data. The generated decoder would first resize a vector to whatever size the
/// wire claims; this one checks the size against the buffer and kMaxChunkSize first.
DecodeStatus decode_chunk(std::span<const std::uint8_t> raw, ChunkView& out) noexcept;

/// Reads an encoded job_begin_t without copying its digest table, whose size is checked
/// against the buffer and kMaxChunks * kChunkDigestSize before anything is read from it.
/// (Whether digests_size is 16 * count is the receiver's check, with a reason.)
DecodeStatus decode_begin(std::span<const std::uint8_t> raw, BeginView& out) noexcept;

/// Host: `chunk` as an encoded job_chunk_t (what the generated encoder writes), into `out`
/// (resized; reuse it to avoid reallocating). Throws std::length_error above kMaxChunkSize.
void encode_chunk(const ChunkView& chunk, std::vector<std::uint8_t>& out);

}  // namespace coweld::link
