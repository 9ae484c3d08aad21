// fuzz_host_answers: the controller's answers as the host decodes them. The input is a
// sequence of messages (channel byte: status, telemetry or ack; a 16-bit length; the bytes);
// each is signed by the harness with the controller key (its last 64 bytes become the
// signature, answer_signing.hpp), so that it passes verification and reaches the decoders a
// faulty controller, or one whose key was stolen, would reach: link::decode_message (which
// must never throw: lcm-gen's decoders throw on negative lengths) in the StatusListener's
// handlers on an in-process LCM and, when the first byte is odd, in the JobUploader's ack
// handler during an upload (one round, 1 ms timeout). Invariants:
//   - nothing escapes the handlers (an exception there ends the host);
//   - what decode_message accepts is one whole message (getEncodedSize() is the input's size)
//     and re-encodes to a fixed point of decode + encode;
//   - the listener counts a message that verified but does not decode as undecodable, and
//     what it takes as status is the message's decoding;
//   - an upload against acks the fuzzer wrote never reports an accepted job whose acks were
//     not for its upload id.
#include "common/link/answer_signing.hpp"
#include "tests/support/test_cell.hpp"
#include "common/link/link_protocol.hpp"
#include "host/link/job_uploader.hpp"
#include "host/link/lcm_decode.hpp"
#include "host/link/status_listener.hpp"
#include "tests/fuzz/link_harness.hpp"

#include <coweld_lcm/job_ack_t.hpp>
#include <coweld_lcm/status_t.hpp>
#include <coweld_lcm/telemetry_t.hpp>
#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <cstring>
#include <vector>

namespace {
constexpr const char* kTarget = "fuzz_host_answers";
using coweld::fuzz::broken;
using Bytes = std::vector<std::uint8_t>;

// What decode_message takes must encode again, and that encoding must be a fixed point of
// decode + encode. Not necessarily of the input's size: lcm-gen's decoder keeps a string's
// bytes after an embedded NUL (std::string::assign of length - 1) while its encoder writes
// strlen() of it, so "Idle\0xyz" re-encodes as "Idle" (harmless here: the host never
// re-encodes an answer, it shows and records what it received).
template <class T>
bool round_trip(const Bytes& raw, T& out) {
  if (!coweld::link::decode_message(raw.data(), raw.size(), out)) return false;
  Bytes again(static_cast<std::size_t>(out.getEncodedSize()));
  if (again.size() != raw.size()) broken(kTarget, "a decoded answer's encoded size is not the input's");
  const int n = out.encode(again.data(), 0, static_cast<int>(again.size()));
  if (n <= 0) broken(kTarget, "a decoded answer does not re-encode");
  again.resize(static_cast<std::size_t>(n));
  T second;
  if (!coweld::link::decode_message(again.data(), again.size(), second)) broken(kTarget, "a re-encoded answer does not decode");
  Bytes third(static_cast<std::size_t>(second.getEncodedSize()));
  if (third.size() != again.size() || second.encode(third.data(), 0, static_cast<int>(third.size())) != n || third != again)
    broken(kTarget, "decode/encode is not a fixed point");
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace coweld;
  if (size < 1) return 0;
  const bool upload = data[0] & 1;
  lcm::LCM& lcm = fuzz::shared_lcm();
  if (!lcm.good()) broken(kTarget, "memq:// LCM not good");
  while (lcm.handleTimeout(0) > 0) {
  }
  link::StatusListener listener(lcm, coweld::test::test_cell(), fuzz::controller_keys().public_key, true);
  std::size_t at = 1;
  std::uint64_t undecodable = 0;
  std::vector<Bytes> acks;
  for (int m = 0; m < 16 && at + 3 <= size; ++m) {
    const int channel = data[at] % 3;
    std::size_t n = static_cast<std::size_t>(data[at + 1] | (data[at + 2] << 8));
    at += 3;
    n = std::min(n, size - at);
    Bytes raw(data + at, data + at + n);
    at += n;
    if (raw.size() < 8) raw.resize(8);  // an answer has at least its 8-byte fingerprint
    raw.resize(raw.size() + kSignatureSize);  // the signature field, filled by signing
    if (!link::sign_answer(raw, fuzz::controller_keys().secret_key)) broken(kTarget, "sign_answer refused");
    if (channel == 2) {
      coweld_lcm::job_ack_t ack;
      if (round_trip(raw, ack) && (ack.missing_count < 0 || static_cast<std::size_t>(ack.missing_count) != ack.missing.size()))
        broken(kTarget, "a decoded ack's missing_count is not its list's size");
      acks.push_back(std::move(raw));
      continue;
    }
    const char* name = channel == 0 ? link::kStatusChannel : link::kTelemetryChannel;
    bool decodes = false;
    coweld_lcm::status_t status;
    coweld_lcm::telemetry_t telemetry;
    if (channel == 0) decodes = round_trip(raw, status);
    else decodes = round_trip(raw, telemetry);
    if (!decodes) ++undecodable;
    const std::uint64_t stale = listener.stale();
    lcm.publish(name, raw.data(), static_cast<unsigned>(raw.size()));
    while (lcm.handleTimeout(0) > 0) {
    }
    if (listener.undecodable() != undecodable) broken(kTarget, "the listener's undecodable count is wrong");
    if (listener.forged() != 0) broken(kTarget, "a signed answer counted as forged");
    if (decodes && channel == 0 && listener.stale() == stale) {
      if (!listener.status().has_value()) broken(kTarget, "a fresh decodable status was not taken");
      Bytes a(static_cast<std::size_t>(status.getEncodedSize())), b(static_cast<std::size_t>(listener.status()->getEncodedSize()));
      status.encode(a.data(), 0, static_cast<int>(a.size()));
      listener.status()->encode(b.data(), 0, static_cast<int>(b.size()));
      if (a != b) broken(kTarget, "the status taken is not the message's decoding");
    }
  }
  if (upload) {
    link::UploadOptions o;
    o.upload_id = 42;
    o.max_rounds = 1;
    o.ack_timeout = std::chrono::milliseconds(1);
    link::JobUploader uploader(lcm, coweld::test::test_cell(), fuzz::host_keys().secret_key, fuzz::controller_keys().public_key, o);
    for (const Bytes& a : acks) lcm.publish(link::kAckChannel, a.data(), static_cast<unsigned>(a.size()));
    const Bytes job(3000, 0x11);
    const link::UploadResult r = uploader.upload(job, 1);
    // The fuzzer's acks carry request_digests it cannot know (they bind an ack to the begin the
    // uploader signs during this call): none of them can decide the upload.
    if (r.outcome != link::UploadOutcome::kNoAnswer) broken(kTarget, "an upload was decided by acks written before its begin");
  }
  return 0;
}
