// The controller's end of an upload without LCM: chunks in any order and repeated, every kind
// of bad chunk, the commit checks in order (size, CRC, signature, replay, JobView), holding an
// accepted job while another upload runs, and command verification. The receiver's calls are
// checked to be allocation-free.
#include "alloc_counter.hpp"
#include "common/crc32.hpp"
#include "common/link_protocol.hpp"
#include "common/signing.hpp"
#include "firmware/command_verifier.hpp"
#include "firmware/job_receiver.hpp"
#include "host/link/signed_messages.hpp"
#include "link_test_job.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <random>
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

CommitView commit_of(std::span<const std::uint8_t> job, std::uint64_t id, std::uint64_t seq,
                     const SecretKey& key) {
  return to_commit_view(link::make_commit(job, id, seq, key));
}

std::string reason(const UploadAck& a) { return a.what(); }

struct Fixture : ::testing::Test {
  Bytes buffer = Bytes(1 << 20);
  ReplayGuard guard;
  JobReceiver rx{buffer, keys().host.public_key, guard};
  UploadAck ack;

  void send_all(const std::vector<link::ChunkView>& cs) {
    for (const auto& c : cs) (void)rx.on_chunk(c);
  }
};

TEST_F(Fixture, InOrderUploadIsAcceptedAndBytesAreIdentical) {
  const Bytes& job = small_job();
  const auto cs = chunks_of(job, 42, 4096);
  for (std::size_t i = 0; i < cs.size(); ++i)
    EXPECT_EQ(rx.on_chunk(cs[i]), i + 1 < cs.size() ? ChunkStatus::stored : ChunkStatus::completed);
  EXPECT_EQ(rx.state(), UploadState::complete);
  rx.on_commit(commit_of(job, 42, 1, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::accepted) << reason(ack);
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
  std::vector<link::ChunkView> sent = cs;
  sent.insert(sent.end(), cs.begin(), cs.begin() + 10);  // repeats
  std::mt19937 rng(3);
  std::shuffle(sent.begin(), sent.end(), rng);
  send_all(sent);
  EXPECT_EQ(rx.counters().duplicate_chunks, 10u);
  EXPECT_EQ(rx.received(), cs.size());
  rx.on_commit(commit_of(job, 7, 1, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::accepted) << reason(ack);
  EXPECT_TRUE(std::equal(job.begin(), job.end(), buffer.begin()));
  // Late repeats after the verdict change nothing.
  EXPECT_EQ(rx.on_chunk(cs[3]), ChunkStatus::duplicate);
  EXPECT_EQ(rx.state(), UploadState::accepted);
}

TEST_F(Fixture, CommitBeforeTheLastChunkListsWhatIsMissing) {
  const Bytes& job = small_job();
  const auto cs = chunks_of(job, 9, 50);  // ~800 chunks: more missing than one ack lists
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
  EXPECT_EQ(ack.state, UploadState::receiving);
  EXPECT_EQ(ack.missing_total, expected.size());
  const std::size_t listed = std::min(expected.size(), link::kAckMaxMissing);
  ASSERT_EQ(ack.missing_count, listed);
  for (std::size_t i = 0; i < listed; ++i) EXPECT_EQ(ack.missing[i], expected[i]) << i;
  EXPECT_EQ(guard.last(), 0u) << "an incomplete upload must not use up the sequence";
  // Resend the missing ones, commit again with the same sequence: accepted.
  for (std::uint32_t i : expected) (void)rx.on_chunk(cs[i]);
  rx.on_commit(commit, ack);
  EXPECT_EQ(ack.state, UploadState::accepted) << reason(ack);
  // The same commit again (its ack was lost) gets the same verdict, not a replay.
  rx.on_commit(commit, ack);
  EXPECT_EQ(ack.state, UploadState::accepted) << reason(ack);
  EXPECT_EQ(rx.counters().replayed, 0u);
}

TEST_F(Fixture, BadChunksAreRefusedAndNamed) {
  const Bytes& job = small_job();
  const auto cs = chunks_of(job, 11, 4096);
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
    EXPECT_EQ(rx.on_chunk(k.c), ChunkStatus::refused) << k.name;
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
    EXPECT_EQ(rx.on_chunk(os[2]), ChunkStatus::refused);
    EXPECT_NE(std::string(rx.last_problem()).find("differs"), std::string::npos)
        << rx.last_problem();
  }
  // The refused chunk is still missing, and its problem is in the answer to the commit.
  rx.on_commit(commit_of(job, 11, 1, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::receiving);
  EXPECT_EQ(ack.missing[0], 1u);
  EXPECT_FALSE(reason(ack).empty());
}

TEST_F(Fixture, NewUploadIdRestarts) {
  const Bytes& job = small_job();
  const auto a = chunks_of(job, 1, 4096);
  for (std::size_t i = 0; i < a.size() / 2; ++i) (void)rx.on_chunk(a[i]);
  const auto b = chunks_of(job, 2, 8192);
  send_all(b);
  EXPECT_EQ(rx.upload_id(), 2u);
  EXPECT_EQ(rx.state(), UploadState::complete);
  rx.on_commit(commit_of(job, 1, 1, keys().host.secret_key), ack);  // the dropped upload
  EXPECT_EQ(ack.state, UploadState::idle);
  EXPECT_EQ(ack.count, 0u);
  EXPECT_NE(reason(ack).find("no chunk"), std::string::npos) << reason(ack);
  rx.on_commit(commit_of(job, 2, 2, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::accepted) << reason(ack);
}

TEST_F(Fixture, CommitChecksSizeCrcSignatureReplayThenTheJob) {
  const Bytes& job = small_job();
  send_all(chunks_of(job, 5, 4096));

  CommitView c = commit_of(job, 5, 10, keys().host.secret_key);
  c.total_size -= 1;
  rx.on_commit(c, ack);
  EXPECT_EQ(ack.state, UploadState::rejected);
  EXPECT_NE(reason(ack).find("size"), std::string::npos) << reason(ack);

  Bytes other = job;  // same size, other bytes: the job CRC differs
  other[100] ^= 1;
  rx.on_commit(commit_of(other, 5, 10, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::rejected);
  EXPECT_NE(reason(ack).find("job CRC-32"), std::string::npos) << reason(ack);

  rx.on_commit(commit_of(job, 5, 10, keys().other.secret_key), ack);  // forged
  EXPECT_EQ(ack.state, UploadState::rejected);
  EXPECT_NE(reason(ack).find("signature"), std::string::npos) << reason(ack);
  EXPECT_EQ(rx.counters().forged, 1u);
  c = commit_of(job, 5, 10, keys().host.secret_key);
  c.sequence = 11;  // changing a signed field breaks the signature too
  rx.on_commit(c, ack);
  EXPECT_EQ(rx.counters().forged, 2u);
  EXPECT_EQ(guard.last(), 0u) << "a forged commit must not move the guard";

  ASSERT_TRUE(guard.accept(20));  // e.g. a command with sequence 20 came first
  rx.on_commit(commit_of(job, 5, 20, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::rejected);
  EXPECT_NE(reason(ack).find("replay"), std::string::npos) << reason(ack);
  EXPECT_EQ(rx.counters().replayed, 1u);

  // None of these decided the upload: the genuine, fresh commit still succeeds.
  EXPECT_EQ(rx.state(), UploadState::complete);
  rx.on_commit(commit_of(job, 5, 21, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::accepted) << reason(ack);
}

TEST_F(Fixture, AnInvalidJobIsRejectedWithTheValidatorsMessage) {
  Bytes job = small_job();
  // Damage a value and fix the file CRC, so that only JobView's value checks can tell.
  const std::size_t at = coweld::job_layout::kHeadPayloadOffset + coweld::job_layout::kHeadPeriod;
  const double bad_period = -1.0;
  std::memcpy(job.data() + at, &bad_period, sizeof bad_period);
  const std::uint32_t crc = crc32(std::span(job).first(job.size() - 4));
  for (int i = 0; i < 4; ++i) job[job.size() - 4 + i] = static_cast<std::uint8_t>(crc >> (8 * i));
  send_all(chunks_of(job, 6, 4096));
  const CommitView c = commit_of(job, 6, 1, keys().host.secret_key);
  rx.on_commit(c, ack);
  EXPECT_EQ(ack.state, UploadState::rejected);
  EXPECT_EQ(reason(ack).rfind("job: ", 0), 0u) << reason(ack);
  EXPECT_NE(reason(ack).find("period"), std::string::npos) << reason(ack);
  EXPECT_FALSE(rx.job().valid());
  rx.on_commit(c, ack);  // final: the same verdict again
  EXPECT_EQ(ack.state, UploadState::rejected);
  EXPECT_EQ(reason(ack).rfind("job: ", 0), 0u);
  EXPECT_EQ(guard.last(), 1u);
}

TEST_F(Fixture, AnAcceptedJobIsHeldUntilReleasedOrRebound) {
  const Bytes& first = small_job();
  send_all(chunks_of(first, 100, 4096));
  rx.on_commit(commit_of(first, 100, 1, keys().host.secret_key), ack);
  ASSERT_EQ(ack.state, UploadState::accepted) << reason(ack);
  const Bytes snapshot(buffer.begin(), buffer.begin() + static_cast<long>(first.size()));

  // A second upload while the first is held: refused, the buffer untouched.
  const Bytes second = test::make_link_test_job_bytes(60'000, 9);
  const auto cs = chunks_of(second, 200, 4096);
  EXPECT_EQ(rx.on_chunk(cs[0]), ChunkStatus::busy);
  rx.on_commit(commit_of(second, 200, 2, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::rejected);
  EXPECT_NE(reason(ack).find("busy"), std::string::npos) << reason(ack);
  EXPECT_TRUE(std::equal(snapshot.begin(), snapshot.end(), buffer.begin()));
  EXPECT_TRUE(rx.job().valid());

  // The comms thread gives the receiver the other buffer: the second upload goes there,
  // a damaged third one too, and the first buffer never changes.
  Bytes buffer2(1 << 20);
  rx.rebind(buffer2);
  send_all(cs);
  rx.on_commit(commit_of(second, 200, 3, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::accepted) << reason(ack);
  EXPECT_TRUE(std::equal(second.begin(), second.end(), buffer2.begin()));
  EXPECT_TRUE(std::equal(snapshot.begin(), snapshot.end(), buffer.begin()));
  JobView v;
  EXPECT_TRUE(v.open(std::span(buffer).first(first.size())).ok());

  rx.release();  // buffer2's job was loaded elsewhere (or dropped): reuse it
  Bytes damaged = first;
  damaged[200] ^= 0xFF;  // file CRC now wrong
  send_all(chunks_of(damaged, 300, 4096));
  rx.on_commit(commit_of(damaged, 300, 4, keys().host.secret_key), ack);
  EXPECT_EQ(ack.state, UploadState::rejected);
  EXPECT_TRUE(std::equal(snapshot.begin(), snapshot.end(), buffer.begin()));
}

TEST_F(Fixture, ChunkAndCommitHandlingDoNotAllocate) {
  const Bytes& job = small_job();
  const auto cs = chunks_of(job, 77, 2048);
  const CommitView c = commit_of(job, 77, 1, keys().host.secret_key);
  const CommitView forged = commit_of(job, 77, 2, keys().other.secret_key);
  link::ChunkView bad = cs[1];
  bad.crc32 ^= 1;
  test::AllocCounter counter;
  for (std::size_t i = 0; i + 1 < cs.size(); ++i) (void)rx.on_chunk(cs[i]);
  (void)rx.on_chunk(bad);
  rx.on_commit(c, ack);  // receiving: lists the missing one
  (void)rx.on_chunk(cs.back());
  rx.on_commit(forged, ack);
  rx.on_commit(c, ack);
  const long n = counter.count();
  EXPECT_EQ(n, 0);
  EXPECT_EQ(ack.state, UploadState::accepted) << reason(ack);
}

TEST(CommandVerifier, SignedUnsignedForgedReplayedAndAlwaysStop) {
  ReplayGuard guard;
  CommandVerifier v(keys().host.public_key, guard);
  const SecretKey& sk = keys().host.secret_key;
  const SecretKey& bad = keys().other.secret_key;
  const auto check = [&](CommandKind k, std::uint64_t seq, const SecretKey* key,
                         std::uint64_t upload = 0) {
    return v.check(to_command_view(link::make_command(k, seq, upload, key)));
  };

  CommandCheck r = check(CommandKind::load, 1, &sk, 0xABCD);
  EXPECT_EQ(r.verdict, CommandVerdict::accepted);
  EXPECT_TRUE(r.obey());
  EXPECT_EQ(r.command.kind, CommandKind::load);
  EXPECT_EQ(r.command.id, 1u);
  EXPECT_EQ(r.upload_id, 0xABCDu);

  EXPECT_EQ(check(CommandKind::start, 2, nullptr).verdict, CommandVerdict::unsigned_);
  EXPECT_EQ(check(CommandKind::start, 3, &bad).verdict, CommandVerdict::forged);
  EXPECT_EQ(check(CommandKind::start, 1, &sk).verdict, CommandVerdict::replayed);
  EXPECT_FALSE(check(CommandKind::resume, 1, &sk).obey());
  EXPECT_EQ(check(CommandKind::start, 4, &sk).verdict, CommandVerdict::accepted);

  // A signed command with its kind changed on the way: forged.
  coweld_lcm::command_t m = link::make_command(CommandKind::pause, 5, 0, &sk);
  m.kind = static_cast<std::int8_t>(CommandKind::start);
  EXPECT_EQ(v.check(to_command_view(m)).verdict, CommandVerdict::forged);

  // Stop and E-stop are obeyed whatever their signature says.
  for (CommandKind k : {CommandKind::stop, CommandKind::estop}) {
    const CommandCheck u = check(k, 0, nullptr);
    EXPECT_EQ(u.verdict, CommandVerdict::unverified);
    EXPECT_TRUE(u.obey());
    EXPECT_EQ(u.command.kind, k);
    EXPECT_TRUE(check(k, 9, &bad).obey());
    EXPECT_TRUE(check(k, 2, &sk).obey());  // replayed sequence
  }
  EXPECT_EQ(check(CommandKind::stop, 50, &sk).verdict, CommandVerdict::accepted);
  EXPECT_EQ(guard.last(), 50u);

  coweld_lcm::command_t odd = link::make_command(CommandKind::start, 60, 0, &sk);
  odd.kind = 42;
  EXPECT_FALSE(v.check(to_command_view(odd)).obey());
  EXPECT_EQ(check(CommandKind::load, 61, &sk, 0).verdict, CommandVerdict::bad_kind);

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
  for (const auto& c : chunks_of(job, 3, 8192)) (void)rx.on_chunk(c);
  UploadAck ack;
  rx.on_commit(commit_of(job, 3, 7, keys().host.secret_key), ack);
  ASSERT_EQ(ack.state, UploadState::accepted) << ack.what();
  EXPECT_EQ(v.check(to_command_view(link::make_command(CommandKind::load, 7, 3,
                                                       &keys().host.secret_key)))
                .verdict,
            CommandVerdict::replayed);
  EXPECT_EQ(v.check(to_command_view(link::make_command(CommandKind::load, 8, 3,
                                                       &keys().host.secret_key)))
                .verdict,
            CommandVerdict::accepted);
}

TEST(CommandVerifier, VerificationDoesNotAllocate) {
  ReplayGuard guard;
  CommandVerifier v(keys().host.public_key, guard);
  const CommandView signed_start =
      to_command_view(link::make_command(CommandKind::start, 1, 0, &keys().host.secret_key));
  const CommandView forged =
      to_command_view(link::make_command(CommandKind::start, 2, 0, &keys().other.secret_key));
  test::AllocCounter counter;
  const bool a = v.check(signed_start).obey();
  const bool b = v.check(forged).obey();
  EXPECT_EQ(counter.count(), 0);
  EXPECT_TRUE(a);
  EXPECT_FALSE(b);
}

}  // namespace
}  // namespace coweld::fw
