// fuzz_link_messages: one message from the network as the controller decodes it. The first
// byte (mod 7, below 5) picks the channel (begin, chunk, commit, command, status request), the
// rest is the LCM message, published on an in-process LCM to a fresh LinkServer (link_harness.hpp): the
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
// First byte 5 or 6 (mod 7): the other direction, what the comms thread publishes: a
// ControllerStatus or TelemetrySample read field by field from the input (any values, enum
// bytes out of range too) goes through to_lcm (link_messages.cpp), the AnswerSigner and memq to
// the host's StatusListener. Invariant: whatever the controller publishes, the host verifies,
// decodes and takes (none forged, none undecodable).
#include "tests/fuzz/link_harness.hpp"
#include "tests/support/test_cell.hpp"
#include "firmware/link/link_messages.hpp"
#include "host/link/status_listener.hpp"

#include <coweld_lcm/status_t.hpp>
#include <coweld_lcm/telemetry_t.hpp>

#include <algorithm>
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

struct Fields {
  const std::uint8_t* p;
  std::size_t n;
  template <class T>
  T get() {
    T v{};
    const std::size_t k = std::min(sizeof(T), n);
    std::memcpy(&v, p, k);  // integers and doubles: any bit pattern is a value
    p += k;
    n -= k;
    return v;
  }
  template <class E>
  E e() {
    return static_cast<E>(get<std::uint8_t>());
  }
  void six(coweld::Values6& v) {
    for (double& x : v) x = get<double>();
  }
};

void answers(const std::uint8_t* data, std::size_t size, bool telemetry) {
  using namespace coweld;
  fuzz::LinkHarness h(kTarget);
  link::StatusListener listener(h.lcm, coweld::test::test_cell(), fuzz::controller_keys().public_key, true);
  Fields in{data, size};
  if (!telemetry) {
    ControllerStatus s;
    s.cycle = in.get<std::uint64_t>();
    s.t = in.get<double>();
    s.state = in.e<State>();
    s.fault.kind = in.e<FaultKind>();
    s.fault.robot = in.get<std::int16_t>();
    s.fault.axis = in.get<std::int16_t>();
    s.fault.sensor = in.get<std::int16_t>();
    s.fault.measured = in.get<double>();
    s.fault.limit = in.get<double>();
    s.fault.cycle = in.get<std::uint64_t>();
    s.last_command_id = in.get<std::uint32_t>();
    s.last_command = in.e<CommandKind>();
    s.last_result = in.e<CommandResult>();
    s.active_slot = in.get<std::uint8_t>();
    s.job_samples = in.get<std::uint64_t>();
    s.job_time = in.get<double>();
    s.overruns = in.get<std::uint64_t>();
    s.bus_count = in.get<std::uint8_t>();
    for (auto& b : s.bus_state) b = in.e<CanBusState>();
    s.bus_offs = in.get<std::uint64_t>();
    fw::LinkCounters c;
    c.forged = in.get<std::uint64_t>();
    c.replayed = in.get<std::uint64_t>();
    coweld_lcm::status_t m;
    fw::to_lcm(s, c, m);
    h.server->publish(m);
  } else {
    TelemetrySample s;
    s.cycle = in.get<std::uint64_t>();
    s.t = in.get<double>();
    s.job_time = in.get<double>();
    s.state = in.e<State>();
    s.robot_count = in.get<std::uint8_t>();
    s.transfer_count = in.get<std::uint8_t>();
    for (std::size_t r = 0; r < s.q.size() && in.n > 0; ++r) {
      in.six(s.q[r]);
      in.six(s.wrench[r]);
      s.following_error[r] = in.get<double>();
    }
    in.six(s.external_error);
    s.closed_chain = in.get<std::uint8_t>() & 1;
    s.arc = in.get<std::uint8_t>() & 1;
    coweld_lcm::telemetry_t m;
    fw::to_lcm(s, in.get<std::int32_t>(), m);
    h.server->publish(m);
  }
  while (h.lcm.handleTimeout(0) > 0) {
  }
  if (listener.forged() != 0) broken(kTarget, "the host took an answer of the controller for forged");
  if (listener.undecodable() != 0) broken(kTarget, "the host cannot decode an answer of the controller");
  if (telemetry) {
    if (!listener.telemetry()) broken(kTarget, "the host did not take the controller's telemetry");
  } else if (!listener.status()) {
    broken(kTarget, "the host did not take the controller's status");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  if (data[0] % 7 >= 5) {
    answers(data + 1, size - 1, data[0] % 7 == 6);
    return 0;
  }
  const std::span<const std::uint8_t> raw(data + 1, size - 1);
  check_decoders(raw);
  coweld::fuzz::LinkHarness h(kTarget);
  h.deliver(coweld::fuzz::kChannels[data[0] % 7], raw.data(), raw.size());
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
