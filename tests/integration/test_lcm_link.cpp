// The host link over LCM: the zero-copy chunk and begin codecs against lcm-gen's, whole uploads
// over memq:// in one process (pumped: the uploader's handleTimeout runs the controller's
// handlers), lost chunks and acks, forged / replayed / unsigned / truncated messages, an
// attacker on the link sending chunks of other uploads and forged chunks with correct CRCs,
// an interrupted upload resumed, a second upload while an accepted job is held, commands, the
// status and telemetry messages, and one upload over udpm inside a private network namespace.
// The controller's answers are signed with its own key: forged, unsigned and replayed acks and
// statuses on the link neither decide nor end an upload, nor show as the controller's status.
#include "common/rt/crc32.hpp"
#include "common/link/link_protocol.hpp"
#include "common/link/signing.hpp"
#include "common/link/answer_signing.hpp"
#include "firmware/link/answer_signer.hpp"
#include "firmware/link/command_verifier.hpp"
#include "firmware/link/job_receiver.hpp"
#include "firmware/link/link_messages.hpp"
#include "firmware/link/link_server.hpp"
#include "host/link/command_sender.hpp"
#include "host/link/job_uploader.hpp"
#include "host/link/signed_messages.hpp"
#include "host/link/status_listener.hpp"
#include "support/link_test_job.hpp"
#include "support/test_cell.hpp"

#include <coweld_lcm/job_ack_t.hpp>
#include <coweld_lcm/job_begin_t.hpp>
#include <coweld_lcm/job_chunk_t.hpp>
#include <coweld_lcm/job_commit_t.hpp>
#include <coweld_lcm/status_t.hpp>
#include <coweld_lcm/telemetry_t.hpp>
#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>
#include <sodium.h>

#include <array>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <functional>
#include <optional>
#include <cstdlib>
#include <sched.h>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>
#include <vector>

namespace coweld {
namespace {

using Bytes = std::vector<std::uint8_t>;
using namespace std::chrono_literals;

const KeyPair& host_key() {
  static const KeyPair k = generate_key_pair();
  return k;
}

// The controller's own key pair: it signs the answers, the host pins the public half.
const KeyPair& controller_key() {
  static const KeyPair k = generate_key_pair();
  return k;
}

const Bytes& job_bytes() {
  static const Bytes b = test::make_link_test_job_bytes(200'000);
  return b;
}

// Publishes chunks first, first + step, ... of `job` cut into `chunk`-byte pieces as upload `id`.
void publish_chunks(lcm::LCM& lcm, const Bytes& job, std::uint64_t id, std::size_t chunk, std::size_t first = 0,
                    std::size_t step = 1) {
  const std::size_t count = (job.size() + chunk - 1) / chunk;
  Bytes wire;
  for (std::size_t i = first; i < count; i += step) {
    link::ChunkView c;
    c.cell = test::test_cell();
    c.upload_id = id;
    c.index = static_cast<std::uint32_t>(i);
    c.count = static_cast<std::uint32_t>(count);
    c.chunk_size = static_cast<std::uint32_t>(chunk);
    c.total_size = job.size();
    c.offset = i * chunk;
    c.data = std::span(job).subspan(c.offset, std::min<std::size_t>(chunk, job.size() - c.offset));
    c.crc32 = crc32(c.data);
    link::encode_chunk(c, wire);
    lcm.publish(link::kChunkChannel, wire.data(), static_cast<unsigned>(wire.size()));
  }
}

// Somebody else on the link who watches the begins: `on` gets every begin that decodes, for
// as long as the watcher lives.
class BeginWatcher {
 public:
  BeginWatcher(lcm::LCM& lcm, std::function<void(const link::BeginView&)> on) : lcm_(lcm), on_(std::move(on)) {
    sub_ = lcm_.subscribe(link::kBeginChannel, &BeginWatcher::handle, this);
  }
  ~BeginWatcher() { lcm_.unsubscribe(sub_); }
  BeginWatcher(const BeginWatcher&) = delete;
  BeginWatcher& operator=(const BeginWatcher&) = delete;

 private:
  void handle(const lcm::ReceiveBuffer* rb, const std::string&) {
    link::BeginView b;
    if (link::decode_begin({static_cast<const std::uint8_t*>(rb->data), rb->data_size}, b) == link::DecodeStatus::kOk) {
      on_(b);
    }
  }
  lcm::LCM& lcm_;
  std::function<void(const link::BeginView&)> on_;
  lcm::Subscription* sub_ = nullptr;
};

// Somebody else on the link who watches a channel: `on` gets the raw bytes of every message on
// it, for as long as the watcher lives. Made before the controller's server, it hears a request
// first, so whatever it publishes then reaches the host ahead of the controller's answer.
class ChannelWatcher {
 public:
  ChannelWatcher(lcm::LCM& lcm, const char* channel, std::function<void(std::span<const std::uint8_t>)> on)
      : lcm_(lcm), on_(std::move(on)) {
    sub_ = lcm_.subscribe(channel, &ChannelWatcher::handle, this);
  }
  ~ChannelWatcher() { lcm_.unsubscribe(sub_); }
  ChannelWatcher(const ChannelWatcher&) = delete;
  ChannelWatcher& operator=(const ChannelWatcher&) = delete;

 private:
  void handle(const lcm::ReceiveBuffer* rb, const std::string&) {
    on_({static_cast<const std::uint8_t*>(rb->data), rb->data_size});
  }
  lcm::LCM& lcm_;
  std::function<void(std::span<const std::uint8_t>)> on_;
  lcm::Subscription* sub_ = nullptr;
};

// An ack in its wire form; signed with `key` (another one than the controller's) when given,
// else left with the zero signature of an unsigned one.
template <class M>
Bytes encoded_answer(const M& m, const SecretKey* key) {
  Bytes b(static_cast<std::size_t>(m.getEncodedSize()));
  EXPECT_EQ(m.encode(b.data(), 0, static_cast<int>(b.size())), static_cast<int>(b.size()));
  if (key != nullptr) {
    EXPECT_TRUE(link::sign_answer(b, *key));
  }
  return b;
}

// What a forger answers to a begin or commit it sees: `state` for its upload_id and sequence,
// every chunk held, request_digest the real request's (it is on the wire for all to hash).
coweld_lcm::job_ack_t forged_ack(std::uint64_t upload_id, std::uint64_t sequence, std::int32_t count,
                                 std::int8_t state, std::span<const std::uint8_t> request) {
  coweld_lcm::job_ack_t a{};
  test::test_cell().to_wire(a.cell_id);  // a forger names the cell it answers for
  a.upload_id = static_cast<std::int64_t>(upload_id);
  a.sequence = static_cast<std::int64_t>(sequence);
  a.state = state;
  a.received = count;
  a.count = count;
  a.missing_total = 0;
  a.missing_count = 0;
  a.reason = state == coweld_lcm::job_ack_t::REJECTED ? "forged: give up" : "";
  const Digest d = link::request_digest(request);
  std::memcpy(a.request_digest, d.data(), d.size());
  a.boot_id = 1;
  a.answer_sequence = 1;
  return a;
}

// ------------------------------------------------------------------------------------------
// Chunk codec

TEST(ChunkCodec, MatchesTheGeneratedEncoderAndDecoder) {
  const Bytes& job = job_bytes();
  link::ChunkView c;
  c.cell = test::test_cell();
  c.upload_id = 0xF123456789ABCDEFull;  // top bit set: carried in LCM's signed int64
  c.index = 3;
  c.count = 10;
  c.chunk_size = 1000;
  c.total_size = 9500;
  c.offset = 3000;
  c.data = std::span(job).subspan(3000, 1000);
  c.crc32 = 0xFEDCBA98u;
  Bytes mine;
  link::encode_chunk(c, mine);

  coweld_lcm::job_chunk_t g;
  test::test_cell().to_wire(g.cell_id);
  g.upload_id = static_cast<std::int64_t>(c.upload_id);
  g.index = 3;
  g.count = 10;
  g.chunk_size = 1000;
  g.total_size = 9500;
  g.offset = 3000;
  g.crc32 = static_cast<std::int32_t>(c.crc32);
  g.size = 1000;
  g.data.assign(c.data.begin(), c.data.end());
  Bytes theirs(static_cast<std::size_t>(g.getEncodedSize()));
  ASSERT_EQ(g.encode(theirs.data(), 0, static_cast<int>(theirs.size())),
            static_cast<int>(theirs.size()));
  EXPECT_EQ(mine, theirs);

  link::ChunkView d;
  ASSERT_EQ(link::decode_chunk(theirs, d), link::DecodeStatus::kOk);
  EXPECT_TRUE(d.cell == test::test_cell());
  EXPECT_EQ(d.upload_id, c.upload_id);
  EXPECT_EQ(d.index, 3u);
  EXPECT_EQ(d.count, 10u);
  EXPECT_EQ(d.chunk_size, 1000u);
  EXPECT_EQ(d.total_size, 9500u);
  EXPECT_EQ(d.offset, 3000u);
  EXPECT_EQ(d.crc32, c.crc32);
  EXPECT_EQ(d.data.data(), theirs.data() + 84);  // in place, no copy
  EXPECT_TRUE(std::equal(d.data.begin(), d.data.end(), c.data.begin(), c.data.end()));

  EXPECT_EQ(link::decode_chunk(std::span(theirs).first(83), d), link::DecodeStatus::kTruncated);
  EXPECT_EQ(link::decode_chunk(std::span(theirs).first(theirs.size() - 1), d),
            link::DecodeStatus::kTruncated);
  Bytes longer = theirs;
  longer.push_back(0);
  EXPECT_EQ(link::decode_chunk(longer, d), link::DecodeStatus::kOversized);
  Bytes huge = theirs;
  huge[80] = 0x7F;  // size field: 2 GB
  EXPECT_EQ(link::decode_chunk(huge, d), link::DecodeStatus::kOversized);
  Bytes other = theirs;
  other[0] ^= 1;
  EXPECT_EQ(link::decode_chunk(other, d), link::DecodeStatus::kWrongType);
}

TEST(BeginCodec, MatchesTheGeneratedEncoderAndTheSignedBytes) {
  const Bytes& job = job_bytes();
  const std::uint64_t id = 0xF00DFACE12345678ull;  // top bit set
  const coweld_lcm::job_begin_t g = link::make_begin(test::test_cell(), job, id, 4096, 0x8000000000000007ull,
                                                     host_key().secret_key);
  const std::size_t count = (job.size() + 4095) / 4096;
  ASSERT_EQ(g.count, static_cast<std::int32_t>(count));
  ASSERT_EQ(g.digests.size(), 16 * count);
  Bytes wire(static_cast<std::size_t>(g.getEncodedSize()));
  ASSERT_EQ(g.encode(wire.data(), 0, static_cast<int>(wire.size())), static_cast<int>(wire.size()));
  ASSERT_EQ(wire.size(), 140 + 16 * count);

  link::BeginView v;
  ASSERT_EQ(link::decode_begin(wire, v), link::DecodeStatus::kOk);
  EXPECT_EQ(v.upload_id, id);
  EXPECT_EQ(v.total_size, job.size());
  EXPECT_EQ(v.chunk_size, 4096u);
  EXPECT_EQ(v.count, count);
  EXPECT_EQ(v.sequence, 0x8000000000000007ull);
  EXPECT_TRUE(v.cell == test::test_cell());
  EXPECT_EQ(v.digests.data(), wire.data() + 140);  // in place, no copy
  EXPECT_EQ(0, std::memcmp(v.signature.data(), g.signature, 64));
  // Each table entry is crypto_generichash(16) of its chunk, recomputed independently here.
  for (std::size_t i = 0; i < count; ++i) {
    std::array<std::uint8_t, 16> d{};
    const std::size_t at = i * 4096, n = std::min<std::size_t>(4096, job.size() - at);
    crypto_generichash(d.data(), d.size(), job.data() + at, n, nullptr, 0);
    EXPECT_EQ(0, std::memcmp(d.data(), v.digests.data() + 16 * i, 16)) << i;
  }
  // The signature covers tag + fields (LE) + BLAKE2b-256 of the table, built here by hand.
  std::vector<std::uint8_t> m;
  const auto le = [&](std::uint64_t x, int n) {
    for (int k = 0; k < n; ++k) m.push_back(static_cast<std::uint8_t>(x >> (8 * k)));
  };
  for (char ch : std::string("coweld/begin/v2")) m.push_back(static_cast<std::uint8_t>(ch));
  m.insert(m.end(), test::test_cell().bytes().begin(), test::test_cell().bytes().end());
  le(id, 8);
  le(job.size(), 8);
  le(4096, 4);
  le(count, 4);
  le(0x8000000000000007ull, 8);
  std::array<std::uint8_t, 32> h{};
  crypto_generichash(h.data(), h.size(), g.digests.data(), g.digests.size(), nullptr, 0);
  m.insert(m.end(), h.begin(), h.end());
  ASSERT_EQ(m.size(), link::kBeginMessageSize);
  const link::BeginMessage bm =
      link::begin_message(test::test_cell(), id, job.size(), 4096, static_cast<std::uint32_t>(count),
                          0x8000000000000007ull, link::table_digest(g.digests));
  EXPECT_TRUE(std::equal(m.begin(), m.end(), bm.begin(), bm.end()));
  EXPECT_TRUE(verify(m, v.signature, host_key().public_key));

  EXPECT_EQ(link::decode_begin(std::span(wire).first(139), v), link::DecodeStatus::kTruncated);
  EXPECT_EQ(link::decode_begin(std::span(wire).first(wire.size() - 1), v),
            link::DecodeStatus::kTruncated);
  Bytes longer = wire;
  longer.push_back(0);
  EXPECT_EQ(link::decode_begin(longer, v), link::DecodeStatus::kOversized);
  Bytes huge = wire;
  huge[136] = 0x00;  // digests_size: 16 MiB, above 16 * kMaxChunks
  huge[137] = 0xFF;
  EXPECT_EQ(link::decode_begin(huge, v), link::DecodeStatus::kOversized);
  Bytes other = wire;
  other[0] ^= 1;
  EXPECT_EQ(link::decode_begin(other, v), link::DecodeStatus::kWrongType);
  link::ChunkView c;
  EXPECT_EQ(link::decode_chunk(wire, c), link::DecodeStatus::kWrongType);
}

// ------------------------------------------------------------------------------------------
// memq:// in one process

struct AckListener {
  std::vector<coweld_lcm::job_ack_t> acks;
  void on(const lcm::ReceiveBuffer*, const std::string&, const coweld_lcm::job_ack_t* m) {
    acks.push_back(*m);
  }
};

struct Memq : ::testing::Test {
  lcm::LCM lcm{"memq://"};
  ReplayGuard guard;
  Bytes buffer = Bytes(1 << 20);
  fw::JobReceiver rx{buffer, host_key().public_key, guard};
  fw::CommandVerifier verifier{host_key().public_key, guard};
  fw::AnswerSigner signer{controller_key().secret_key, 0xB007};

  link::UploadOptions small_chunks() {
    link::UploadOptions o;
    o.chunk_size = 4096;
    o.ack_timeout = 200ms;
    return o;
  }
  bool holds(const Bytes& job, const Bytes& buf) const {
    return std::equal(job.begin(), job.end(), buf.begin());
  }
};

TEST_F(Memq, UploadIsAcceptedAndBytesAreIdentical) {
  ASSERT_TRUE(lcm.good());
  fw::LinkServer server(lcm, test::test_cell(), rx, verifier, signer);
  int accepted_calls = 0;
  server.on_accept([&](fw::JobReceiver& r, char*, std::size_t) {
    ++accepted_calls;
    EXPECT_TRUE(r.job().valid());
    return true;
  });
  link::JobUploader up(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, small_chunks());
  const link::UploadResult r = up.upload(job_bytes(), 1);
  EXPECT_TRUE(r.accepted()) << r.reason;
  EXPECT_EQ(r.rounds, 1);
  EXPECT_EQ(r.chunk_count, (job_bytes().size() + 4095) / 4096);
  EXPECT_EQ(r.chunks_sent, r.chunk_count);
  EXPECT_EQ(r.resends, 0u);
  EXPECT_EQ(r.bytes, job_bytes().size());
  EXPECT_EQ(r.crc32, crc32(job_bytes()));
  EXPECT_EQ(accepted_calls, 1);
  EXPECT_TRUE(holds(job_bytes(), buffer));
  EXPECT_EQ(rx.upload_id(), r.upload_id);
}

TEST_F(Memq, LostChunksAndAcksOnBothEndsStillComplete) {
  fw::LinkServer::Options so;
  so.chunk_loss = 0.15;
  so.ack_loss = 0.3;
  so.loss_seed = 11;
  fw::LinkServer server(lcm, test::test_cell(), rx, verifier, signer, so);
  link::UploadOptions o = small_chunks();
  o.chunk_loss = 0.15;
  o.ack_loss = 0.3;
  o.loss_seed = 5;
  o.max_rounds = 40;
  o.ack_timeout = 100ms;
  link::JobUploader up(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, o);
  const link::UploadResult r = up.upload(job_bytes(), 1);
  ASSERT_TRUE(r.accepted()) << r.reason << " after " << r.rounds << " rounds";
  EXPECT_TRUE(holds(job_bytes(), buffer));
  EXPECT_GT(r.chunks_dropped, 0u);
  EXPECT_GT(server.stats().chunks_dropped, 0u);
  EXPECT_GT(r.resends, 0u);
  EXPECT_GT(r.rounds, 1);
  // Every transmission either arrived or was dropped on one of the two ends.
  EXPECT_EQ(r.chunks_sent, r.chunks_dropped + server.stats().chunks_dropped + server.stats().chunks);
  EXPECT_EQ(server.stats().chunks - rx.counters().duplicate_chunks, r.chunk_count);
  std::printf("loss: %zu chunks, %zu sent (%zu dropped by host, %llu by controller), %d rounds, "
              "acks %zu received / %zu dropped by host / %llu by controller\n",
              r.chunk_count, r.chunks_sent, r.chunks_dropped,
              static_cast<unsigned long long>(server.stats().chunks_dropped), r.rounds,
              r.acks_received, r.acks_dropped,
              static_cast<unsigned long long>(server.stats().acks_dropped));
}

TEST_F(Memq, EveryAckLostGivesNoAnswerAndNoChunkIsSent) {
  fw::LinkServer::Options so;
  so.ack_loss = 1.0;
  fw::LinkServer server(lcm, test::test_cell(), rx, verifier, signer, so);
  link::UploadOptions o = small_chunks();
  o.max_rounds = 3;
  o.ack_timeout = 50ms;
  link::JobUploader up(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, o);
  const link::UploadResult r = up.upload(job_bytes(), 1);
  EXPECT_EQ(r.outcome, link::UploadOutcome::kNoAnswer);
  EXPECT_NE(r.reason.find("begin"), std::string::npos) << r.reason;
  EXPECT_EQ(r.begins_sent, 3u) << "the begin is resent until answered, max_rounds times";
  EXPECT_EQ(r.chunks_sent, 0u) << "no chunk before the begin is answered";
  EXPECT_EQ(r.commits_sent, 0u);
  EXPECT_EQ(r.rounds, 0);
  // The controller did begin it (only its answers were lost) and took each repeat as such.
  EXPECT_EQ(server.stats().begins, 3u);
  EXPECT_EQ(rx.state(), fw::UploadState::kReceiving);
  EXPECT_EQ(rx.received(), 0u);
  EXPECT_EQ(guard.last(), 1u);
}

// An attacker on the link: whenever it sees a begin it sends a chunk of its own upload and a
// forged copy (right upload_id, other bytes, correct CRC) of every chunk, ahead of the real
// ones. Before the begin existed, the first foreign chunk dropped the upload and the forged
// ones spoiled it.
TEST_F(Memq, ForeignAndForgedChunksOnTheLinkDoNotStopTheUpload) {
  fw::LinkServer server(lcm, test::test_cell(), rx, verifier, signer);
  std::vector<Bytes> fakes;
  Bytes wire;
  std::size_t foreign_sent = 0, forged_sent = 0;
  fakes.reserve(4096);
  const BeginWatcher attacker(lcm, [&](const link::BeginView& b) {
    const Bytes& job = job_bytes();
    for (std::uint32_t i = 0; i < b.count; ++i) {
      link::ChunkView c;
      c.cell = b.cell;
      c.index = i;
      c.count = b.count;
      c.chunk_size = b.chunk_size;
      c.total_size = b.total_size;
      c.offset = std::uint64_t{i} * b.chunk_size;
      const std::size_t n = std::min<std::size_t>(b.chunk_size, b.total_size - c.offset);
      fakes.emplace_back(job.begin() + static_cast<long>(c.offset),
                         job.begin() + static_cast<long>(c.offset + n));
      fakes.back()[n / 2] ^= 0x5A;
      c.data = fakes.back();
      c.crc32 = crc32(c.data);
      c.upload_id = b.upload_id ^ 0x1;  // another upload
      link::encode_chunk(c, wire);
      lcm.publish(link::kChunkChannel, wire.data(), static_cast<unsigned>(wire.size()));
      ++foreign_sent;
      c.upload_id = b.upload_id;  // this one, forged
      link::encode_chunk(c, wire);
      lcm.publish(link::kChunkChannel, wire.data(), static_cast<unsigned>(wire.size()));
      ++forged_sent;
    }
  });
  link::JobUploader up(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, small_chunks());
  const link::UploadResult r = up.upload(job_bytes(), 1);
  ASSERT_TRUE(r.accepted()) << r.reason;
  EXPECT_TRUE(holds(job_bytes(), buffer));
  EXPECT_EQ(r.resends, 0u);
  EXPECT_EQ(foreign_sent, r.chunk_count);
  const fw::LinkCounters c = server.counters();
  EXPECT_EQ(c.foreign_chunks, foreign_sent);
  EXPECT_EQ(c.digest_mismatch, forged_sent);
  EXPECT_EQ(c.bad_chunks, forged_sent);
}

TEST_F(Memq, ForgedReplayedAndUnsignedAreRefused) {
  fw::LinkServer server(lcm, test::test_cell(), rx, verifier, signer);
  const KeyPair stranger = generate_key_pair();
  std::uint64_t accepted_id = 0;
  {
    // Another key: the controller does not answer a begin it cannot verify (counted).
    link::UploadOptions o = small_chunks();
    o.max_rounds = 2;
    o.ack_timeout = 50ms;
    link::JobUploader up(lcm, test::test_cell(), stranger.secret_key, controller_key().public_key, o);
    const link::UploadResult r = up.upload(job_bytes(), 5);
    EXPECT_EQ(r.outcome, link::UploadOutcome::kNoAnswer);
    EXPECT_NE(r.reason.find("signature"), std::string::npos) << r.reason;
    EXPECT_EQ(r.begins_sent, 2u);
    EXPECT_EQ(r.acks_received, 0u);
    EXPECT_EQ(r.chunks_sent, 0u);
    EXPECT_FALSE(rx.job().valid());
    EXPECT_EQ(server.stats().acks_sent, 0u);
  }
  {
    link::JobUploader up(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, small_chunks());
    const link::UploadResult a = up.upload(job_bytes(), 5);
    EXPECT_TRUE(a.accepted()) << a.reason;
    accepted_id = a.upload_id;
    rx.release();
    const std::uint64_t acks_before = server.stats().acks_sent;
    link::UploadOptions o = small_chunks();
    o.max_rounds = 2;
    o.ack_timeout = 50ms;
    const link::UploadResult r =
        link::JobUploader(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, o).upload(job_bytes(), 5);  // same sequence again
    // A used-up sequence is not answered (a replay gets nothing, not even a refusal); the
    // host's reason names the possibility.
    EXPECT_EQ(r.outcome, link::UploadOutcome::kNoAnswer);
    EXPECT_NE(r.reason.find("used up"), std::string::npos) << r.reason;
    EXPECT_EQ(r.chunks_sent, 0u) << "an unanswered begin ends the upload before any chunk";
    EXPECT_EQ(server.stats().acks_sent, acks_before);
    EXPECT_EQ(rx.state(), fw::UploadState::kIdle);
  }
  EXPECT_EQ(server.counters().forged, 2u);
  EXPECT_EQ(server.counters().replayed, 2u);  // the begin, twice

  std::vector<fw::CommandCheck> got;
  server.on_command([&](const fw::CommandCheck& c) { got.push_back(c); });
  link::CommandSender unsigned_sender(lcm, test::test_cell(), std::nullopt);
  link::CommandSender sender(lcm, test::test_cell(), host_key().secret_key);
  link::CommandSender forger(lcm, test::test_cell(), stranger.secret_key);
  unsigned_sender.send(CommandKind::kStart, 6);
  unsigned_sender.send(CommandKind::kEstop, 0);
  forger.send(CommandKind::kStart, 7);
  sender.send(CommandKind::kStart, 8);
  sender.send(CommandKind::kPause, 8);  // replayed
  sender.send(CommandKind::kLoad, 9, accepted_id);
  while (server.handle(0) > 0) {
  }
  ASSERT_EQ(got.size(), 6u);
  EXPECT_EQ(got[0].verdict, fw::CommandVerdict::kUnsigned);
  EXPECT_EQ(got[1].verdict, fw::CommandVerdict::kUnverified);
  EXPECT_TRUE(got[1].obey());
  EXPECT_EQ(got[1].command.kind, CommandKind::kEstop);
  EXPECT_EQ(got[2].verdict, fw::CommandVerdict::kForged);
  EXPECT_EQ(got[3].verdict, fw::CommandVerdict::kAccepted);
  EXPECT_EQ(got[3].command.id, 8u);
  EXPECT_EQ(got[4].verdict, fw::CommandVerdict::kReplayed);
  EXPECT_EQ(got[5].verdict, fw::CommandVerdict::kAccepted);
  EXPECT_EQ(got[5].upload_id, accepted_id);
  const fw::LinkCounters c = server.counters();
  EXPECT_EQ(c.unsigned_messages, 2u);
  EXPECT_EQ(c.forged, 3u);  // two begins, one command
  EXPECT_EQ(c.replayed, 3u);  // the begin twice, one command
}

// The begin's upload_id and sequence are on the wire: an attacker who copies them into a begin
// signed with its own key used to get a REJECTED answer to them, which ended the host's upload
// while the controller went on receiving it.
TEST_F(Memq, AForgedBeginWithTheRealIdAndSequenceDoesNotStopTheUpload) {
  fw::LinkServer server(lcm, test::test_cell(), rx, verifier, signer);
  const KeyPair stranger = generate_key_pair();
  std::size_t forged_sent = 0;
  const BeginWatcher attacker(lcm, [&](const link::BeginView& b) {
    if (verify(link::begin_message(test::test_cell(), b.upload_id, b.total_size, b.chunk_size, b.count, b.sequence,
                                   link::table_digest(b.digests)),
               b.signature, stranger.public_key))
      return;  // its own
    const coweld_lcm::job_begin_t forged =
        link::make_begin(test::test_cell(), job_bytes(), b.upload_id, b.chunk_size, b.sequence, stranger.secret_key);
    lcm.publish(link::kBeginChannel, &forged);
    ++forged_sent;
  });
  link::JobUploader up(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, small_chunks());
  const link::UploadResult r = up.upload(job_bytes(), 1);
  ASSERT_TRUE(r.accepted()) << link::to_string(r.outcome) << ": " << r.reason;
  EXPECT_EQ(forged_sent, 1u);
  EXPECT_EQ(server.counters().forged, 1u);
  EXPECT_TRUE(holds(job_bytes(), buffer));
}

// An interrupted upload whose chunks all arrived, resumed; an attacker who sees the resuming
// begin sends a commit with its id and sequence signed with its own key, ahead of the host's.
// Answered REJECTED, it used to end the upload.
TEST_F(Memq, AForgedCommitOfACompleteUploadDoesNotStopTheResume) {
  fw::LinkServer server(lcm, test::test_cell(), rx, verifier, signer);
  const Bytes& job = job_bytes();
  const std::uint64_t id = 0xD00D;
  const auto first = link::make_begin(test::test_cell(), job, id, 4096, 1, host_key().secret_key);
  lcm.publish(link::kBeginChannel, &first);
  publish_chunks(lcm, job, id, 4096);
  while (lcm.handleTimeout(0) > 0) {
  }
  ASSERT_EQ(rx.state(), fw::UploadState::kComplete);

  const KeyPair stranger = generate_key_pair();
  std::size_t forged_sent = 0;
  const BeginWatcher attacker(lcm, [&](const link::BeginView& b) {
    const auto forged = link::make_commit(test::test_cell(), job, b.upload_id, b.sequence, stranger.secret_key);
    lcm.publish(link::kCommitChannel, &forged);
    ++forged_sent;
  });
  link::UploadOptions o = small_chunks();
  o.upload_id = id;
  o.resume = true;
  const link::UploadResult r = link::JobUploader(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, o).upload(job, 2);
  ASSERT_TRUE(r.accepted()) << link::to_string(r.outcome) << ": " << r.reason;
  EXPECT_EQ(forged_sent, 1u);
  EXPECT_EQ(r.chunks_sent, 0u) << "every chunk was held: the begin is answered COMPLETE";
  EXPECT_EQ(server.counters().forged, 1u);
  EXPECT_TRUE(holds(job, buffer));
}

// The controller's side of both, seen on the ack channel: a forged begin and a forged commit
// (the real id and sequence) get no ack at all, genuine ones do.
TEST_F(Memq, ForgedBeginsAndCommitsAreNotAnswered) {
  fw::LinkServer server(lcm, test::test_cell(), rx, verifier, signer);
  AckListener acks;
  lcm.subscribe(link::kAckChannel, &AckListener::on, &acks);
  const KeyPair stranger = generate_key_pair();
  const Bytes& job = job_bytes();
  const auto pump = [&] {
    while (lcm.handleTimeout(0) > 0) {
    }
  };
  auto bad_header = link::make_begin(test::test_cell(), job, 7, 4096, 3, stranger.secret_key);
  bad_header.count += 1;  // refused before its signature was checked, once
  lcm.publish(link::kBeginChannel, &bad_header);
  const auto forged_begin = link::make_begin(test::test_cell(), job, 7, 4096, 3, stranger.secret_key);
  lcm.publish(link::kBeginChannel, &forged_begin);
  pump();
  EXPECT_EQ(acks.acks.size(), 0u);
  EXPECT_EQ(server.counters().forged, 2u);
  EXPECT_EQ(rx.state(), fw::UploadState::kIdle);

  const auto begin = link::make_begin(test::test_cell(), job, 7, 4096, 3, host_key().secret_key);
  lcm.publish(link::kBeginChannel, &begin);
  pump();
  ASSERT_EQ(acks.acks.size(), 1u);
  EXPECT_EQ(acks.acks[0].state, coweld_lcm::job_ack_t::RECEIVING);
  publish_chunks(lcm, job, 7, 4096);
  pump();
  ASSERT_EQ(acks.acks.size(), 2u);  // the COMPLETE notice
  ASSERT_EQ(rx.state(), fw::UploadState::kComplete);
  const auto forged_commit = link::make_commit(test::test_cell(), job, 7, 3, stranger.secret_key);
  lcm.publish(link::kCommitChannel, &forged_commit);
  pump();
  EXPECT_EQ(acks.acks.size(), 2u) << "a forged commit must not be answered";
  EXPECT_EQ(server.counters().forged, 3u);
  EXPECT_EQ(rx.state(), fw::UploadState::kComplete);
  const auto commit = link::make_commit(test::test_cell(), job, 7, 3, host_key().secret_key);
  lcm.publish(link::kCommitChannel, &commit);
  pump();
  ASSERT_EQ(acks.acks.size(), 3u);
  EXPECT_EQ(acks.acks[2].state, coweld_lcm::job_ack_t::ACCEPTED) << acks.acks[2].reason;
}

// The controller loses the upload half way (here: released after the first round). Its begin
// took the upload's sequence, so beginning again with it could only be refused as a replay:
// the uploader stops and says how to go on, and that works.
TEST_F(Memq, AnUploadTheControllerNoLongerHoldsStopsWithAResumeHint) {
  fw::LinkServer server(lcm, test::test_cell(), rx, verifier, signer);
  link::UploadOptions o = small_chunks();
  o.window = 10 * 4096;  // several rounds
  o.upload_id = 0xAB12;
  int rounds_seen = 0;
  o.progress = [&](const link::UploadProgress&) {
    if (++rounds_seen == 1) rx.release();
  };
  const link::UploadResult r = link::JobUploader(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, o)
                                   .upload(job_bytes(), 1);
  EXPECT_EQ(r.outcome, link::UploadOutcome::kNoAnswer) << r.reason;
  EXPECT_NE(r.reason.find("no longer holds upload"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("--resume " + std::to_string(0xAB12)), std::string::npos) << r.reason;
  EXPECT_EQ(r.begins_sent, 1u) << "the used sequence is not sent again";
  EXPECT_EQ(server.counters().replayed, 0u);
  EXPECT_EQ(rounds_seen, 2);

  // What the reason says: run again, resuming (a fresh sequence number).
  o.resume = true;
  o.progress = nullptr;
  const link::UploadResult again = link::JobUploader(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, o)
                                       .upload(job_bytes(), 2);
  ASSERT_TRUE(again.accepted()) << again.reason;
  EXPECT_TRUE(holds(job_bytes(), buffer));
}

// The first begin is lost on its way to the controller, and somebody answers for it the way
// the controller answers a commit it cannot place ("no upload": RECEIVING, count 0, with the
// id and sequence seen on the wire). The host must not take that for the begin's answer (it
// would send chunks nobody assembles and give up); it sends the begin again.
TEST_F(Memq, ANoUploadAnswerIsNotTheBeginsAnswer) {
  std::optional<fw::LinkServer> server;  // deaf to the first begin
  int begins_seen = 0;
  const BeginWatcher impostor(lcm, [&](const link::BeginView& b) {
    if (++begins_seen > 1) return;
    coweld_lcm::job_ack_t a{};
    b.cell.to_wire(a.cell_id);
    a.upload_id = static_cast<std::int64_t>(b.upload_id);
    a.sequence = static_cast<std::int64_t>(b.sequence);
    a.state = coweld_lcm::job_ack_t::RECEIVING;
    a.count = 0;
    a.missing_count = 0;
    a.reason = "no upload";
    lcm.publish(link::kAckChannel, &a);
    server.emplace(lcm, test::test_cell(), rx, verifier, signer);  // hears from the next message on
  });
  const link::UploadResult r = link::JobUploader(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, small_chunks()).upload(job_bytes(), 1);
  ASSERT_TRUE(r.accepted()) << r.reason;
  EXPECT_EQ(r.begins_sent, 2u);
  EXPECT_TRUE(holds(job_bytes(), buffer));
}

// Issue 18 item 4: the controller's answers were not signed, so anybody on the link could
// answer for it. A forger who sees the begin and the commit answers each, ahead of the
// controller, with REJECTED, ACCEPTED and "no upload" for their id and sequence and the real
// request's digest, unsigned and signed with a key of its own. None of it decides or ends the
// upload (a forged REJECTED used to end it, a forged ACCEPTED to decide it); each is counted.
TEST_F(Memq, ForgedAcksNeitherDecideNorEndTheUpload) {
  const KeyPair stranger = generate_key_pair();
  const auto count = static_cast<std::int32_t>((job_bytes().size() + 4095) / 4096);
  std::size_t forged_sent = 0;
  const auto forge = [&](std::span<const std::uint8_t> request, std::uint64_t id, std::uint64_t seq) {
    for (const std::int8_t state : {coweld_lcm::job_ack_t::REJECTED, coweld_lcm::job_ack_t::ACCEPTED}) {
      for (const SecretKey* key : {static_cast<const SecretKey*>(nullptr), &stranger.secret_key}) {
        const Bytes b = encoded_answer(forged_ack(id, seq, count, state, request), key);
        lcm.publish(link::kAckChannel, b.data(), static_cast<unsigned>(b.size()));
        ++forged_sent;
      }
    }
    const Bytes gone = encoded_answer(forged_ack(id, seq, 0, coweld_lcm::job_ack_t::RECEIVING, request), nullptr);
    lcm.publish(link::kAckChannel, gone.data(), static_cast<unsigned>(gone.size()));
    ++forged_sent;
  };
  const ChannelWatcher on_begin(lcm, link::kBeginChannel, [&](std::span<const std::uint8_t> raw) {
    link::BeginView b;
    if (link::decode_begin(raw, b) == link::DecodeStatus::kOk) forge(raw, b.upload_id, b.sequence);
  });
  const ChannelWatcher on_commit(lcm, link::kCommitChannel, [&](std::span<const std::uint8_t> raw) {
    coweld_lcm::job_commit_t c;
    if (c.decode(raw.data(), 0, static_cast<int>(raw.size())) == static_cast<int>(raw.size()))
      forge(raw, static_cast<std::uint64_t>(c.upload_id), static_cast<std::uint64_t>(c.sequence));
  });
  fw::LinkServer server(lcm, test::test_cell(), rx, verifier, signer);  // after the forger: it answers first
  const link::UploadResult r =
      link::JobUploader(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, small_chunks()).upload(job_bytes(), 1);
  ASSERT_TRUE(r.accepted()) << link::to_string(r.outcome) << ": " << r.reason;
  EXPECT_TRUE(holds(job_bytes(), buffer));
  EXPECT_EQ(r.rounds, 1);
  EXPECT_EQ(r.begins_sent, 1u);
  EXPECT_GT(r.answers_forged, 0u);
  EXPECT_EQ(r.answers_forged, forged_sent) << "every forged ack is counted";
  EXPECT_EQ(r.answers_stale, 0u);
}

// The case: no controller at all, and a forger answering the begin and the commit with
// ACCEPTED. `coweld upload` used to print "accepted: true" and exit 0.
TEST_F(Memq, ForgedAcceptedAcksWithNoControllerAreNoAnswer) {
  const KeyPair stranger = generate_key_pair();
  const auto count = static_cast<std::int32_t>((job_bytes().size() + 4095) / 4096);
  const auto accept = [&](std::span<const std::uint8_t> request, std::uint64_t id, std::uint64_t seq) {
    for (const SecretKey* key : {static_cast<const SecretKey*>(nullptr), &stranger.secret_key}) {
      const Bytes b = encoded_answer(forged_ack(id, seq, count, coweld_lcm::job_ack_t::ACCEPTED, request), key);
      lcm.publish(link::kAckChannel, b.data(), static_cast<unsigned>(b.size()));
    }
  };
  const ChannelWatcher on_begin(lcm, link::kBeginChannel, [&](std::span<const std::uint8_t> raw) {
    link::BeginView b;
    if (link::decode_begin(raw, b) == link::DecodeStatus::kOk) accept(raw, b.upload_id, b.sequence);
  });
  const ChannelWatcher on_commit(lcm, link::kCommitChannel, [&](std::span<const std::uint8_t> raw) {
    coweld_lcm::job_commit_t c;
    if (c.decode(raw.data(), 0, static_cast<int>(raw.size())) == static_cast<int>(raw.size()))
      accept(raw, static_cast<std::uint64_t>(c.upload_id), static_cast<std::uint64_t>(c.sequence));
  });
  link::UploadOptions o = small_chunks();
  o.max_rounds = 3;
  o.ack_timeout = 50ms;
  const link::UploadResult r =
      link::JobUploader(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, o).upload(job_bytes(), 1);
  EXPECT_EQ(r.outcome, link::UploadOutcome::kNoAnswer) << r.reason;
  EXPECT_FALSE(r.accepted());
  EXPECT_EQ(r.begins_sent, 3u);
  EXPECT_EQ(r.chunks_sent, 0u) << "a forged answer to the begin sends no chunk";
  EXPECT_EQ(r.answers_forged, 6u);  // two per begin
}

// Genuine acks of an earlier upload of the same id (a resumed upload's, say), captured and
// sent again ahead of the controller's answers to the next upload: they verify, but answer
// other requests (another sequence, another begin's digest), so they are counted, not taken.
TEST_F(Memq, ReplayedGenuineAcksOfAnEarlierUploadAreIgnored) {
  std::vector<Bytes> captured;
  bool replaying = false;
  std::size_t replayed = 0;
  const auto replay = [&](std::span<const std::uint8_t>) {
    if (!replaying) return;
    for (const Bytes& b : captured) {
      lcm.publish(link::kAckChannel, b.data(), static_cast<unsigned>(b.size()));
      ++replayed;
    }
  };
  const ChannelWatcher recorder(lcm, link::kAckChannel, [&](std::span<const std::uint8_t> raw) {
    if (!replaying) captured.emplace_back(raw.begin(), raw.end());
  });
  const ChannelWatcher on_begin(lcm, link::kBeginChannel, replay);
  const ChannelWatcher on_commit(lcm, link::kCommitChannel, replay);
  fw::LinkServer server(lcm, test::test_cell(), rx, verifier, signer);
  link::UploadOptions o = small_chunks();
  o.upload_id = 0xFEED;
  const link::UploadResult first =
      link::JobUploader(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, o).upload(job_bytes(), 1);
  ASSERT_TRUE(first.accepted()) << first.reason;
  ASSERT_EQ(captured.size(), 3u);  // the begin's answer, the COMPLETE notice, ACCEPTED
  for (const Bytes& b : captured) EXPECT_TRUE(link::verify_answer(b, controller_key().public_key));
  rx.release();

  replaying = true;
  const Bytes second = test::make_link_test_job_bytes(150'000, 3);
  const link::UploadResult r =
      link::JobUploader(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, o).upload(second, 2);
  ASSERT_TRUE(r.accepted()) << link::to_string(r.outcome) << ": " << r.reason;
  EXPECT_TRUE(holds(second, buffer));
  EXPECT_GT(replayed, 0u);
  EXPECT_EQ(r.answers_stale, replayed) << "every replayed ack is counted";
  EXPECT_EQ(r.answers_forged, 0u);
}

// Item 2: a genuine begin replayed after its upload was released (its sequence is used up)
// gets no answer at all, only a count; it used to be answered REJECTED ("replay: ...").
TEST_F(Memq, AReplayedGenuineBeginAfterAReleaseIsNotAnswered) {
  Bytes begin_wire;
  const ChannelWatcher tap(lcm, link::kBeginChannel, [&](std::span<const std::uint8_t> raw) {
    if (begin_wire.empty()) begin_wire.assign(raw.begin(), raw.end());
  });
  fw::LinkServer server(lcm, test::test_cell(), rx, verifier, signer);
  const link::UploadResult r =
      link::JobUploader(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, small_chunks()).upload(job_bytes(), 1);
  ASSERT_TRUE(r.accepted()) << r.reason;
  ASSERT_FALSE(begin_wire.empty());
  rx.release();
  AckListener acks;
  lcm.subscribe(link::kAckChannel, &AckListener::on, &acks);
  const std::uint64_t sent = server.stats().acks_sent;
  const std::uint64_t replays = server.counters().replayed;
  lcm.publish(link::kBeginChannel, begin_wire.data(), static_cast<unsigned>(begin_wire.size()));
  while (lcm.handleTimeout(0) > 0) {
  }
  EXPECT_EQ(server.stats().begins, 2u);
  EXPECT_EQ(acks.acks.size(), 0u) << "a replayed begin must not be answered";
  EXPECT_EQ(server.stats().acks_sent, sent);
  EXPECT_EQ(server.counters().replayed, replays + 1);
  EXPECT_EQ(rx.state(), fw::UploadState::kIdle);
}

// The status a host shows is the controller's: an unsigned one, one signed with another key
// (both claiming a newer stamp) and a genuine older one sent again are counted and dropped.
TEST_F(Memq, ForgedUnsignedAndReplayedStatusesAreNotShown) {
  Bytes first;
  const ChannelWatcher tap(lcm, link::kStatusChannel, [&](std::span<const std::uint8_t> raw) {
    if (first.empty()) first.assign(raw.begin(), raw.end());
  });
  fw::LinkServer server(lcm, test::test_cell(), rx, verifier, signer);
  link::StatusListener listener(lcm, test::test_cell(), controller_key().public_key);
  const auto pump = [&] {
    while (lcm.handleTimeout(0) > 0) {
    }
  };
  coweld_lcm::status_t s{};
  s.state_name = "Idle";
  server.publish(s);
  pump();
  ASSERT_TRUE(listener.status().has_value());
  EXPECT_EQ(listener.status()->state_name, "Idle");
  s.state_name = "Weld";
  server.publish(s);
  pump();
  EXPECT_EQ(listener.status()->state_name, "Weld");
  EXPECT_EQ(static_cast<std::uint64_t>(listener.status()->boot_id), signer.boot_id());
  EXPECT_EQ(listener.status()->answer_sequence, 2);

  const KeyPair stranger = generate_key_pair();
  coweld_lcm::status_t f = s;
  f.state_name = "Done";
  f.answer_sequence = 1000;
  const Bytes unsigned_status = encoded_answer(f, nullptr);
  const Bytes stranger_status = encoded_answer(f, &stranger.secret_key);
  lcm.publish(link::kStatusChannel, unsigned_status.data(), static_cast<unsigned>(unsigned_status.size()));
  lcm.publish(link::kStatusChannel, stranger_status.data(), static_cast<unsigned>(stranger_status.size()));
  lcm.publish(link::kStatusChannel, first.data(), static_cast<unsigned>(first.size()));  // genuine "Idle", older
  EXPECT_FALSE(listener.wait(0.1).has_value()) << "none of them is a status of the controller's";
  EXPECT_EQ(listener.status()->state_name, "Weld");
  EXPECT_EQ(listener.forged(), 2u);
  EXPECT_EQ(listener.stale(), 1u);
  EXPECT_TRUE(link::verify_answer(first, controller_key().public_key));
}

// A host that has seen nothing yet (a fresh `coweld status`) cannot tell a replayed genuine
// status of the controller's current start from a new one: both verify, and the replay is the
// first it sees. So it asks (status_request_t with a fresh nonce) and takes only the status
// that carries its nonce back; a replayer that answers every request with a captured status,
// ahead of the controller, is not taken.
TEST_F(Memq, AStatusRequestTakesOnlyTheStatusThatCarriesItsNonce) {
  std::optional<fw::LinkServer> server;
  server.emplace(lcm, test::test_cell(), rx, verifier, signer);
  Bytes captured;
  {
    const ChannelWatcher tap(lcm, link::kStatusChannel, [&](std::span<const std::uint8_t> raw) {
      if (captured.empty()) captured.assign(raw.begin(), raw.end());
    });
    coweld_lcm::status_t weld{};
    weld.state_name = "Weld";
    server->publish(weld);
    while (lcm.handleTimeout(0) > 0) {
    }
  }
  ASSERT_TRUE(link::verify_answer(captured, controller_key().public_key));
  server.reset();
  std::size_t replayed = 0;
  const ChannelWatcher replayer(lcm, link::kStatusRequestChannel, [&](std::span<const std::uint8_t>) {
    lcm.publish(link::kStatusChannel, captured.data(), static_cast<unsigned>(captured.size()));
    ++replayed;
  });
  server.emplace(lcm, test::test_cell(), rx, verifier, signer);  // the same start of the controller, later

  // Nobody answers requests yet: the replayed status is not the answer.
  {
    link::StatusListener fresh(lcm, test::test_cell(), controller_key().public_key);
    EXPECT_FALSE(fresh.request(0.3).has_value());
    EXPECT_GT(replayed, 0u);
    ASSERT_TRUE(fresh.status().has_value()) << "it verified and was the newest this listener saw";
    EXPECT_EQ(fresh.status()->state_name, "Weld");
  }
  // The controller answers (as the comms thread does: a status with the request's nonce).
  std::uint64_t asked = 0;
  server->on_status_request([&](std::uint64_t nonce) {
    asked = nonce;
    coweld_lcm::status_t done{};
    done.state_name = "Done";
    done.request_nonce = static_cast<std::int64_t>(nonce);
    server->publish(done);
  });
  link::StatusListener fresh(lcm, test::test_cell(), controller_key().public_key);
  const auto got = fresh.request(1.0);
  ASSERT_TRUE(got.has_value());
  EXPECT_NE(asked, 0u);
  EXPECT_EQ(static_cast<std::uint64_t>(got->request_nonce), asked);
  EXPECT_EQ(got->state_name, "Done");
}

TEST_F(Memq, TruncatedAndBadMessagesAreCountedAndIgnored) {
  fw::LinkServer server(lcm, test::test_cell(), rx, verifier, signer);
  const Bytes& job = job_bytes();
  link::ChunkView c;
  c.cell = test::test_cell();
  c.upload_id = 1;
  c.count = static_cast<std::uint32_t>((job.size() + 4095) / 4096);
  c.chunk_size = 4096;
  c.total_size = job.size();
  c.data = std::span(job).first(4096);
  c.crc32 = crc32(c.data);
  Bytes wire;
  link::encode_chunk(c, wire);
  lcm.publish(link::kChunkChannel, wire.data(), 40);                       // truncated header
  lcm.publish(link::kChunkChannel, wire.data(), static_cast<unsigned>(wire.size() - 7));  // data
  const auto commit = link::make_commit(test::test_cell(), job, 1, 1, host_key().secret_key);
  Bytes cw(static_cast<std::size_t>(commit.getEncodedSize()));
  commit.encode(cw.data(), 0, static_cast<int>(cw.size()));
  lcm.publish(link::kCommitChannel, cw.data(), 30);
  const auto cmd = link::make_command(test::test_cell(), CommandKind::kStart, 2, 0, &host_key().secret_key);
  Bytes mw(static_cast<std::size_t>(cmd.getEncodedSize()));
  cmd.encode(mw.data(), 0, static_cast<int>(mw.size()));
  lcm.publish(link::kCommandChannel, mw.data(), static_cast<unsigned>(mw.size() - 1));
  const auto begin = link::make_begin(test::test_cell(), job, 1, 4096, 1, host_key().secret_key);
  Bytes bw(static_cast<std::size_t>(begin.getEncodedSize()));
  begin.encode(bw.data(), 0, static_cast<int>(bw.size()));
  lcm.publish(link::kBeginChannel, bw.data(), static_cast<unsigned>(bw.size() - 1));
  c.crc32 ^= 1;  // whole, but wrong CRC, and no begin for it: ignored as foreign
  link::encode_chunk(c, wire);
  lcm.publish(link::kChunkChannel, wire.data(), static_cast<unsigned>(wire.size()));
  while (server.handle(0) > 0) {
  }
  EXPECT_EQ(server.counters().truncated, 5u);
  EXPECT_EQ(server.counters().foreign_chunks, 1u);
  EXPECT_EQ(server.counters().bad_chunks, 0u);
  EXPECT_EQ(rx.state(), fw::UploadState::kIdle);
  EXPECT_EQ(guard.last(), 0u);
}

TEST_F(Memq, InterruptedUploadResumesWithOnlyTheMissingChunks) {
  fw::LinkServer server(lcm, test::test_cell(), rx, verifier, signer);
  // A host that died half way: its begin (sequence 1) and every other chunk.
  const Bytes& job = job_bytes();
  const std::uint64_t id = 0xC0FFEE;
  const coweld_lcm::job_begin_t begin = link::make_begin(test::test_cell(), job, id, 4096, 1, host_key().secret_key);
  lcm.publish(link::kBeginChannel, &begin);
  const std::size_t count = (job.size() + 4095) / 4096;
  publish_chunks(lcm, job, id, 4096, 0, 2);
  while (lcm.handleTimeout(0) > 0) {
  }
  ASSERT_EQ(rx.state(), fw::UploadState::kReceiving);
  const std::size_t missing = rx.chunk_count() - rx.received();
  ASSERT_EQ(missing, count / 2);

  // Resumed with a fresh sequence number (what `coweld upload --resume` does).
  link::UploadOptions o = small_chunks();
  o.upload_id = id;
  o.resume = true;
  const link::UploadResult second = link::JobUploader(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, o)
                                        .upload(job, 2);
  ASSERT_TRUE(second.accepted()) << second.reason;
  EXPECT_EQ(second.chunks_sent, missing);
  EXPECT_EQ(second.begins_sent, 1u);
  EXPECT_TRUE(holds(job, buffer));
  EXPECT_EQ(rx.counters().duplicate_chunks, 0u);
  EXPECT_EQ(guard.last(), 2u);
}

TEST_F(Memq, SecondUploadGoesToTheOtherBufferAndLeavesTheAcceptedJobAlone) {
  Bytes buffer2(1 << 20);
  fw::JobReceiver rx2(buffer2, host_key().public_key, guard);
  fw::LinkServer server(lcm, test::test_cell(), rx, verifier, signer);
  // What the comms thread would do: once a job is staged, receive into the other buffer.
  server.on_accept([&](fw::JobReceiver& r, char*, std::size_t) {
    server.set_receiver(&r == &rx ? rx2 : rx);
    return true;
  });
  link::JobUploader up(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, small_chunks());
  const link::UploadResult a = up.upload(job_bytes(), 1);
  ASSERT_TRUE(a.accepted()) << a.reason;
  const Bytes second = test::make_link_test_job_bytes(150'000, 3);
  const link::UploadResult b = up.upload(second, 2);
  ASSERT_TRUE(b.accepted()) << b.reason;
  EXPECT_TRUE(holds(job_bytes(), buffer));
  EXPECT_TRUE(holds(second, buffer2));
  EXPECT_TRUE(rx.job().valid());
  EXPECT_TRUE(rx2.job().valid());

  // The first upload's commit repeated (its ack lost) after the switch: the same verdict.
  AckListener acks;
  lcm.subscribe(link::kAckChannel, &AckListener::on, &acks);
  const auto commit = link::make_commit(test::test_cell(), second, b.upload_id, 2, host_key().secret_key);
  lcm.publish(link::kCommitChannel, &commit);
  while (lcm.handleTimeout(0) > 0) {
  }
  ASSERT_EQ(acks.acks.size(), 1u);
  EXPECT_EQ(acks.acks[0].state, coweld_lcm::job_ack_t::ACCEPTED);

  // Both buffers hold accepted jobs now (rx is current again): a third upload is refused
  // as busy and touches neither.
  const Bytes third = test::make_link_test_job_bytes(100'000, 4);
  const link::UploadResult c = up.upload(third, 3);
  EXPECT_EQ(c.outcome, link::UploadOutcome::kRejected);
  EXPECT_NE(c.reason.find("busy"), std::string::npos) << c.reason;
  EXPECT_TRUE(holds(job_bytes(), buffer));
  EXPECT_TRUE(holds(second, buffer2));
}

TEST(LinkMessages, StatusAndTelemetryRoundTrip) {
  ControllerStatus s;
  s.cycle = 1234;
  s.t = 6.17;
  s.state = State::kFault;
  s.fault = make_fault(FaultKind::kFollowingError, 1200, 1, 2, kNoIndex, 0.03, 0.02);
  s.last_command_id = 77;
  s.last_command = CommandKind::kStart;
  s.last_result = CommandResult::kAccepted;
  s.active_slot = 1;
  s.overruns = 3;
  fw::LinkCounters lc;
  lc.forged = 2;
  lc.truncated = 5;
  lc.foreign_chunks = 4;
  lc.digest_mismatch = 1;
  coweld_lcm::status_t m;
  fw::to_lcm(s, lc, m);
  Bytes w(static_cast<std::size_t>(m.getEncodedSize()));
  ASSERT_EQ(m.encode(w.data(), 0, static_cast<int>(w.size())), static_cast<int>(w.size()));
  coweld_lcm::status_t d;
  ASSERT_EQ(d.decode(w.data(), 0, static_cast<int>(w.size())), static_cast<int>(w.size()));
  EXPECT_EQ(d.cycle, 1234);
  EXPECT_EQ(d.state_name, coweld::to_string(State::kFault));
  EXPECT_EQ(d.fault_kind, static_cast<std::int8_t>(FaultKind::kFollowingError));
  EXPECT_EQ(d.fault_robot, 1);
  EXPECT_EQ(d.fault_axis, 2);
  EXPECT_EQ(d.fault_sensor, -1);
  EXPECT_NE(d.fault_text.find("following error"), std::string::npos) << d.fault_text;
  EXPECT_NE(d.fault_text.find("robot2"), std::string::npos) << d.fault_text;
  EXPECT_EQ(d.last_command_id, 77);
  EXPECT_EQ(d.last_result, coweld_lcm::status_t::RESULT_ACCEPTED);
  EXPECT_EQ(d.active_slot, 1);
  EXPECT_EQ(d.overruns, 3);
  EXPECT_EQ(d.link_forged, 2);
  EXPECT_EQ(d.link_truncated, 5);
  EXPECT_EQ(d.link_foreign_chunks, 4);
  EXPECT_EQ(d.link_digest_mismatch, 1);
  s.active_slot = 0xFF;
  s.fault = {};
  fw::to_lcm(s, lc, m);
  EXPECT_EQ(m.active_slot, -1);
  EXPECT_TRUE(m.fault_text.empty());

  TelemetrySample t;
  t.cycle = 9;
  t.robot_count = 3;
  t.transfer_count = 2;
  for (int i = 0; i < 3; ++i)
    for (int a = 0; a < 6; ++a) {
      t.q[i][a] = i + 0.1 * a;
      t.wrench[i][a] = -i - 0.01 * a;
    }
  t.external_error = {1, 2, 3, 4, 5, 6};
  coweld_lcm::telemetry_t tm;
  fw::to_lcm(t, 10, tm);
  Bytes tw(static_cast<std::size_t>(tm.getEncodedSize()));
  ASSERT_EQ(tm.encode(tw.data(), 0, static_cast<int>(tw.size())), static_cast<int>(tw.size()));
  coweld_lcm::telemetry_t td;
  ASSERT_EQ(td.decode(tw.data(), 0, static_cast<int>(tw.size())), static_cast<int>(tw.size()));
  ASSERT_EQ(td.robot_count, 3);
  ASSERT_EQ(td.q.size(), 3u);
  EXPECT_EQ(td.decimation, 10);
  EXPECT_DOUBLE_EQ(td.q[2][5], 2.5);
  EXPECT_DOUBLE_EQ(td.wrench[1][3], -1.03);
  EXPECT_DOUBLE_EQ(td.external_error[5], 6.0);
}

// ------------------------------------------------------------------------------------------
// udpm, in a private network namespace (never in the default one)

constexpr int kSkip = 77;
constexpr const char* kUdpmUrl = "udpm://239.255.76.67:7667?ttl=0";

int udpm_child() {
  if (::unshare(CLONE_NEWNET) != 0) {
    std::perror("unshare(CLONE_NEWNET)");
    return kSkip;
  }
  // From here on this process is alone in a fresh namespace: multicast stays on its lo.
  if (std::system("ip link set lo up && ip route add 224.0.0.0/4 dev lo") != 0) return kSkip;
  lcm::LCM host(kUdpmUrl);
  lcm::LCM controller(kUdpmUrl);
  if (!host.good() || !controller.good()) {
    std::fprintf(stderr, "udpm: LCM not good in the namespace\n");
    return kSkip;
  }
  ReplayGuard guard;
  Bytes buffer(1 << 20);
  fw::JobReceiver rx(buffer, host_key().public_key, guard);
  fw::CommandVerifier verifier(host_key().public_key, guard);
  fw::AnswerSigner signer(controller_key().secret_key, 0xB007);
  fw::LinkServer::Options so;
  so.chunk_loss = 0.05;
  so.ack_loss = 0.2;
  fw::LinkServer server(controller, test::test_cell(), rx, verifier, signer, so);
  std::atomic<bool> stop{false};
  std::thread comms([&] {
    while (!stop.load()) server.handle(20);
  });
  link::UploadOptions o;
  o.chunk_size = 4096;
  o.window = 64 * 1024;  // well inside a stock UDP receive buffer
  o.ack_timeout = 500ms;
  o.max_rounds = 20;
  o.chunk_loss = 0.1;
  o.loss_seed = 3;
  link::JobUploader up(host, test::test_cell(), host_key().secret_key, controller_key().public_key, o);
  const link::UploadResult r = up.upload(job_bytes(), 1);
  stop = true;
  comms.join();
  if (!r.accepted()) {
    std::fprintf(stderr, "udpm: upload %s: %s\n", link::to_string(r.outcome), r.reason.c_str());
    return 1;
  }
  if (!std::equal(job_bytes().begin(), job_bytes().end(), buffer.begin())) {
    std::fprintf(stderr, "udpm: bytes differ\n");
    return 2;
  }
  if (r.chunks_dropped == 0 || r.resends == 0) {
    std::fprintf(stderr, "udpm: the injected loss did not happen\n");
    return 3;
  }
  std::printf("udpm: %zu bytes, %zu chunks, %zu sent, %zu dropped by the host, %llu by the "
              "controller, %d rounds, %.3f s\n",
              r.bytes, r.chunk_count, r.chunks_sent, r.chunks_dropped,
              static_cast<unsigned long long>(server.stats().chunks_dropped), r.rounds, r.seconds);
  return 0;
}

TEST(Udpm, UploadInAPrivateNetworkNamespace) {
  (void)job_bytes();  // build the job before forking
  (void)host_key();
  (void)controller_key();
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const int code = udpm_child();
    std::fflush(nullptr);
    ::_exit(code);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "child died, status " << status;
  if (WEXITSTATUS(status) == kSkip) GTEST_SKIP() << "cannot make a private network namespace";
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

// The controller refuses a job that passed the link's checks (e.g. for another cell): the host
// hears REJECTED with the controller's reason, and the receiver is free for the next upload.
TEST_F(Memq, AJobTheControllerRefusesIsRejectedWithItsReason) {
  ASSERT_TRUE(lcm.good());
  fw::LinkServer server(lcm, test::test_cell(), rx, verifier, signer);
  server.on_accept([&](fw::JobReceiver&, char* why, std::size_t n) {
    std::snprintf(why, n, "job robot 2 is 'robot9', the controller's is 'robot2'");
    return false;
  });
  link::JobUploader up(lcm, test::test_cell(), host_key().secret_key, controller_key().public_key, small_chunks());
  const link::UploadResult r = up.upload(job_bytes(), 1);
  EXPECT_FALSE(r.accepted());
  EXPECT_NE(r.reason.find("robot9"), std::string::npos) << r.reason;
  EXPECT_FALSE(rx.holding());
}

}  // namespace
}  // namespace coweld
