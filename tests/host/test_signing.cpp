// Ed25519 signing, hex key files, the replay guard and the host's sequence file: RFC 8032 and
// BLAKE2b known answers, tampering of every input, file modes, damaged files, and that the
// controller-side calls do not allocate. The controller's answer signatures (Ed25519ph over the
// encoded answer, RFC 8032 known answer), the request digest, the freshness of a stamp, and
// what signing and verifying one status costs.
#include "support/alloc_counter.hpp"
#include "support/test_cell.hpp"
#include "common/link/answer_signing.hpp"
#include "common/link/link_protocol.hpp"
#include "common/link/signing.hpp"
#include "host/link/answer_freshness.hpp"
#include "host/link/sequence_file.hpp"

#include <coweld_lcm/status_t.hpp>
#include <coweld_lcm/telemetry_t.hpp>
#include <gtest/gtest.h>
#include <sodium.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <vector>

#include <filesystem>
#include <fstream>
#include <string>
#include <sys/stat.h>
#include <unistd.h>
#include <vector>

namespace coweld {
namespace {

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;

fs::path temp_dir() {
  const fs::path d = fs::temp_directory_path() /
                     ("coweld-signing-" + std::to_string(::getpid()) + "-" +
                      ::testing::UnitTest::GetInstance()->current_test_info()->name());
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

template <std::size_t N>
std::array<std::uint8_t, N> hex(const char* text) {
  std::array<std::uint8_t, N> a{};
  EXPECT_TRUE(from_hex(text, a)) << text;
  return a;
}

// RFC 8032 section 7.1, TEST 1 (empty message) and TEST 2 (one byte 0x72).
constexpr const char* kRfcSeed = "9d61b19deffd5a60ba844af492ec2cc44449c5697b326919703bac031cae7f60";
constexpr const char* kRfcPublic = "d75a980182b10ab7d54bfed3c964073a0ee172f3daa62325af021a68f707511a";
constexpr const char* kRfcSig1 =
    "e5564300c360ac729086e2cc806e828a84877f1eb8e5d974d873e065224901555fb8821590a33bacc61e39701cf9b4"
    "6bd25bf5f0595bbe24655141438e7a100b";
constexpr const char* kRfc2Public = "3d4017c3e843895a92b70aa74d1b7ebc9c982ccf2ec4968cc0cd55f12af4660c";
constexpr const char* kRfc2Sig =
    "92a009a9f0d4cab8720e820b5f642540a2b27b5416503f8fb3762223ebdb69da085ac1e43e15996e458f3613d0f11d"
    "8c387b2eaeb4302aeeb00d291612bb0c00";

TEST(Signing, Rfc8032KnownAnswersThroughASecretKeyFile) {
  const fs::path d = temp_dir();
  // libsodium's secret key is seed || public key: write it as the key file the CLI would.
  const fs::path key = d / "host.key";
  {
    std::ofstream out(key);
    out << kRfcSeed << kRfcPublic << "\n";
  }
  fs::permissions(key, fs::perms::owner_read | fs::perms::owner_write);
  const SecretKey sk = read_secret_key_file(key);
  EXPECT_EQ(to_hex(public_key_of(sk)), kRfcPublic);
  const Signature s = sign({}, sk);
  EXPECT_EQ(to_hex(s), kRfcSig1);
  EXPECT_TRUE(verify({}, s, hex<32>(kRfcPublic)));

  const Bytes msg{0x72};
  EXPECT_TRUE(verify(msg, hex<64>(kRfc2Sig), hex<32>(kRfc2Public)));
  EXPECT_FALSE(verify(msg, hex<64>(kRfc2Sig), hex<32>(kRfcPublic)));  // other key
}

TEST(Signing, AnyTamperingFailsVerification) {
  const KeyPair k = generate_key_pair();
  const KeyPair other = generate_key_pair();
  Bytes msg(100);
  for (std::size_t i = 0; i < msg.size(); ++i) msg[i] = static_cast<std::uint8_t>(i * 7);
  const Signature s = sign(msg, k.secret_key);
  ASSERT_TRUE(verify(msg, s, k.public_key));
  EXPECT_EQ(public_key_of(k.secret_key), k.public_key);
  EXPECT_FALSE(verify(msg, s, other.public_key));
  for (std::size_t i = 0; i < msg.size(); i += 13) {
    Bytes m = msg;
    m[i] ^= 0x01;
    EXPECT_FALSE(verify(m, s, k.public_key)) << "message byte " << i;
  }
  for (std::size_t i = 0; i < s.size(); i += 5) {
    Signature t = s;
    t[i] ^= 0x80;
    EXPECT_FALSE(verify(msg, t, k.public_key)) << "signature byte " << i;
  }
  EXPECT_FALSE(verify(std::span(msg).first(99), s, k.public_key));  // truncated message
  EXPECT_FALSE(verify(msg, Signature{}, k.public_key));             // all-zero "signature"
}

TEST(Signing, Blake2bKnownAnswer) {
  const Bytes abc{'a', 'b', 'c'};
  EXPECT_EQ(to_hex(job_digest(abc)),
            "bddd813c634239723171ef3fee98579b94964e3bb1cb3e427262c8c068d52319");
}

TEST(Signing, HexRoundTripAndErrors) {
  const Bytes b{0x00, 0x01, 0xab, 0xff};
  EXPECT_EQ(to_hex(b), "0001abff");
  std::array<std::uint8_t, 4> out{};
  ASSERT_TRUE(from_hex("0001ABff", out));
  EXPECT_EQ(Bytes(out.begin(), out.end()), b);
  EXPECT_FALSE(from_hex("0001abf", out));    // odd length
  EXPECT_FALSE(from_hex("0001abfff0", out)); // too long
  EXPECT_FALSE(from_hex("0001abfg", out));   // not hex
  EXPECT_THROW(parse_public_key("abcd"), std::runtime_error);
  EXPECT_EQ(to_hex(parse_public_key(std::string("  ") + kRfcPublic + "\n")), kRfcPublic);
}

TEST(Signing, KeyFilesRoundTripWithModes) {
  const fs::path d = temp_dir();
  const KeyPair k = generate_key_pair();
  write_secret_key_file(d / "host.key", k.secret_key);
  write_public_key_file(d / "host.pub", k.public_key);
  struct stat st {};
  ASSERT_EQ(::stat((d / "host.key").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  EXPECT_EQ(read_secret_key_file(d / "host.key"), k.secret_key);
  EXPECT_EQ(read_public_key_file(d / "host.pub"), k.public_key);
  // The public file is one line of 64 hex characters (what fw_config's host_public_key takes).
  std::ifstream in(d / "host.pub");
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, to_hex(k.public_key));

  // Overwriting an existing 0644 file still leaves 0600.
  fs::permissions(d / "host.key", fs::perms(0644));
  write_secret_key_file(d / "host.key", k.secret_key);
  ASSERT_EQ(::stat((d / "host.key").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
}

TEST(Signing, KeyFileErrorsNameTheProblem) {
  const fs::path d = temp_dir();
  const KeyPair k = generate_key_pair();
  write_secret_key_file(d / "host.key", k.secret_key);
  fs::permissions(d / "host.key", fs::perms(0640));
  try {
    (void)read_secret_key_file(d / "host.key");
    FAIL() << "a group-readable secret key was read";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("0640"), std::string::npos) << e.what();
  }
  // A damaged secret key: flip a character of the seed part.
  SecretKey bad = k.secret_key;
  bad[3] ^= 0x10;
  write_secret_key_file(d / "bad.key", bad);
  EXPECT_THROW((void)read_secret_key_file(d / "bad.key"), std::runtime_error);
  // Wrong length / missing file.
  {
    std::ofstream out(d / "short.pub");
    out << "abcdef\n";
  }
  try {
    (void)read_public_key_file(d / "short.pub");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("short.pub"), std::string::npos);
  }
  EXPECT_THROW((void)read_public_key_file(d / "missing.pub"), std::runtime_error);
}

TEST(ReplayGuard, AcceptsOnlyIncreasingAndCountsRejects) {
  ReplayGuard g;
  EXPECT_FALSE(g.accept(0));
  EXPECT_TRUE(g.accept(1));
  EXPECT_FALSE(g.accept(1));
  EXPECT_TRUE(g.accept(5));
  EXPECT_FALSE(g.accept(4));
  EXPECT_FALSE(g.would_accept(5));
  EXPECT_TRUE(g.would_accept(6));
  EXPECT_TRUE(g.accept(~std::uint64_t{0}));
  EXPECT_FALSE(g.accept(6));
  EXPECT_EQ(g.last(), ~std::uint64_t{0});
  EXPECT_EQ(g.rejected(), 4u);
  ReplayGuard restored(100);
  EXPECT_FALSE(restored.accept(100));
  EXPECT_TRUE(restored.accept(101));
}

TEST(SequenceFile, PersistsAcrossInstances) {
  const fs::path d = temp_dir();
  const fs::path p = link::SequenceFile::beside(d / "host.key");
  EXPECT_EQ(p, d / "host.key.seq");
  link::SequenceFile a(p);
  EXPECT_EQ(a.last(), 0u);
  EXPECT_EQ(a.next(), 1u);
  EXPECT_EQ(a.next(), 2u);
  link::SequenceFile b(p);
  EXPECT_EQ(b.last(), 2u);
  EXPECT_EQ(b.next(), 3u);
  EXPECT_EQ(a.next(), 4u);  // a reads the file, never a cached value
  {
    std::ofstream out(p);
    out << "12x\n";
  }
  EXPECT_THROW((void)a.next(), std::runtime_error);
}

TEST(LinkProtocol, SignedMessagesHaveTheDocumentedLayout) {
  Digest dg{};
  for (std::size_t i = 0; i < dg.size(); ++i) dg[i] = static_cast<std::uint8_t>(0xA0 + i);
  const link::CellId cell = test::cell_named("cell-7");
  const auto m = link::commit_message(cell, 0x0102030405060708ull, 0x1122, 0xDEADBEEF, 7, dg);
  ASSERT_EQ(m.size(), 108u);
  EXPECT_EQ(std::string(m.begin(), m.begin() + 16), "coweld/commit/v2");
  EXPECT_EQ(std::string(m.begin() + 16, m.begin() + 22), "cell-7");  // the cell id, then zeros
  EXPECT_EQ(m[22], 0);
  EXPECT_EQ(m[47], 0);
  EXPECT_EQ(m[48], 0x08);  // upload_id little-endian
  EXPECT_EQ(m[55], 0x01);
  EXPECT_EQ(m[56], 0x22);  // total size
  EXPECT_EQ(m[57], 0x11);
  EXPECT_EQ(m[64], 0xEF);  // crc
  EXPECT_EQ(m[67], 0xDE);
  EXPECT_EQ(m[68], 7);     // sequence
  EXPECT_EQ(m[76], 0xA0);  // digest
  EXPECT_EQ(m[107], 0xA0 + 31);

  const auto c = link::command_message(cell, 4, 0x0A0B, 0x99);
  ASSERT_EQ(c.size(), 66u);
  EXPECT_EQ(std::string(c.begin(), c.begin() + 17), "coweld/command/v2");
  EXPECT_EQ(std::string(c.begin() + 17, c.begin() + 23), "cell-7");
  EXPECT_EQ(c[49], 4);
  EXPECT_EQ(c[50], 0x0B);
  EXPECT_EQ(c[51], 0x0A);
  EXPECT_EQ(c[58], 0x99);
  // Different kinds sign different bytes, so a signed start is no signed stop.
  EXPECT_NE(link::command_message(cell, 1, 5, 0), link::command_message(cell, 4, 5, 0));
  // Different cells sign different bytes, so cell A's start is no start of cell B.
  EXPECT_NE(link::command_message(cell, 1, 5, 0), link::command_message(test::cell_named("cell-8"), 1, 5, 0));
  Digest table{};
  EXPECT_NE(link::begin_message(cell, 1, 2, 3, 4, 5, table),
            link::begin_message(test::cell_named("cell-8"), 1, 2, 3, 4, 5, table));
  EXPECT_EQ(link::begin_message(cell, 1, 2, 3, 4, 5, table).size(), 111u);
}

// common/link/cell_id.hpp: what a cell id may be, and how it reads from a message.
TEST(CellId, ShortLowercaseNamesOnly) {
  link::CellId id;
  EXPECT_EQ(link::CellId::parse("cell-a", id), link::CellIdError::kOk);
  EXPECT_EQ(id.name(), "cell-a");
  EXPECT_EQ(link::CellId::parse(std::string(32, 'a'), id), link::CellIdError::kOk);
  EXPECT_EQ(link::CellId::parse(std::string(33, 'a'), id), link::CellIdError::kTooLong);
  EXPECT_EQ(link::CellId::parse("", id), link::CellIdError::kEmpty);
  EXPECT_EQ(link::CellId::parse("Cell-A", id), link::CellIdError::kBadChar);
  EXPECT_EQ(link::CellId::parse("cell a", id), link::CellIdError::kBadChar);
  EXPECT_EQ(link::CellId::parse("cell_a", id), link::CellIdError::kBadChar);
  EXPECT_EQ(id.name(), std::string(32, 'a'));  // a refused name leaves the id alone
  EXPECT_TRUE(link::CellId().empty());
  EXPECT_FALSE(test::cell_named("a") == test::cell_named("b"));
  // The cell of an encoded message: bytes [8, 40), after the LCM fingerprint.
  std::vector<std::uint8_t> raw(8 + 32, 0);
  std::memcpy(raw.data() + 8, "cell-b", 6);
  link::CellId from;
  ASSERT_TRUE(link::cell_of_message(raw, from));
  EXPECT_TRUE(from == test::cell_named("cell-b"));
  raw.resize(39);
  EXPECT_FALSE(link::cell_of_message(raw, from));
}

TEST(Signing, VerifyAndDigestDoNotAllocate) {
  init_sodium();
  const KeyPair k = generate_key_pair();
  Bytes job(1 << 16, 0x5A);
  const Digest d0 = job_digest(job);
  const auto msg = link::commit_message(test::test_cell(), 1, job.size(), 2, 3, d0);
  const Signature s = sign(msg, k.secret_key);
  ReplayGuard guard;
  test::AllocCounter counter;
  const Digest d = job_digest(job);
  const bool ok = verify(link::commit_message(test::test_cell(), 1, job.size(), 2, 3, d), s, k.public_key);
  const bool fresh = guard.accept(3);
  EXPECT_EQ(counter.count(), 0);
  EXPECT_TRUE(ok);
  EXPECT_TRUE(fresh);
}

// The answers are signed with libsodium's multi-part API, which is Ed25519ph (RFC 8032 5.1,
// SHA-512 prehash, empty context): its TEST abc vector.
TEST(AnswerSigning, LibsodiumMultiPartIsRfc8032Ed25519ph) {
  init_sodium();
  const auto seed = hex<32>("833fe62409237b9d62ec77587520911e9a759cec1d19755b7da901b96dca3d42");
  const auto want = hex<64>(
      "98a70222f0b8121aa9d30f813d683f809e462b469c7ff87639499bb94e6dae41"
      "31f85042463c2a355a2003d062adf5aaa10b8c61e636062aaad11c2a26083406");
  PublicKey pk{};
  SecretKey sk{};
  crypto_sign_seed_keypair(pk.data(), sk.data(), seed.data());
  EXPECT_EQ(to_hex(pk), "ec172b93ad5e563bf4932c70e1245034c35467ef2efd4d64ebf819683467e2bf");
  crypto_sign_state st;
  crypto_sign_init(&st);
  crypto_sign_update(&st, reinterpret_cast<const unsigned char*>("abc"), 3);
  Signature sig{};
  crypto_sign_final_create(&st, sig.data(), nullptr, sk.data());
  EXPECT_EQ(sig, want);
}

Bytes encoded_status(const std::string& state) {
  coweld_lcm::status_t m{};
  m.state_name = state;
  m.fault_text = "";
  m.boot_id = 7;
  m.answer_sequence = 3;
  Bytes b(static_cast<std::size_t>(m.getEncodedSize()));
  EXPECT_EQ(m.encode(b.data(), 0, static_cast<int>(b.size())), static_cast<int>(b.size()));
  return b;
}

TEST(AnswerSigning, SignedBytesVerifyAndAnyChangeFails) {
  init_sodium();
  const KeyPair k = generate_key_pair();
  const KeyPair other = generate_key_pair();
  Bytes b = encoded_status("Weld");
  EXPECT_FALSE(link::verify_answer(b, k.public_key)) << "unsigned: the zero signature";
  ASSERT_TRUE(link::sign_answer(b, k.secret_key));
  EXPECT_TRUE(link::verify_answer(b, k.public_key));
  EXPECT_FALSE(link::verify_answer(b, other.public_key));
  // Every byte counts: the fingerprint, each field, the signature itself.
  for (std::size_t i = 0; i < b.size(); ++i) {
    Bytes t = b;
    t[i] ^= 0x01;
    EXPECT_FALSE(link::verify_answer(t, k.public_key)) << "byte " << i;
  }
  Bytes longer = b;
  longer.push_back(0);
  EXPECT_FALSE(link::verify_answer(longer, k.public_key));
  EXPECT_FALSE(link::verify_answer(std::span(b).first(b.size() - 1), k.public_key));
  // The signature is over the tag and the bytes: not a plain Ed25519 signature of the bytes
  // (which another protocol might make), nor of a message without the tag.
  const std::span<const std::uint8_t> body = std::span(b).first(b.size() - kSignatureSize);
  Bytes plain = b;
  const Signature s = sign(body, k.secret_key);
  std::copy(s.begin(), s.end(), plain.end() - kSignatureSize);
  EXPECT_FALSE(link::verify_answer(plain, k.public_key));
  // Too short to hold a fingerprint and a signature: refused both ways, nothing written.
  Bytes tiny(link::kMinAnswerSize - 1, 0xAB);
  EXPECT_FALSE(link::sign_answer(tiny, k.secret_key));
  EXPECT_EQ(tiny, Bytes(link::kMinAnswerSize - 1, 0xAB));
  EXPECT_FALSE(link::verify_answer(tiny, k.public_key));
  EXPECT_FALSE(link::verify_answer({}, k.public_key));
}

TEST(AnswerSigning, RequestDigestIsTaggedBlake2bOfTheBytes) {
  init_sodium();
  const Bytes a = encoded_status("Idle");
  Bytes b = a;
  b.back() ^= 1;
  EXPECT_NE(link::request_digest(a), link::request_digest(b));
  EXPECT_EQ(link::request_digest(a), link::request_digest(a));
  Bytes tagged(link::kRequestTag.begin(), link::kRequestTag.end());
  tagged.insert(tagged.end(), a.begin(), a.end());
  EXPECT_EQ(link::request_digest(a), job_digest(tagged));
  EXPECT_NE(link::request_digest(a), job_digest(a));
}

TEST(AnswerSigning, SignAndVerifyDoNotAllocate) {
  init_sodium();
  const KeyPair k = generate_key_pair();
  Bytes b = encoded_status("Weld");
  test::AllocCounter counter;
  const bool signed_ok = link::sign_answer(b, k.secret_key);
  const bool ok = link::verify_answer(b, k.public_key);
  const Digest d = link::request_digest(b);
  EXPECT_EQ(counter.count(), 0);
  EXPECT_TRUE(signed_ok);
  EXPECT_TRUE(ok);
  EXPECT_NE(d, Digest{});
}

// What the comms thread pays per answer and the host per verification (printed; the bound is
// only a sanity check against a pathological slowdown).
TEST(AnswerSigning, CostPerStatusAndTelemetryMessage) {
  init_sodium();
  const KeyPair k = generate_key_pair();
  Bytes status = encoded_status("Weld");
  coweld_lcm::telemetry_t t{};
  t.robot_count = 3;
  t.q.assign(3, std::vector<double>(6, 0.1));
  t.q_cmd = t.wrench = t.internal_error = t.q;
  t.following_error.assign(3, 0.0);
  t.following_ratio.assign(3, 0.0);
  Bytes telemetry(static_cast<std::size_t>(t.getEncodedSize()));
  ASSERT_EQ(t.encode(telemetry.data(), 0, static_cast<int>(telemetry.size())), static_cast<int>(telemetry.size()));
  using Clock = std::chrono::steady_clock;
  const auto per_call_us = [](auto&& f) {
    const int n = 2000;
    const auto t0 = Clock::now();
    for (int i = 0; i < n; ++i) f();
    return std::chrono::duration<double, std::micro>(Clock::now() - t0).count() / n;
  };
  bool all = true;
  for (Bytes* b : {&status, &telemetry}) {
    const double sign_us = per_call_us([&] { all = link::sign_answer(*b, k.secret_key) && all; });
    const double verify_us = per_call_us([&] { all = link::verify_answer(*b, k.public_key) && all; });
    std::printf("answer of %zu bytes: sign %.1f us, verify %.1f us\n", b->size(), sign_us, verify_us);
    EXPECT_LT(sign_us, 5000.0);
    EXPECT_LT(verify_us, 5000.0);
  }
  EXPECT_TRUE(all);
}

TEST(AnswerFreshness, NewerWithinAStartLaterAcrossStarts) {
  link::AnswerFreshness f;
  EXPECT_TRUE(f.accept({10, 5, 1000}));   // the first one a listener sees
  EXPECT_FALSE(f.accept({10, 5, 2000}));  // the same answer again (a replay)
  EXPECT_FALSE(f.accept({10, 4, 3000}));  // an older one of this start, whatever its clock
  EXPECT_TRUE(f.accept({10, 6, 900}));    // within a start the number decides, not the clock
  EXPECT_FALSE(f.accept({11, 99, 800}));  // another start, signed earlier: an old start replayed
  EXPECT_TRUE(f.accept({12, 1, 5000}));   // the controller restarted: its clock is later
  EXPECT_EQ(f.last().boot_id, 12u);
  EXPECT_FALSE(f.accept({10, 7, 4000}));  // the earlier start's answers are now all stale
  EXPECT_TRUE(f.accept({12, 2, 5001}));
}

}  // namespace
}  // namespace coweld
