// The controller's end of an upload without LCM: the signed begin (forged, replayed, busy,
// header checks, restart and resume), chunks in any order and repeated, chunks of other uploads
// interleaved, forged chunks with a correct CRC, every kind of bad chunk, the commit checks in
// order (size, CRC, signature, sequence, JobView), holding an accepted job while another upload
// runs, and command verification. The receiver's calls are checked to be allocation-free.
#include "support/alloc_counter.hpp"
#include "common/rt/crc32.hpp"
#include "common/link/link_protocol.hpp"
#include "common/link/signing.hpp"
#include "firmware/link/command_verifier.hpp"
#include "firmware/link/job_receiver.hpp"
#include "host/link/signed_messages.hpp"
#include "support/link_test_job.hpp"
#include "support/test_cell.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace coweld::fw {
namespace {

using Bytes = std::vector<std::uint8_t>;

struct Keys {
  KeyPair host = generate_key_pair();
  KeyPair other = generate_key_pair();
};
const Keys& keys() {
  static const Keys k;
  return k;
}

const Bytes& small_job() {
  static const Bytes b = test::make_link_test_job_bytes(40'000);
  return b;
}

// The chunks the host would send.
std::vector<link::ChunkView> chunks_of(std::span<const std::uint8_t> job, std::uint64_t id,
                                       std::size_t size) {
  std::vector<link::ChunkView> out;
  const std::size_t n = (job.size() + size - 1) / size;
  for (std::size_t i = 0; i < n; ++i) {
    link::ChunkView c;
    c.upload_id = id;
    c.index = static_cast<std::uint32_t>(i);
    c.count = static_cast<std::uint32_t>(n);
    c.chunk_size = static_cast<std::uint32_t>(size);
    c.total_size = job.size();
    c.offset = i * size;
    c.data = job.subspan(c.offset, std::min(size, job.size() - c.offset));
    c.crc32 = crc32(c.data);
    out.push_back(c);
  }
  return out;
}

// The begin the host would send (the message owns the digest table the view points into).
struct Begin {
  coweld_lcm::job_begin_t msg;
  [[nodiscard]] link::BeginView view() const {
    link::BeginView v;
    v.cell = link::CellId::from_wire(msg.cell_id);
    v.upload_id = static_cast<std::uint64_t>(msg.upload_id);
    v.total_size = static_cast<std::uint64_t>(msg.total_size);
    v.chunk_size = static_cast<std::uint32_t>(msg.chunk_size);
    v.count = static_cast<std::uint32_t>(msg.count);
    v.sequence = static_cast<std::uint64_t>(msg.sequence);
    std::memcpy(v.signature.data(), msg.signature, v.signature.size());
    v.digests = msg.digests;
    return v;
  }
};
Begin begin_of(std::span<const std::uint8_t> job, std::uint64_t id, std::size_t size,
               std::uint64_t seq, const SecretKey& key) {
  return Begin{link::make_begin(test::test_cell(), job, id, size, seq, key)};
}

CommitView commit_of(std::span<const std::uint8_t> job, std::uint64_t id, std::uint64_t seq,
                     const SecretKey& key) {
  return to_commit_view(link::make_commit(test::test_cell(), job, id, seq, key));
}

std::string reason(const UploadAck& a) { return a.what(); }

// `b` signed again after its fields were changed (a begin the host really sent).
void resign(Begin& b, const SecretKey& key) {
  const link::BeginView v = b.view();
  const Signature s = sign(link::begin_message(v.cell, v.upload_id, v.total_size, v.chunk_size, v.count,
                                               v.sequence, link::table_digest(v.digests)),
                           key);
  std::memcpy(b.msg.signature, s.data(), s.size());
}

// What an ack holds before a call that must not answer: compared field by field after it.
UploadAck sentinel() {
  UploadAck a;
  a.upload_id = 0x5E5E;
  a.sequence = 0xBEEF;
  a.state = UploadState::kAccepted;
  std::snprintf(a.reason.data(), a.reason.size(), "untouched");
  return a;
}
bool untouched(const UploadAck& a) {
  return a.upload_id == 0x5E5E && a.sequence == 0xBEEF && a.state == UploadState::kAccepted &&
         std::string(a.what()) == "untouched";
}

struct Fixture : ::testing::Test {
  Bytes buffer = Bytes(1 << 20);
  ReplayGuard guard;
  JobReceiver rx{buffer, keys().host.public_key, guard};
  UploadAck ack;

  void send_all(const std::vector<link::ChunkView>& cs) {
    for (const auto& c : cs) (void)rx.on_chunk(c);
  }
  BeginStatus begin(std::span<const std::uint8_t> job, std::uint64_t id, std::size_t size,
                    std::uint64_t seq) {
    return rx.on_begin(begin_of(job, id, size, seq, keys().host.secret_key).view(), ack);
  }
};

TEST_F(Fixture, InOrderUploadIsAcceptedAndBytesAreIdentical) {
  const Bytes& job = small_job();
  const auto cs = chunks_of(job, 42, 4096);
  ASSERT_EQ(begin(job, 42, 4096, 1), BeginStatus::kStarted) << reason(ack);
  // The begin's answer: receiving, every chunk missing, this begin's sequence.
  EXPECT_EQ(ack.state, UploadState::kReceiving);
  EXPECT_EQ(ack.upload_id, 42u);
  EXPECT_EQ(ack.sequence, 1u);
  EXPECT_EQ(ack.count, cs.size());
  EXPECT_EQ(ack.received, 0u);
  EXPECT_EQ(ack.missing_total, cs.size());
  ASSERT_EQ(ack.missing_count, cs.size());
  for (std::size_t i = 0; i < cs.size(); ++i) EXPECT_EQ(ack.missing[i], i);
  EXPECT_EQ(guard.last(), 1u) << "the begin takes the sequence";
  for (std::size_t i = 0; i < cs.size(); ++i)
    EXPECT_EQ(rx.on_chunk(cs[i]), i + 1 < cs.size() ? ChunkStatus::kStored : ChunkStatus::kCompleted);
  EXPECT_EQ(rx.state(), UploadState::kComplete);
  rx.on_commit(commit_of(job, 42, 1, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::kAccepted) << reason(ack);
  EXPECT_EQ(ack.sequence, 1u);
  EXPECT_EQ(ack.received, cs.size());
  ASSERT_TRUE(rx.job().valid());
  EXPECT_TRUE(std::equal(job.begin(), job.end(), rx.job().bytes().begin(), rx.job().bytes().end()));
  EXPECT_EQ(rx.job().robot_count(), 3u);
  EXPECT_EQ(guard.last(), 1u);
}

TEST_F(Fixture, ShuffledAndRepeatedChunksAreIdempotent) {
  const Bytes& job = small_job();
  auto cs = chunks_of(job, 7, 1000);
  ASSERT_EQ(begin(job, 7, 1000, 1), BeginStatus::kStarted) << reason(ack);
  std::vector<link::ChunkView> sent = cs;
  sent.insert(sent.end(), cs.begin(), cs.begin() + 10);  // repeats
  std::mt19937 rng(3);
  std::shuffle(sent.begin(), sent.end(), rng);
  send_all(sent);
  EXPECT_EQ(rx.counters().duplicate_chunks, 10u);
  EXPECT_EQ(rx.received(), cs.size());
  rx.on_commit(commit_of(job, 7, 1, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::kAccepted) << reason(ack);
  EXPECT_TRUE(std::equal(job.begin(), job.end(), buffer.begin()));
  // Late repeats after the verdict change nothing.
  EXPECT_EQ(rx.on_chunk(cs[3]), ChunkStatus::kDuplicate);
  EXPECT_EQ(rx.state(), UploadState::kAccepted);
}

TEST_F(Fixture, CommitBeforeTheLastChunkListsWhatIsMissing) {
  const Bytes& job = small_job();
  const auto cs = chunks_of(job, 9, 50);  // ~800 chunks: more missing than one ack lists
  ASSERT_EQ(begin(job, 9, 50, 5), BeginStatus::kStarted) << reason(ack);
  EXPECT_EQ(ack.missing_total, cs.size());
  EXPECT_EQ(ack.missing_count, link::kAckMaxMissing);
  std::vector<std::uint32_t> expected;
  for (std::size_t i = 0; i < cs.size(); ++i) {
    if (i % 3 == 1 || (i > 64 && i < 128)) {
      expected.push_back(static_cast<std::uint32_t>(i));
      continue;
    }
    (void)rx.on_chunk(cs[i]);
  }
  ASSERT_GT(expected.size(), link::kAckMaxMissing);
  const CommitView commit = commit_of(job, 9, 5, keys().host.secret_key);
  rx.on_commit(commit, ack);
  EXPECT_EQ(ack.state, UploadState::kReceiving);
  EXPECT_EQ(ack.missing_total, expected.size());
  const std::size_t listed = std::min(expected.size(), link::kAckMaxMissing);
  ASSERT_EQ(ack.missing_count, listed);
  for (std::size_t i = 0; i < listed; ++i) EXPECT_EQ(ack.missing[i], expected[i]) << i;
  EXPECT_EQ(guard.last(), 5u) << "the begin took the sequence, the commit takes none";
  // Resend the missing ones, commit again with the same sequence: accepted.
  for (std::uint32_t i : expected) (void)rx.on_chunk(cs[i]);
  rx.on_commit(commit, ack);
  EXPECT_EQ(ack.state, UploadState::kAccepted) << reason(ack);
  // The same commit again (its ack was lost) gets the same verdict, not a replay.
  rx.on_commit(commit, ack);
  EXPECT_EQ(ack.state, UploadState::kAccepted) << reason(ack);
  EXPECT_EQ(rx.counters().replayed, 0u);
}

TEST_F(Fixture, BadChunksAreRefusedAndNamed) {
  const Bytes& job = small_job();
  const auto cs = chunks_of(job, 11, 4096);
  ASSERT_EQ(begin(job, 11, 4096, 1), BeginStatus::kStarted) << reason(ack);
  (void)rx.on_chunk(cs[0]);
  Bytes copy(cs[3].data.begin(), cs[3].data.end());
  copy[17] ^= 0x40;
  struct Case {
    const char* name;
    link::ChunkView c;
    const char* expect;
  };
  std::vector<Case> cases;
  {
    link::ChunkView c = cs[3];
    c.data = copy;
    cases.push_back({"CRC", c, "chunk 3: CRC-32"});
  }
  {
    link::ChunkView c = cs[3];
    c.data = c.data.first(c.data.size() - 1);
    c.crc32 = crc32(c.data);
    cases.push_back({"truncated", c, "chunk 3: truncated"});
  }
  Bytes longer(cs.back().data.begin(), cs.back().data.end());
  longer.push_back(0);
  {
    link::ChunkView c = cs.back();
    c.data = longer;
    c.crc32 = crc32(c.data);
    cases.push_back({"oversized", c, "oversized"});
  }
  {
    link::ChunkView c = cs[3];
    c.offset += 1;
    cases.push_back({"offset", c, "chunk 3: offset"});
  }
  {
    link::ChunkView c = cs[3];
    c.index = c.count;
    cases.push_back({"index", c, "index beyond"});
  }
  {
    link::ChunkView c = cs[3];
    c.count += 1;
    cases.push_back({"count", c, "count"});
  }
  {
    link::ChunkView c = cs[3];
    c.chunk_size = static_cast<std::uint32_t>(link::kMaxChunkSize + 1);
    cases.push_back({"chunk size", c, "chunk size"});
  }
  {
    link::ChunkView c = cs[3];
    c.total_size = buffer.size() + 1;
    cases.push_back({"too big", c, "does not fit the job buffer"});
  }
  std::uint64_t bad = 0;
  for (const Case& k : cases) {
    EXPECT_EQ(rx.on_chunk(k.c), ChunkStatus::kRefused) << k.name;
    EXPECT_NE(std::string(rx.last_problem()).find(k.expect), std::string::npos)
        << k.name << ": " << rx.last_problem();
    EXPECT_EQ(rx.counters().bad_chunks, ++bad) << k.name;
    EXPECT_EQ(rx.upload_id(), 11u) << k.name << ": a bad chunk must not restart the upload";
    EXPECT_EQ(rx.received(), 1u) << k.name;
  }
  // A chunk of the same upload whose header contradicts the first one's.
  {
    const Bytes other = test::make_link_test_job_bytes(50'000, 2);
    const auto os = chunks_of(other, 11, 4096);
    EXPECT_EQ(rx.on_chunk(os[2]), ChunkStatus::kRefused);
    EXPECT_NE(std::string(rx.last_problem()).find("differs"), std::string::npos)
        << rx.last_problem();
  }
  // The refused chunk is still missing. What it said is not in the answer to the commit:
  // chunks are unsigned, anybody may send one (the counters say what was refused).
  EXPECT_TRUE(rx.on_commit(commit_of(job, 11, 1, keys().host.secret_key), ack));
  EXPECT_EQ(ack.state, UploadState::kReceiving);
  EXPECT_EQ(ack.missing[0], 1u);
  EXPECT_EQ(reason(ack), "");
}

// Nothing unverified (bad and forged chunks, forged begins) nor a verified begin's refusal
// changes the reason text of the upload's own acks.
TEST_F(Fixture, UnverifiedInputNeverChangesTheUploadsReason) {
  const Bytes& job = small_job();
  const auto cs = chunks_of(job, 21, 4096);
  ASSERT_EQ(begin(job, 21, 4096, 3), BeginStatus::kStarted);
  (void)rx.on_chunk(cs[0]);
  link::ChunkView bad = cs[1];
  bad.crc32 ^= 1;
  EXPECT_EQ(rx.on_chunk(bad), ChunkStatus::kRefused);
  Bytes fake(cs[2].data.begin(), cs[2].data.end());
  fake[9] ^= 1;
  link::ChunkView forged = cs[2];
  forged.data = fake;
  forged.crc32 = crc32(fake);
  EXPECT_EQ(rx.on_chunk(forged), ChunkStatus::kRefused);
  EXPECT_EQ(rx.on_begin(begin_of(job, 21, 4096, 4, keys().other.secret_key).view(), ack),
            BeginStatus::kForged);
  EXPECT_EQ(begin(job, 22, 4096, 2), BeginStatus::kReplayed);  // verified: answered with why
  EXPECT_NE(reason(ack).find("replay"), std::string::npos) << reason(ack);
  EXPECT_NE(std::string(rx.last_problem()), "");
  rx.make_ack(ack);
  EXPECT_EQ(ack.state, UploadState::kReceiving);
  EXPECT_EQ(reason(ack), "");
  EXPECT_TRUE(rx.on_commit(commit_of(job, 21, 3, keys().host.secret_key), ack));
  EXPECT_EQ(ack.state, UploadState::kReceiving);
  EXPECT_EQ(ack.received, 1u);
  EXPECT_EQ(reason(ack), "");
  EXPECT_EQ(begin(job, 21, 4096, 3), BeginStatus::kRepeated);
  EXPECT_EQ(reason(ack), "");
}

TEST_F(Fixture, ANewBeginWhileReceivingRestarts) {
  const Bytes& job = small_job();
  const auto a = chunks_of(job, 1, 4096);
  ASSERT_EQ(begin(job, 1, 4096, 1), BeginStatus::kStarted);
  for (std::size_t i = 0; i < a.size() / 2; ++i) (void)rx.on_chunk(a[i]);
  ASSERT_EQ(rx.received(), a.size() / 2);
  // The host started over (another id, another chunk size, a fresh sequence).
  const auto b = chunks_of(job, 2, 8192);
  ASSERT_EQ(begin(job, 2, 8192, 2), BeginStatus::kStarted) << reason(ack);
  EXPECT_EQ(rx.upload_id(), 2u);
  EXPECT_EQ(rx.received(), 0u);
  EXPECT_EQ(ack.missing_total, b.size());
  // The dropped upload's chunks are foreign now.
  for (std::size_t i = a.size() / 2; i < a.size(); ++i)
    EXPECT_EQ(rx.on_chunk(a[i]), ChunkStatus::kForeign);
  EXPECT_EQ(rx.counters().foreign_chunks, a.size() - a.size() / 2);
  send_all(b);
  EXPECT_EQ(rx.state(), UploadState::kComplete);
  rx.on_commit(commit_of(job, 1, 1, keys().host.secret_key), ack);  // the dropped upload
  EXPECT_EQ(ack.state, UploadState::kIdle);
  EXPECT_EQ(ack.count, 0u);
  EXPECT_NE(reason(ack).find("no upload"), std::string::npos) << reason(ack);
  rx.on_commit(commit_of(job, 2, 2, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::kAccepted) << reason(ack);
}

TEST_F(Fixture, AChunkWithoutABeginIsIgnored) {
  const Bytes& job = small_job();
  const auto cs = chunks_of(job, 5, 4096);
  EXPECT_EQ(rx.on_chunk(cs[0]), ChunkStatus::kForeign);
  EXPECT_EQ(rx.on_chunk(cs[1]), ChunkStatus::kForeign);
  EXPECT_EQ(rx.state(), UploadState::kIdle);
  EXPECT_EQ(rx.counters().foreign_chunks, 2u);
  EXPECT_EQ(rx.counters().bad_chunks, 0u);
  EXPECT_TRUE(std::all_of(buffer.begin(), buffer.end(), [](std::uint8_t v) { return v == 0; }))
      << "a chunk nobody began must not be written";
  rx.on_commit(commit_of(job, 5, 1, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::kIdle);
  EXPECT_EQ(guard.last(), 0u);
}

// Hole 1 of the unauthenticated upload: a chunk of another upload_id used to drop the upload.
TEST_F(Fixture, ForeignChunksInterleavedNeverDisturbTheUpload) {
  const Bytes& job = small_job();
  const Bytes other = test::make_link_test_job_bytes(30'000, 5);
  const auto real = chunks_of(job, 0x1111, 4096);
  const auto foreign = chunks_of(other, 0x2222, 2048);  // valid chunks, CRCs and all
  ASSERT_EQ(begin(job, 0x1111, 4096, 1), BeginStatus::kStarted);
  std::size_t sent_foreign = 0;
  for (std::size_t i = 0; i < real.size(); ++i) {
    for (std::size_t k = 0; k < 2; ++k) {
      EXPECT_EQ(rx.on_chunk(foreign[(2 * i + k) % foreign.size()]), ChunkStatus::kForeign);
      ++sent_foreign;
    }
    EXPECT_EQ(rx.upload_id(), 0x1111u);
    EXPECT_EQ(rx.received(), i);
    (void)rx.on_chunk(real[i]);
  }
  EXPECT_EQ(rx.state(), UploadState::kComplete);
  EXPECT_EQ(rx.counters().foreign_chunks, sent_foreign);
  EXPECT_EQ(rx.counters().bad_chunks, 0u);
  rx.on_commit(commit_of(job, 0x1111, 1, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::kAccepted) << reason(ack);
  EXPECT_TRUE(std::equal(job.begin(), job.end(), buffer.begin()));
}

// Hole 2: a chunk with the right upload_id and a correct CRC but other bytes used to be kept,
// and the commit's digest then failed the whole upload.
TEST_F(Fixture, AForgedChunkWithACorrectCrcIsRefusedAndTheGoodCopyTaken) {
  const Bytes& job = small_job();
  const auto cs = chunks_of(job, 77, 4096);
  ASSERT_EQ(begin(job, 77, 4096, 3), BeginStatus::kStarted);
  Bytes fake(cs[4].data.begin(), cs[4].data.end());
  fake[0] ^= 0x01;
  fake[1000] ^= 0x80;
  link::ChunkView forged = cs[4];
  forged.data = fake;
  forged.crc32 = crc32(fake);  // the CRC is right: only the begin's digest can tell
  EXPECT_EQ(rx.on_chunk(forged), ChunkStatus::kRefused);
  EXPECT_NE(std::string(rx.last_problem()).find("digest"), std::string::npos) << rx.last_problem();
  EXPECT_EQ(rx.counters().digest_mismatch, 1u);
  EXPECT_EQ(rx.counters().bad_chunks, 1u);
  EXPECT_EQ(rx.received(), 0u);
  // A forged copy of every chunk before the real ones: all refused.
  std::vector<Bytes> fakes;
  for (const auto& c : cs) {
    fakes.emplace_back(c.data.begin(), c.data.end());
    fakes.back()[fakes.back().size() / 2] ^= 0x10;
  }
  for (std::size_t i = 0; i < cs.size(); ++i) {
    link::ChunkView f = cs[i];
    f.data = fakes[i];
    f.crc32 = crc32(f.data);
    EXPECT_EQ(rx.on_chunk(f), ChunkStatus::kRefused) << i;
  }
  EXPECT_EQ(rx.counters().digest_mismatch, 1u + cs.size());
  EXPECT_EQ(rx.received(), 0u);
  send_all(cs);
  EXPECT_EQ(rx.state(), UploadState::kComplete);
  EXPECT_EQ(rx.on_chunk(forged), ChunkStatus::kDuplicate);  // a held chunk is not replaced
  rx.on_commit(commit_of(job, 77, 3, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::kAccepted) << reason(ack);
  EXPECT_TRUE(std::equal(job.begin(), job.end(), buffer.begin()));
}

TEST_F(Fixture, ReplayedAndForgedBeginsAreRefusedAndChangeNothing) {
  const Bytes& job = small_job();
  const auto cs = chunks_of(job, 500, 4096);
  ASSERT_EQ(begin(job, 500, 4096, 5), BeginStatus::kStarted);
  for (std::size_t i = 0; i < cs.size() / 2; ++i) (void)rx.on_chunk(cs[i]);
  const std::uint32_t held = rx.received();
  const auto unchanged = [&](const char* what) {
    EXPECT_EQ(rx.state(), UploadState::kReceiving) << what;
    EXPECT_EQ(rx.upload_id(), 500u) << what;
    EXPECT_EQ(rx.received(), held) << what;
    EXPECT_EQ(rx.begin_sequence(), 5u) << what;
    EXPECT_EQ(guard.last(), 5u) << what;
  };
  const Bytes other = test::make_link_test_job_bytes(30'000, 6);

  // Replayed: an older (genuine) begin of another upload, and an equal sequence.
  for (std::uint64_t seq : {4u, 5u}) {
    EXPECT_EQ(begin(other, 600, 4096, seq), BeginStatus::kReplayed);
    EXPECT_EQ(ack.state, UploadState::kRejected);
    EXPECT_EQ(ack.upload_id, 600u);
    EXPECT_EQ(ack.sequence, seq);
    EXPECT_NE(reason(ack).find("replay"), std::string::npos) << reason(ack);
    unchanged("replayed");
  }
  EXPECT_EQ(rx.counters().replayed, 2u);

  // Forged: one flipped signature byte; a signed field changed; another key. None is
  // answered (the ack is left as it was): its id and sequence are the forger's choice.
  Begin b = begin_of(other, 600, 4096, 6, keys().host.secret_key);
  b.msg.signature[17] ^= 0x04;
  ack = sentinel();
  EXPECT_EQ(rx.on_begin(b.view(), ack), BeginStatus::kForged);
  EXPECT_TRUE(untouched(ack)) << "a forged begin must not be answered: " << reason(ack);
  EXPECT_NE(std::string(rx.last_problem()).find("signature"), std::string::npos);
  unchanged("flipped signature byte");
  b = begin_of(other, 600, 4096, 6, keys().host.secret_key);
  b.msg.upload_id = 500;  // take over the upload in progress
  EXPECT_EQ(rx.on_begin(b.view(), ack), BeginStatus::kForged);
  unchanged("changed upload_id");
  b = begin_of(job, 500, 4096, 7, keys().host.secret_key);
  b.msg.digests[3] ^= 1;  // a digest swapped for a forged chunk's
  EXPECT_EQ(rx.on_begin(b.view(), ack), BeginStatus::kForged);
  unchanged("changed digest");
  EXPECT_EQ(rx.on_begin(begin_of(other, 600, 4096, 8, keys().other.secret_key).view(), ack),
            BeginStatus::kForged);
  unchanged("other key");
  // The real upload's id and sequence (both on the wire), another key: not answered either.
  EXPECT_EQ(rx.on_begin(begin_of(job, 500, 4096, 5, keys().other.secret_key).view(), ack),
            BeginStatus::kForged);
  unchanged("real id and sequence, other key");
  // A header the receiver cannot hold, unsigned by the host: not answered (it used to be
  // refused before its signature was looked at).
  b = begin_of(job, 500, 4096, 5, keys().other.secret_key);
  b.msg.total_size = static_cast<std::int64_t>(buffer.size() + 1);
  EXPECT_EQ(rx.on_begin(b.view(), ack), BeginStatus::kForged);
  unchanged("bad header, other key");
  EXPECT_TRUE(untouched(ack)) << reason(ack);
  EXPECT_EQ(rx.counters().forged, 6u);

  // The begin itself again (its ack lost): answered with the state, nothing changes.
  EXPECT_EQ(begin(job, 500, 4096, 5), BeginStatus::kRepeated);
  EXPECT_EQ(ack.state, UploadState::kReceiving);
  EXPECT_EQ(ack.received, held);
  EXPECT_EQ(ack.sequence, 5u);
  unchanged("repeated");

  send_all(cs);
  rx.on_commit(commit_of(job, 500, 5, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::kAccepted) << reason(ack);
  // Once the job is loaded elsewhere, its begin replayed cannot start it over.
  rx.release();
  EXPECT_EQ(begin(job, 500, 4096, 5), BeginStatus::kReplayed);
  EXPECT_EQ(rx.state(), UploadState::kIdle);
}

TEST_F(Fixture, AFreshBeginOfTheSameUploadResumesIt) {
  const Bytes& job = small_job();
  const auto cs = chunks_of(job, 900, 4096);
  ASSERT_EQ(begin(job, 900, 4096, 1), BeginStatus::kStarted);
  for (std::size_t i = 0; i < cs.size(); i += 2) (void)rx.on_chunk(cs[i]);
  const std::uint32_t held = rx.received();
  ASSERT_GT(held, 0u);
  // The host was interrupted and resumes with a new sequence number.
  ASSERT_EQ(begin(job, 900, 4096, 2), BeginStatus::kResumed) << reason(ack);
  EXPECT_EQ(rx.received(), held);
  EXPECT_EQ(ack.state, UploadState::kReceiving);
  EXPECT_EQ(ack.received, held);
  EXPECT_EQ(ack.missing_total, cs.size() - held);
  EXPECT_EQ(ack.missing[0], 1u);
  for (std::size_t i = 1; i < cs.size(); i += 2) (void)rx.on_chunk(cs[i]);
  EXPECT_EQ(rx.counters().duplicate_chunks, 0u);
  // The old commit is for the old begin.
  rx.on_commit(commit_of(job, 900, 1, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::kRejected);
  EXPECT_NE(reason(ack).find("replay"), std::string::npos) << reason(ack);
  rx.on_commit(commit_of(job, 900, 2, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::kAccepted) << reason(ack);

  // Same id but another chunk size (another table): a restart, not a resume.
  rx.release();
  ASSERT_EQ(begin(job, 900, 4096, 3), BeginStatus::kStarted);
  (void)rx.on_chunk(cs[0]);
  EXPECT_EQ(begin(job, 900, 2048, 4), BeginStatus::kStarted);
  EXPECT_EQ(rx.received(), 0u);
}

// A resume must bring the same digest table: the same id, size and chunk size with other
// bytes is another upload, and the chunks held (of the old bytes) must not be kept.
TEST_F(Fixture, ABeginWithTheSameHeaderButOtherBytesStartsOver) {
  const Bytes& job = small_job();
  const auto cs = chunks_of(job, 910, 4096);
  ASSERT_EQ(begin(job, 910, 4096, 1), BeginStatus::kStarted);
  for (std::size_t i = 0; i < cs.size(); i += 2) (void)rx.on_chunk(cs[i]);
  ASSERT_GT(rx.received(), 0u);
  Bytes edited = job;  // same size: same total_size, chunk_size and count
  edited[10] ^= 0x01;
  ASSERT_EQ(begin(edited, 910, 4096, 2), BeginStatus::kStarted) << reason(ack);
  EXPECT_EQ(rx.received(), 0u);
  EXPECT_EQ(ack.received, 0u);
  EXPECT_EQ(ack.missing_total, cs.size());
  // The old chunk 0 is not the new table's; the others are the same bytes and are taken.
  EXPECT_EQ(rx.on_chunk(cs[0]), ChunkStatus::kRefused);
  for (const auto& c : chunks_of(edited, 910, 4096)) (void)rx.on_chunk(c);
  EXPECT_EQ(rx.state(), UploadState::kComplete);
  EXPECT_TRUE(std::equal(edited.begin(), edited.end(), buffer.begin()));
}

// A complete upload (every chunk held, no commit yet) resumed by a fresh begin: answered
// COMPLETE, its commit with the new sequence accepted, no chunk needed again.
TEST_F(Fixture, ACompleteUploadIsResumedOrReplaced) {
  const Bytes& job = small_job();
  const auto cs = chunks_of(job, 920, 4096);
  ASSERT_EQ(begin(job, 920, 4096, 1), BeginStatus::kStarted);
  send_all(cs);
  ASSERT_EQ(rx.state(), UploadState::kComplete);
  ASSERT_EQ(begin(job, 920, 4096, 2), BeginStatus::kResumed) << reason(ack);
  EXPECT_EQ(ack.state, UploadState::kComplete);
  EXPECT_EQ(ack.sequence, 2u);
  EXPECT_EQ(ack.received, cs.size());
  EXPECT_EQ(ack.missing_total, 0u);
  EXPECT_EQ(rx.state(), UploadState::kComplete);
  EXPECT_TRUE(rx.on_commit(commit_of(job, 920, 2, keys().host.secret_key), ack));
  EXPECT_EQ(ack.state, UploadState::kAccepted) << reason(ack);

  // A new upload replaces a complete one: the old one's commit then finds nothing.
  rx.release();
  ASSERT_EQ(begin(job, 930, 4096, 3), BeginStatus::kStarted);
  send_all(chunks_of(job, 930, 4096));
  ASSERT_EQ(rx.state(), UploadState::kComplete);
  const Bytes second = test::make_link_test_job_bytes(30'000, 8);
  ASSERT_EQ(begin(second, 940, 4096, 4), BeginStatus::kStarted) << reason(ack);
  EXPECT_EQ(rx.upload_id(), 940u);
  EXPECT_EQ(rx.received(), 0u);
  EXPECT_EQ(ack.state, UploadState::kReceiving);
  EXPECT_TRUE(rx.on_commit(commit_of(job, 930, 3, keys().host.secret_key), ack));
  EXPECT_EQ(ack.state, UploadState::kIdle);
  EXPECT_EQ(ack.count, 0u);
  send_all(chunks_of(second, 940, 4096));
  EXPECT_TRUE(rx.on_commit(commit_of(second, 940, 4, keys().host.secret_key), ack));
  EXPECT_EQ(ack.state, UploadState::kAccepted) << reason(ack);
}

TEST_F(Fixture, BeginHeadersAreChecked) {
  const Bytes& job = small_job();
  struct Case {
    const char* name;
    Begin b;
    const char* expect;
  };
  std::vector<Case> cases;
  cases.push_back({"too big", begin_of(job, 1, 4096, 1, keys().host.secret_key),
                   "does not fit the job buffer"});
  cases.back().b.msg.total_size = static_cast<std::int64_t>(buffer.size() + 1);
  cases.push_back({"count", begin_of(job, 1, 4096, 1, keys().host.secret_key), "count"});
  cases.back().b.msg.count += 1;
  cases.push_back({"table", begin_of(job, 1, 4096, 1, keys().host.secret_key), "digest table"});
  cases.back().b.msg.digests.resize(cases.back().b.msg.digests.size() - 16);
  cases.push_back({"chunk size", begin_of(job, 1, 4096, 1, keys().host.secret_key),
                   "chunk size"});
  cases.back().b.msg.chunk_size = static_cast<std::int32_t>(link::kMaxChunkSize + 1);
  // More chunks than the digest table holds (host-side make_begin refuses it, so by hand).
  const Bytes big(20'000, 7);
  cases.push_back({"too many chunks", begin_of(big, 1, 2, 1, keys().host.secret_key),
                   "more than the 16384"});
  cases.back().b.msg.chunk_size = 1;
  cases.back().b.msg.count = 20'000;
  cases.back().b.msg.digests.resize(20'000 * 16);
  for (Case& k : cases) {
    // The header is checked once the begin verifies: as the host signed it, refused with the
    // reason; as it came (signed before the change), forged and not answered.
    ack = sentinel();
    EXPECT_EQ(rx.on_begin(k.b.view(), ack), BeginStatus::kForged) << k.name;
    EXPECT_TRUE(untouched(ack)) << k.name;
    resign(k.b, keys().host.secret_key);
    EXPECT_EQ(rx.on_begin(k.b.view(), ack), BeginStatus::kRefused) << k.name;
    EXPECT_EQ(ack.state, UploadState::kRejected) << k.name;
    EXPECT_NE(reason(ack).find(k.expect), std::string::npos) << k.name << ": " << reason(ack);
    EXPECT_EQ(rx.state(), UploadState::kIdle) << k.name;
  }
  EXPECT_EQ(guard.last(), 0u);
  EXPECT_THROW((void)link::make_begin(test::test_cell(), big, 1, 1, 1, keys().host.secret_key),
               std::invalid_argument);
}

TEST_F(Fixture, CommitChecksSizeCrcSignatureReplayThenTheJob) {
  const Bytes& job = small_job();
  ASSERT_EQ(begin(job, 5, 4096, 10), BeginStatus::kStarted);
  send_all(chunks_of(job, 5, 4096));

  // Not the host's commit of the bytes held (size, CRC, signature): counted as forged and not
  // answered, since the sender chose its id and sequence (here the real ones).
  const auto silent = [&](const CommitView& c, const char* expect, const char* what) {
    ack = sentinel();
    EXPECT_FALSE(rx.on_commit(c, ack)) << what;
    EXPECT_TRUE(untouched(ack)) << what << ": must not be answered: " << reason(ack);
    EXPECT_NE(std::string(rx.last_problem()).find(expect), std::string::npos)
        << what << ": " << rx.last_problem();
    EXPECT_EQ(rx.state(), UploadState::kComplete) << what;
  };
  CommitView c = commit_of(job, 5, 10, keys().host.secret_key);
  c.total_size -= 1;
  silent(c, "size", "size");
  Bytes other = job;  // same size, other bytes: the job CRC differs
  other[100] ^= 1;
  silent(commit_of(other, 5, 10, keys().host.secret_key), "job CRC-32", "CRC");
  silent(commit_of(job, 5, 10, keys().other.secret_key), "signature", "other key");
  c = commit_of(job, 5, 10, keys().host.secret_key);
  c.sequence = 11;  // changing a signed field breaks the signature too
  silent(c, "signature", "changed sequence");
  EXPECT_EQ(rx.counters().forged, 4u);
  EXPECT_EQ(guard.last(), 10u) << "a forged commit must not move the guard";

  // Genuine commits of the same upload under other sequence numbers (an older begin's, a
  // later one's): verified but not this begin's, so refused out loud.
  for (std::uint64_t seq : {9u, 11u}) {
    EXPECT_TRUE(rx.on_commit(commit_of(job, 5, seq, keys().host.secret_key), ack));
    EXPECT_EQ(ack.state, UploadState::kRejected);
    EXPECT_EQ(ack.sequence, seq);
    EXPECT_NE(reason(ack).find("replay"), std::string::npos) << reason(ack);
  }
  EXPECT_EQ(rx.counters().replayed, 2u);

  // None of these decided the upload, and a command between begin and commit (sequence 20)
  // does not spoil it: the commit with the begin's sequence succeeds.
  ASSERT_TRUE(guard.accept(20));
  EXPECT_EQ(rx.state(), UploadState::kComplete);
  EXPECT_TRUE(rx.on_commit(commit_of(job, 5, 10, keys().host.secret_key), ack));
  EXPECT_EQ(ack.state, UploadState::kAccepted) << reason(ack);
  EXPECT_EQ(guard.last(), 20u);
  // After the verdict, even a forged commit only hears the verdict (its sequence, not the
  // forger's).
  EXPECT_TRUE(rx.on_commit(commit_of(job, 5, 30, keys().other.secret_key), ack));
  EXPECT_EQ(ack.state, UploadState::kAccepted);
  EXPECT_EQ(ack.sequence, 10u);
}

TEST_F(Fixture, AnInvalidJobIsRejectedWithTheValidatorsMessage) {
  Bytes job = small_job();
  // Damage a value and fix the file CRC, so that only JobView's value checks can tell.
  const std::size_t at = coweld::job_layout::kHeadPayloadOffset + coweld::job_layout::kHeadPeriod;
  const double bad_period = -1.0;
  std::memcpy(job.data() + at, &bad_period, sizeof bad_period);
  const std::uint32_t crc = crc32(std::span(job).first(job.size() - 4));
  for (int i = 0; i < 4; ++i) job[job.size() - 4 + i] = static_cast<std::uint8_t>(crc >> (8 * i));
  ASSERT_EQ(begin(job, 6, 4096, 1), BeginStatus::kStarted);
  send_all(chunks_of(job, 6, 4096));
  const CommitView c = commit_of(job, 6, 1, keys().host.secret_key);
  rx.on_commit(c, ack);
  EXPECT_EQ(ack.state, UploadState::kRejected);
  EXPECT_EQ(reason(ack).rfind("job: ", 0), 0u) << reason(ack);
  EXPECT_NE(reason(ack).find("period"), std::string::npos) << reason(ack);
  EXPECT_FALSE(rx.job().valid());
  rx.on_commit(c, ack);  // final: the same verdict again
  EXPECT_EQ(ack.state, UploadState::kRejected);
  EXPECT_EQ(reason(ack).rfind("job: ", 0), 0u);
  EXPECT_EQ(guard.last(), 1u);
}

TEST_F(Fixture, AnAcceptedJobIsHeldUntilReleasedOrRebound) {
  const Bytes& first = small_job();
  ASSERT_EQ(begin(first, 100, 4096, 1), BeginStatus::kStarted);
  send_all(chunks_of(first, 100, 4096));
  rx.on_commit(commit_of(first, 100, 1, keys().host.secret_key), ack);
  ASSERT_EQ(ack.state, UploadState::kAccepted) << reason(ack);
  const Bytes snapshot(buffer.begin(), buffer.begin() + static_cast<long>(first.size()));

  // A second upload while the first is held: refused, the buffer untouched.
  const Bytes second = test::make_link_test_job_bytes(60'000, 9);
  const auto cs = chunks_of(second, 200, 4096);
  EXPECT_EQ(begin(second, 200, 4096, 2), BeginStatus::kBusy);
  EXPECT_EQ(ack.state, UploadState::kRejected);
  EXPECT_EQ(ack.upload_id, 200u);
  EXPECT_NE(reason(ack).find("busy"), std::string::npos) << reason(ack);
  EXPECT_EQ(guard.last(), 1u) << "a busy begin keeps its sequence for later";
  EXPECT_EQ(rx.on_chunk(cs[0]), ChunkStatus::kForeign);
  rx.on_commit(commit_of(second, 200, 2, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::kRejected);
  EXPECT_NE(reason(ack).find("busy"), std::string::npos) << reason(ack);
  EXPECT_TRUE(std::equal(snapshot.begin(), snapshot.end(), buffer.begin()));
  EXPECT_TRUE(rx.job().valid());

  // The comms thread gives the receiver the other buffer: the second upload goes there,
  // a damaged third one too, and the first buffer never changes.
  Bytes buffer2(1 << 20);
  rx.rebind(buffer2);
  ASSERT_EQ(begin(second, 200, 4096, 3), BeginStatus::kStarted) << reason(ack);
  send_all(cs);
  rx.on_commit(commit_of(second, 200, 3, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::kAccepted) << reason(ack);
  EXPECT_TRUE(std::equal(second.begin(), second.end(), buffer2.begin()));
  EXPECT_TRUE(std::equal(snapshot.begin(), snapshot.end(), buffer.begin()));
  JobView v;
  EXPECT_TRUE(v.open(std::span(buffer).first(first.size())).ok());

  rx.release();  // buffer2's job was loaded elsewhere (or dropped): reuse it
  Bytes damaged = first;
  damaged[200] ^= 0xFF;  // file CRC now wrong
  ASSERT_EQ(begin(damaged, 300, 4096, 4), BeginStatus::kStarted) << reason(ack);
  send_all(chunks_of(damaged, 300, 4096));
  rx.on_commit(commit_of(damaged, 300, 4, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::kRejected);
  EXPECT_TRUE(std::equal(snapshot.begin(), snapshot.end(), buffer.begin()));
}

TEST_F(Fixture, ChunkAndCommitHandlingDoNotAllocate) {
  const Bytes& job = small_job();
  const auto cs = chunks_of(job, 77, 2048);
  const CommitView c = commit_of(job, 77, 1, keys().host.secret_key);
  const CommitView forged = commit_of(job, 77, 2, keys().other.secret_key);
  const Begin b = begin_of(job, 77, 2048, 1, keys().host.secret_key);
  const Begin stale = begin_of(job, 78, 2048, 1, keys().host.secret_key);
  const Begin stranger = begin_of(job, 78, 2048, 9, keys().other.secret_key);
  const auto foreign = chunks_of(job, 78, 2048);
  link::ChunkView bad = cs[1];
  bad.crc32 ^= 1;
  Bytes fake(cs[2].data.begin(), cs[2].data.end());
  fake[5] ^= 1;
  link::ChunkView forged_chunk = cs[2];
  forged_chunk.data = fake;
  forged_chunk.crc32 = crc32(fake);
  const link::BeginView bv = b.view(), sv = stale.view(), xv = stranger.view();
  test::AllocCounter counter;
  const BeginStatus started = rx.on_begin(bv, ack);
  const BeginStatus replayed = rx.on_begin(sv, ack);
  const BeginStatus forged_begin = rx.on_begin(xv, ack);
  (void)rx.on_chunk(forged_chunk);
  (void)rx.on_chunk(foreign[0]);
  for (std::size_t i = 0; i + 1 < cs.size(); ++i) (void)rx.on_chunk(cs[i]);
  (void)rx.on_chunk(bad);
  rx.on_commit(c, ack);  // receiving: lists the missing one
  (void)rx.on_chunk(cs.back());
  rx.on_commit(forged, ack);
  rx.on_commit(c, ack);
  const long n = counter.count();
  EXPECT_EQ(n, 0);
  EXPECT_EQ(started, BeginStatus::kStarted);
  EXPECT_EQ(replayed, BeginStatus::kReplayed);
  EXPECT_EQ(forged_begin, BeginStatus::kForged);
  EXPECT_EQ(rx.counters().digest_mismatch, 1u);
  EXPECT_EQ(rx.counters().foreign_chunks, 1u);
  EXPECT_EQ(ack.state, UploadState::kAccepted) << reason(ack);
}

TEST(CommandVerifier, SignedUnsignedForgedReplayedAndAlwaysStop) {
  ReplayGuard guard;
  CommandVerifier v(keys().host.public_key, guard);
  const SecretKey& sk = keys().host.secret_key;
  const SecretKey& bad = keys().other.secret_key;
  const auto check = [&](CommandKind k, std::uint64_t seq, const SecretKey* key,
                         std::uint64_t upload = 0) {
    return v.check(to_command_view(link::make_command(test::test_cell(), k, seq, upload, key)));
  };

  CommandCheck r = check(CommandKind::kLoad, 1, &sk, 0xABCD);
  EXPECT_EQ(r.verdict, CommandVerdict::kAccepted);
  EXPECT_TRUE(r.obey());
  EXPECT_EQ(r.command.kind, CommandKind::kLoad);
  EXPECT_EQ(r.command.id, 1u);
  EXPECT_EQ(r.upload_id, 0xABCDu);

  EXPECT_EQ(check(CommandKind::kStart, 2, nullptr).verdict, CommandVerdict::kUnsigned);
  EXPECT_EQ(check(CommandKind::kStart, 3, &bad).verdict, CommandVerdict::kForged);
  EXPECT_EQ(check(CommandKind::kStart, 1, &sk).verdict, CommandVerdict::kReplayed);
  EXPECT_FALSE(check(CommandKind::kResume, 1, &sk).obey());
  EXPECT_EQ(check(CommandKind::kStart, 4, &sk).verdict, CommandVerdict::kAccepted);

  // A signed command with its kind changed on the way: forged.
  coweld_lcm::command_t m = link::make_command(test::test_cell(), CommandKind::kPause, 5, 0, &sk);
  m.kind = static_cast<std::int8_t>(CommandKind::kStart);
  EXPECT_EQ(v.check(to_command_view(m)).verdict, CommandVerdict::kForged);

  // Stop and E-stop are obeyed whatever their signature says.
  for (CommandKind k : {CommandKind::kStop, CommandKind::kEstop}) {
    const CommandCheck u = check(k, 0, nullptr);
    EXPECT_EQ(u.verdict, CommandVerdict::kUnverified);
    EXPECT_TRUE(u.obey());
    EXPECT_EQ(u.command.kind, k);
    EXPECT_TRUE(check(k, 9, &bad).obey());
    EXPECT_TRUE(check(k, 2, &sk).obey());  // replayed sequence
  }
  EXPECT_EQ(check(CommandKind::kStop, 50, &sk).verdict, CommandVerdict::kAccepted);
  EXPECT_EQ(guard.last(), 50u);

  coweld_lcm::command_t odd = link::make_command(test::test_cell(), CommandKind::kStart, 60, 0, &sk);
  odd.kind = 42;
  EXPECT_FALSE(v.check(to_command_view(odd)).obey());
  EXPECT_EQ(check(CommandKind::kLoad, 61, &sk, 0).verdict, CommandVerdict::kBadKind);

  const LinkCounters& c = v.counters();
  EXPECT_EQ(c.unsigned_messages, 3u);  // start + stop + estop
  EXPECT_EQ(c.forged, 4u);             // start, pause->start, stop, estop
  EXPECT_EQ(c.replayed, 4u);           // start, resume, stop, estop
  EXPECT_EQ(c.truncated, 1u);
}

TEST(CommandVerifier, CommitsAndCommandsShareOneSequence) {
  ReplayGuard guard;
  Bytes buffer(1 << 20);
  JobReceiver rx(buffer, keys().host.public_key, guard);
  CommandVerifier v(keys().host.public_key, guard);
  const Bytes& job = small_job();
  UploadAck ack;
  ASSERT_EQ(rx.on_begin(begin_of(job, 3, 8192, 7, keys().host.secret_key).view(), ack),
            BeginStatus::kStarted);
  for (const auto& c : chunks_of(job, 3, 8192)) (void)rx.on_chunk(c);
  rx.on_commit(commit_of(job, 3, 7, keys().host.secret_key), ack);
  ASSERT_EQ(ack.state, UploadState::kAccepted) << ack.what();
  EXPECT_EQ(v.check(to_command_view(link::make_command(test::test_cell(), CommandKind::kLoad, 7, 3,
                                                       &keys().host.secret_key)))
                .verdict,
            CommandVerdict::kReplayed);
  EXPECT_EQ(v.check(to_command_view(link::make_command(test::test_cell(), CommandKind::kLoad, 8, 3,
                                                       &keys().host.secret_key)))
                .verdict,
            CommandVerdict::kAccepted);
  // ...and a begin after the command needs a number above the command's.
  rx.release();
  EXPECT_EQ(rx.on_begin(begin_of(job, 4, 8192, 8, keys().host.secret_key).view(), ack),
            BeginStatus::kReplayed);
  EXPECT_EQ(rx.on_begin(begin_of(job, 4, 8192, 9, keys().host.secret_key).view(), ack),
            BeginStatus::kStarted);
}

TEST(CommandVerifier, VerificationDoesNotAllocate) {
  ReplayGuard guard;
  CommandVerifier v(keys().host.public_key, guard);
  const CommandView signed_start =
      to_command_view(link::make_command(test::test_cell(), CommandKind::kStart, 1, 0, &keys().host.secret_key));
  const CommandView forged =
      to_command_view(link::make_command(test::test_cell(), CommandKind::kStart, 2, 0, &keys().other.secret_key));
  test::AllocCounter counter;
  const bool a = v.check(signed_start).obey();
  const bool b = v.check(forged).obey();
  EXPECT_EQ(counter.count(), 0);
  EXPECT_TRUE(a);
  EXPECT_FALSE(b);
}

}  // namespace
}  // namespace coweld::fw
