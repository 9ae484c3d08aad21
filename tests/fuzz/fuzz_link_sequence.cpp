// fuzz_link_sequence: the job receiver and the command verifier over a SEQUENCE of messages,
// through a fresh LinkServer per input (link_harness.hpp). The input is read as up to 64
// operations, each an opcode byte and its arguments:
//   raw      any bytes on any of the five channels (the fuzzer's own, never signed)
//   begin    a begin signed by the harness (host key) of one of three jobs: two valid ones and
//            signed garbage; upload id 1..3, one of four chunk sizes, a fresh or an old sequence
//   chunk    one genuine chunk (or all of them) of an upload the harness began
//   commit   a signed commit of such an upload, with its begin's sequence or another
//   command  a command of any kind, signed or not, fresh or old sequence
//   replay   a message sent before, again
//   tamper   a message sent before with one to four bytes changed
//   release  the comms thread's release() of the receiver's buffer
// The fuzzer cannot sign (fresh keys per run), so it can only reorder, repeat, drop and damage
// genuine messages and add its own. Invariants:
//   - an accepted command is one the harness signed (its kind, sequence and upload id), and
//     accepted sequences only grow (no replay);
//   - only stop / estop are obeyed without verification;
//   - a job the receiver accepts is, byte for byte, the valid job the harness began under that
//     upload id (never the signed garbage, never a mix of two uploads' chunks), and opens;
//   - every ack verifies and decodes; an ACCEPTED ack names an upload of a valid job.
#include "tests/fuzz/link_harness.hpp"
#include "tests/support/test_cell.hpp"
#include "tests/support/link_test_job.hpp"
#include "host/link/signed_messages.hpp"
#include "common/rt/crc32.hpp"

#include "tests/fuzz/byte_reader.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <map>
#include <set>
#include <tuple>

namespace {
constexpr const char* kTarget = "fuzz_link_sequence";
using coweld::fuzz::broken;
using Bytes = std::vector<std::uint8_t>;

struct Jobs {
  std::array<Bytes, 3> bytes;
  Jobs() {
    bytes[0] = coweld::encode_job(coweld::test::make_link_test_job(6, 1));
    bytes[1] = coweld::encode_job(coweld::test::make_link_test_job(9, 2));
    bytes[2].resize(3000);  // signed by the host, but no job file: must be refused
    for (std::size_t i = 0; i < bytes[2].size(); ++i) bytes[2][i] = static_cast<std::uint8_t>(i * 131 + 7);
  }
};
const Jobs& jobs() {
  static const Jobs j;
  return j;
}
constexpr std::array<std::size_t, 4> kChunkSizes{256, 1000, 4096, 65536};

using Reader = coweld::fuzz::ByteReader;

template <class T>
Bytes encode(const T& m) {
  Bytes b(static_cast<std::size_t>(m.getEncodedSize()));
  if (m.encode(b.data(), 0, static_cast<int>(b.size())) != static_cast<int>(b.size())) broken(kTarget, "encode failed");
  return b;
}

struct Upload {
  int job = 0;
  std::size_t chunk_size = 0;
  std::uint64_t sequence = 0;
};

struct Sent {
  std::size_t channel;
  Bytes bytes;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace coweld;
  const KeyPair& host = fuzz::host_keys();
  fuzz::LinkHarness h(kTarget);
  std::map<std::uint64_t, Upload> uploads;  // the latest genuine begin the receiver took, per id
  std::map<std::pair<std::uint64_t, std::uint64_t>, int> begun;  // (upload id, sequence) -> job
  std::uint64_t current = 0;                // the last upload id begun
  std::uint64_t next_sequence = 1;
  std::set<std::tuple<std::int8_t, std::uint64_t, std::uint64_t>> signed_commands;
  std::vector<Sent> history;
  std::size_t checks_seen = 0;
  std::uint64_t last_accepted = 0;

  h.server->on_accept([&](fw::JobReceiver& r, char*, std::size_t) {
    const auto u = begun.find({r.upload_id(), r.begin_sequence()});
    if (u == begun.end()) broken(kTarget, "accepted an upload the harness never began");
    const Bytes& want = jobs().bytes[static_cast<std::size_t>(u->second)];
    const auto got = r.job().bytes();
    if (u->second == 2) broken(kTarget, "accepted the signed garbage");
    if (!r.job().valid() || got.size() != want.size() || !std::equal(got.begin(), got.end(), want.begin()))
      broken(kTarget, "the accepted job is not the job that was begun");
    JobView again;
    if (!again.open(got).ok()) broken(kTarget, "the accepted job does not open again");
    return true;
  });

  auto send = [&](std::size_t channel, const Bytes& b, bool remember) {
    h.deliver(fuzz::kChannels[channel], b.data(), b.size());
    if (remember && history.size() < 256) history.push_back({channel, b});
  };
  auto pick_sequence = [&](Reader& in) -> std::uint64_t {
    const std::uint8_t m = in.u8();
    if (m < 192) return next_sequence++;
    return m % 8;  // a sequence probably used up
  };
  auto chunk_bytes = [&](std::uint64_t id, const Upload& u, std::uint32_t i) {
    const Bytes& job = jobs().bytes[static_cast<std::size_t>(u.job)];
    const std::size_t count = (job.size() + u.chunk_size - 1) / u.chunk_size;
    link::ChunkView c;
    c.upload_id = id;
    c.index = i;
    c.count = static_cast<std::uint32_t>(count);
    c.chunk_size = static_cast<std::uint32_t>(u.chunk_size);
    c.total_size = job.size();
    c.offset = std::uint64_t{i} * u.chunk_size;
    c.data = std::span<const std::uint8_t>(job).subspan(c.offset, std::min(u.chunk_size, job.size() - c.offset));
    c.crc32 = crc32(c.data);
    Bytes wire;
    link::encode_chunk(c, wire);
    return wire;
  };

  Reader in{data, size};
  for (int op = 0; op < 64 && !in.empty(); ++op) {
    switch (in.u8() % 9) {
      case 0: {  // raw
        const std::size_t channel = in.u8() % fuzz::kChannelCount;
        const std::size_t n = std::min<std::size_t>(in.u16() % 2048, in.n);
        const Bytes b(in.p, in.p + n);
        in.p += n;
        in.n -= n;
        send(channel, b, false);
        break;
      }
      case 1: {  // begin
        const int job = in.u8() % 3;
        const std::uint64_t id = in.u8() % 3 + 1;
        const std::size_t chunk = kChunkSizes[in.u8() % kChunkSizes.size()];
        const std::uint64_t seq = pick_sequence(in);
        const auto known = begun.find({id, seq});
        if (known != begun.end() && known->second != job) break;  // one job per (id, sequence)
        begun[{id, seq}] = job;
        const Bytes b = encode(link::make_begin(coweld::test::test_cell(), jobs().bytes[static_cast<std::size_t>(job)], id, chunk, seq, host.secret_key));
        send(0, b, true);
        if (h.receiver->upload_id() == id && h.receiver->begin_sequence() == seq) {
          uploads[id] = Upload{job, chunk, seq};
          current = id;
        }
        break;
      }
      case 2:
      case 8: {  // one chunk, or every chunk, of an upload begun
        const bool all = data[size - in.n - 1] % 9 == 8;
        const std::uint64_t id = in.u8() % 4 == 0 ? current : in.u8() % 3 + 1;
        const auto u = uploads.find(id);
        if (u == uploads.end()) break;
        const Bytes& job = jobs().bytes[static_cast<std::size_t>(u->second.job)];
        const auto count = static_cast<std::uint32_t>((job.size() + u->second.chunk_size - 1) / u->second.chunk_size);
        if (all) {
          for (std::uint32_t i = 0; i < count; ++i) send(1, chunk_bytes(id, u->second, i), false);
        } else {
          send(1, chunk_bytes(id, u->second, in.u8() % count), true);
        }
        break;
      }
      case 3: {  // commit
        const std::uint64_t id = in.u8() % 3 + 1;
        const auto u = uploads.find(id);
        const int job = u != uploads.end() ? u->second.job : in.u8() % 3;
        const std::uint64_t seq = in.u8() < 200 && u != uploads.end() ? u->second.sequence : pick_sequence(in);
        send(2, encode(link::make_commit(coweld::test::test_cell(), jobs().bytes[static_cast<std::size_t>(job)], id, seq, host.secret_key)), true);
        break;
      }
      case 4: {  // command
        const auto kind = static_cast<CommandKind>(in.u8() % 7);
        const bool is_signed = in.u8() & 1;
        const std::uint64_t seq = pick_sequence(in);
        const std::uint64_t id = in.u8() % 4;
        if (is_signed) signed_commands.insert({static_cast<std::int8_t>(kind), seq, id});
        send(3, encode(link::make_command(coweld::test::test_cell(), kind, seq, id, is_signed ? &host.secret_key : nullptr)), true);
        break;
      }
      case 5: {  // replay
        if (history.empty()) break;
        const Sent s = history[in.u8() % history.size()];
        send(s.channel, s.bytes, false);
        break;
      }
      case 6: {  // tamper
        if (history.empty()) break;
        Sent s = history[in.u8() % history.size()];
        const int flips = in.u8() % 4 + 1;
        for (int f = 0; f < flips && !s.bytes.empty(); ++f) {
          const std::size_t at = in.u16() % s.bytes.size();
          s.bytes[at] ^= static_cast<std::uint8_t>(in.u8() | 1);
        }
        send(s.channel, s.bytes, false);
        break;
      }
      case 7:  // release
        h.receiver->release();
        break;
    }
    for (; checks_seen < h.checks.size(); ++checks_seen) {
      const fw::CommandCheck& c = h.checks[checks_seen];
      if (c.verdict == fw::CommandVerdict::kAccepted) {
        if (signed_commands.count({static_cast<std::int8_t>(c.command.kind), c.sequence, c.upload_id}) == 0)
          broken(kTarget, "accepted a command the harness did not sign");
        if (c.sequence <= last_accepted) broken(kTarget, "accepted a used-up sequence (replay)");
        last_accepted = c.sequence;
      } else if (c.obey() && c.command.kind != CommandKind::kStop && c.command.kind != CommandKind::kEstop) {
        broken(kTarget, "obeyed an unverified command other than stop/estop");
      }
    }
    if (h.receiver->state() == fw::UploadState::kAccepted) {
      const auto u = begun.find({h.receiver->upload_id(), h.receiver->begin_sequence()});
      if (u == begun.end() || u->second == 2) broken(kTarget, "the receiver holds a job that is not valid");
    }
  }
  for (const coweld_lcm::job_ack_t& a : h.acks) {
    if (a.state != static_cast<std::int8_t>(fw::UploadState::kAccepted)) continue;
    const bool valid = std::any_of(begun.begin(), begun.end(), [&](const auto& b) {
      return b.first.first == static_cast<std::uint64_t>(a.upload_id) && b.second != 2;
    });
    if (!valid) broken(kTarget, "an ACCEPTED ack for an upload of no valid job");
  }
  return 0;
}
