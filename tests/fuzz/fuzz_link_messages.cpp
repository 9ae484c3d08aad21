// fuzz_link_messages: one message from the network as the controller decodes it. The first
// byte picks the channel (begin, chunk, commit, command, status request), the rest is the LCM
// message, published on an in-process LCM to a fresh LinkServer (link_harness.hpp): the
// bytes reach link::decode_begin / decode_chunk, the generated decoders of job_commit_t,
// command_t and status_request_t, then the JobReceiver and the CommandVerifier. The
// comms-thread code must not throw (an exception out of an LCM handler ends the controller:
// the harness lets it escape, so libFuzzer reports it). Invariants:
//   - decode_chunk / decode_begin: what they accept lies inside the message, and a decoded
//     chunk encodes (encode_chunk) back to exactly the bytes it came from;
//   - nothing the fuzzer sends is signed (the keys are fresh per run), so the verifier never
//     accepts a command, the receiver never starts an upload, never holds a job, never moves
//     the replay guard; stop and estop are obeyed unverified, nothing else is obeyed;
//   - every ack the server sends verifies with the controller key and decodes whole.
#include "tests/fuzz/link_harness.hpp"

#include <cstring>
#include <exception>

namespace {
constexpr const char* kTarget = "fuzz_link_messages";
using coweld::fuzz::broken;

void check_decoders(std::span<const std::uint8_t> raw) {
  coweld::link::ChunkView chunk;
  if (coweld::link::decode_chunk(raw, chunk) == coweld::link::DecodeStatus::kOk) {
    if (!chunk.data.empty() &&
        (chunk.data.data() < raw.data() || chunk.data.data() + chunk.data.size() > raw.data() + raw.size()))
      broken(kTarget, "a decoded chunk's data lies outside the message");
    std::vector<std::uint8_t> again;
    try {
      coweld::link::encode_chunk(chunk, again);
    } catch (const std::exception&) {
      broken(kTarget, "a decoded chunk cannot be encoded");
    }
    if (again.size() != raw.size() || std::memcmp(again.data(), raw.data(), raw.size()) != 0)
      broken(kTarget, "a decoded chunk does not encode to its own bytes");
  }
  coweld::link::BeginView begin;
  if (coweld::link::decode_begin(raw, begin) == coweld::link::DecodeStatus::kOk) {
    if (!begin.digests.empty() && (begin.digests.data() < raw.data() ||
                                   begin.digests.data() + begin.digests.size() > raw.data() + raw.size()))
      broken(kTarget, "a decoded begin's digest table lies outside the message");
    if (begin.digests.size() > coweld::link::kMaxChunks * coweld::link::kChunkDigestSize)
      broken(kTarget, "a decoded begin's digest table is above the limit");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::span<const std::uint8_t> raw(data + 1, size - 1);
  check_decoders(raw);
  coweld::fuzz::LinkHarness h(kTarget);
  h.deliver(coweld::fuzz::kChannels[data[0] % coweld::fuzz::kChannelCount], raw.data(), raw.size());
  for (const coweld::fw::CommandCheck& c : h.checks) {
    if (c.verdict == coweld::fw::CommandVerdict::kAccepted) broken(kTarget, "an unsigned/forged command was accepted");
    if (c.obey() && c.command.kind != coweld::CommandKind::kStop && c.command.kind != coweld::CommandKind::kEstop)
      broken(kTarget, "an unverified command other than stop/estop is obeyed");
  }
  const auto st = h.receiver->state();
  if (st == coweld::fw::UploadState::kAccepted || h.receiver->holding() || h.receiver->job().valid())
    broken(kTarget, "the receiver holds a job nobody signed");
  if (st != coweld::fw::UploadState::kIdle) broken(kTarget, "an unsigned begin started an upload");
  if (h.guard.last() != 0) broken(kTarget, "an unsigned message moved the replay guard");
  return 0;
}
