// Issue 18: one malformed message on an answer channel must not end the host. lcm-gen's
// decoders throw on a negative length (an ack's missing_count = -1, a status's string length),
// and LCM's C dispatch cannot carry an exception: `coweld upload` aborted on a 60-byte ack,
// `coweld status` and `monitor` died with "basic_string::_M_replace". Every host handler now
// decodes with link::decode_message, which refuses such bytes, and carries on. Answers are
// verified with the controller's key before they are decoded (answer_signing.hpp), so the
// malformed messages here are signed with it: what a faulty controller (or its stolen key)
// could send still cannot end the host.
#include "common/link/answer_signing.hpp"
#include "common/link/link_protocol.hpp"
#include "common/link/signing.hpp"
#include "host/link/job_uploader.hpp"
#include "host/link/lcm_decode.hpp"
#include "host/link/run_report.hpp"
#include "host/link/status_listener.hpp"
#include "support/test_cell.hpp"

#include <coweld_lcm/job_ack_t.hpp>
#include <coweld_lcm/status_t.hpp>
#include <lcm/lcm-cpp.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace coweld::link {
namespace {

using Bytes = std::vector<std::uint8_t>;

template <class T>
Bytes encode(const T& m) {
  Bytes b(static_cast<std::size_t>(m.getEncodedSize()));
  EXPECT_EQ(m.encode(b.data(), 0, static_cast<int>(b.size())), static_cast<int>(b.size()));
  return b;
}

/// The controller's key pair for these tests.
const KeyPair& controller() {
  static const KeyPair k = generate_key_pair();
  return k;
}

/// `b` signed as the controller signs an answer.
Bytes signed_answer(Bytes b) {
  EXPECT_TRUE(sign_answer(b, controller().secret_key));
  return b;
}

/// `b` with the test cell's id where every message carries it (bytes [8, 40)): an answer of
/// another cell would be ignored before it is verified or decoded.
Bytes of_test_cell(Bytes b) {
  if (b.size() >= 8 + kCellIdSize) std::copy(test::test_cell().bytes().begin(), test::test_cell().bytes().end(), b.begin() + 8);
  return b;
}

/// Overwrites the big-endian `width`-byte field that follows the big-endian `marker` (4 bytes).
void patch_after(Bytes& b, std::uint32_t marker, int width, std::uint32_t value) {
  const std::uint8_t m[4] = {static_cast<std::uint8_t>(marker >> 24), static_cast<std::uint8_t>(marker >> 16),
                             static_cast<std::uint8_t>(marker >> 8), static_cast<std::uint8_t>(marker)};
  const auto at = std::search(b.begin(), b.end(), m, m + 4);
  ASSERT_NE(at, b.end());
  auto p = at + 4;
  for (int i = width - 1; i >= 0; --i) *p++ = static_cast<std::uint8_t>(value >> (8 * i));
}

/// An ack of `upload_id` whose missing_count (after the marker missing_total) reads -1.
Bytes ack_with_negative_missing_count(std::int64_t upload_id) {
  coweld_lcm::job_ack_t ack{};
  test::test_cell().to_wire(ack.cell_id);
  ack.upload_id = upload_id;
  ack.state = coweld_lcm::job_ack_t::ACCEPTED;
  ack.missing_total = 0x5eedf00d;
  ack.missing_count = 0;
  ack.reason = "";
  Bytes b = encode(ack);
  patch_after(b, 0x5eedf00d, 2, 0xffff);
  return b;
}

/// A status whose fault_text length reads -1.
Bytes status_with_negative_text_length() {
  coweld_lcm::status_t s{};
  test::test_cell().to_wire(s.cell_id);
  s.state_name = "Idle";
  s.fault_text = "x";
  Bytes b = encode(s);
  // The string's int32 length is 2 ("x" + NUL): find it by its text and put -1 before it.
  const std::uint8_t text[] = {0, 0, 0, 2, 'x', 0};
  const auto at = std::search(b.begin(), b.end(), text, text + 6);
  EXPECT_NE(at, b.end());
  if (at != b.end()) std::fill(at, at + 4, 0xff);
  return b;
}

TEST(MalformedAnswers, DecodeMessageRefusesWhatLcmGenThrowsOn) {
  const Bytes ack = ack_with_negative_missing_count(7);
  coweld_lcm::job_ack_t raw;
  EXPECT_ANY_THROW(raw.decode(ack.data(), 0, static_cast<int>(ack.size())));  // why the helper exists
  coweld_lcm::job_ack_t decoded;
  EXPECT_FALSE(decode_message(ack.data(), ack.size(), decoded));
  const Bytes status = status_with_negative_text_length();
  coweld_lcm::status_t s;
  EXPECT_ANY_THROW(s.decode(status.data(), 0, static_cast<int>(status.size())));
  EXPECT_FALSE(decode_message(status.data(), status.size(), s));
  // A whole good message decodes; one byte short or long does not.
  coweld_lcm::job_ack_t good{};
  good.reason = "fine";
  const Bytes g = encode(good);
  EXPECT_TRUE(decode_message(g.data(), g.size(), decoded));
  EXPECT_EQ(decoded.reason, "fine");
  EXPECT_FALSE(decode_message(g.data(), g.size() - 1, decoded));
  Bytes longer = g;
  longer.push_back(0);
  EXPECT_FALSE(decode_message(longer.data(), longer.size(), decoded));
}

TEST(MalformedAnswers, UploaderCarriesOnPastAnAckThatDoesNotDecode) {
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  UploadOptions o;
  o.upload_id = 42;
  o.max_rounds = 2;
  o.ack_timeout = std::chrono::milliseconds(20);
  JobUploader uploader(lcm, test::test_cell(), generate_key_pair().secret_key, controller().public_key, o);
  const Bytes bad = signed_answer(ack_with_negative_missing_count(42));
  ASSERT_TRUE(verify_answer(bad, controller().public_key));
  for (int i = 0; i < 3; ++i) ASSERT_EQ(lcm.publish(kAckChannel, bad.data(), static_cast<unsigned>(bad.size())), 0);
  const Bytes job(1000, 0x11);
  const UploadResult r = uploader.upload(job, 1);
  EXPECT_EQ(r.outcome, UploadOutcome::kNoAnswer) << r.reason;
  EXPECT_EQ(r.acks_received, 0u);
}

TEST(MalformedAnswers, StatusListenerCountsTheBadStatusAndTakesTheNextGoodOne) {
  lcm::LCM lcm("memq://");
  ASSERT_TRUE(lcm.good());
  StatusListener listener(lcm, test::test_cell(), controller().public_key, true);
  const Bytes bad = signed_answer(status_with_negative_text_length());
  ASSERT_EQ(lcm.publish(kStatusChannel, bad.data(), static_cast<unsigned>(bad.size())), 0);
  coweld_lcm::status_t good{};
  test::test_cell().to_wire(good.cell_id);
  good.state_name = "Idle";
  good.fault_text = "";
  good.state = 1;
  const Bytes g = signed_answer(encode(good));
  ASSERT_EQ(lcm.publish(kStatusChannel, g.data(), static_cast<unsigned>(g.size())), 0);
  const Bytes garbage = signed_answer(of_test_cell(Bytes(200, 0xff)));  // the signature after the cell id
  ASSERT_EQ(lcm.publish(kTelemetryChannel, garbage.data(), static_cast<unsigned>(garbage.size())), 0);
  const Bytes short_garbage = of_test_cell(Bytes(60, 0xff));  // too short to carry a signature: forged, not undecodable
  ASSERT_EQ(lcm.publish(kTelemetryChannel, short_garbage.data(), static_cast<unsigned>(short_garbage.size())), 0);
  const auto s = listener.wait(1.0);
  ASSERT_TRUE(s.has_value());
  EXPECT_EQ(s->state_name, "Idle");
  EXPECT_EQ(listener.undecodable(), 1u);
  EXPECT_FALSE(listener.wait(0.05).has_value());  // the garbage telemetry: counted, never taken
  EXPECT_EQ(listener.undecodable(), 2u);
  EXPECT_EQ(listener.forged(), 1u);
  EXPECT_FALSE(listener.telemetry().has_value());
}

/// `b` with the int32 length before the string `text` (as encoded: text + NUL) set to `value`.
void patch_string_length(Bytes& b, const std::string& text, std::uint32_t value) {
  Bytes needle{static_cast<std::uint8_t>((text.size() + 1) >> 24), static_cast<std::uint8_t>((text.size() + 1) >> 16),
               static_cast<std::uint8_t>((text.size() + 1) >> 8), static_cast<std::uint8_t>(text.size() + 1)};
  needle.insert(needle.end(), text.begin(), text.end());
  needle.push_back(0);
  const auto at = std::search(b.begin(), b.end(), needle.begin(), needle.end());
  ASSERT_NE(at, b.end()) << text;
  for (int i = 0; i < 4; ++i) at[i] = static_cast<std::uint8_t>(value >> (8 * (3 - i)));
}

// Found by tests/fuzz/fuzz_host_answers: a string length of INT32_MIN. lcm-gen's decoder checks
// length > remaining (false for a negative one) and then assigns length - 1 bytes: for -1 that
// is a huge size_t and std::string throws (the issue 18 case, caught), but INT32_MIN - 1
// overflows int and wraps to INT32_MAX, and assign copies 2 GiB from a message of a few
// hundred bytes: a crash no catch stops, in coweld upload (the ack's reason), status / monitor
// and report (the status's two strings; a log file needs no signature at all).
TEST(MalformedAnswers, DecodeMessageRefusesAStringLengthOfInt32Min) {
  coweld_lcm::job_ack_t ack{};
  ack.upload_id = 7;
  ack.missing_count = 2;
  ack.missing = {3, 4};
  ack.reason = "why";
  Bytes a = encode(ack);
  coweld_lcm::job_ack_t decoded;
  ASSERT_TRUE(decode_message(a.data(), a.size(), decoded));
  EXPECT_EQ(decoded.reason, "why");
  patch_string_length(a, "why", 0x80000000u);
  EXPECT_FALSE(decode_message(a.data(), a.size(), decoded));

  coweld_lcm::status_t st{};
  st.state_name = "Weld";
  st.fault_text = "joint limit";
  const Bytes good = encode(st);
  coweld_lcm::status_t s;
  ASSERT_TRUE(decode_message(good.data(), good.size(), s));
  EXPECT_EQ(s.state_name, "Weld");
  EXPECT_EQ(s.fault_text, "joint limit");
  for (const std::string& field : {std::string("Weld"), std::string("joint limit")}) {
    Bytes bad = good;
    patch_string_length(bad, field, 0x80000000u);
    EXPECT_FALSE(decode_message(bad.data(), bad.size(), s)) << field;
    bad = good;
    patch_string_length(bad, field, 0);  // LCM writes the NUL: a length is at least 1
    EXPECT_FALSE(decode_message(bad.data(), bad.size(), s)) << field;
  }
}

// Found by tests/fuzz/fuzz_lcm_log: `coweld report` summed a recorded status's four link
// counters in int64, so a log (an untrusted file) whose counters are large overflowed a signed
// integer (undefined behaviour; in practice a negative "link messages rejected"). The sum now
// saturates.
TEST(MalformedAnswers, ReportSaturatesTheLinkCountersOfALog) {
  RunLog log;
  coweld_lcm::status_t s{};
  s.state_name = "Idle";
  s.fault_text = "";
  s.link_unsigned = 5495623262700018834;
  s.link_forged = 4995708431131213824;
  s.link_replayed = 1;
  log.status.push_back(s);
  EXPECT_EQ(run_metrics(log).link_rejected, std::numeric_limits<long>::max());
  log.status.back().link_unsigned = 2;
  log.status.back().link_forged = 3;
  log.status.back().link_replayed = 4;
  log.status.back().link_truncated = 5;
  EXPECT_EQ(run_metrics(log).link_rejected, 14);
}

}  // namespace
}  // namespace coweld::link
