// EtherDAQ wire format against hand-written big-endian byte buffers (the reference is the
// byte layout itself, not our encoder), and counts <-> N / N m scaling.

#include "common/fieldbus/etherdaq_protocol.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace coweld::etherdaq {
namespace {

using Bytes8 = std::array<std::uint8_t, kRequestSize>;
using Bytes36 = std::array<std::uint8_t, kRecordSize>;

Bytes8 encoded(const Request& r) {
  Bytes8 b{};
  encode(r, b);
  return b;
}

TEST(EtherDaqRequest, StartStreamingBytes) {
  // header 0x1234, command 0x0002, count 10 (0x0000000A)
  const Bytes8 want{0x12, 0x34, 0x00, 0x02, 0x00, 0x00, 0x00, 0x0A};
  EXPECT_EQ(encoded(start_request(10)), want);
  const Bytes8 infinite{0x12, 0x34, 0x00, 0x02, 0x00, 0x00, 0x00, 0x00};
  EXPECT_EQ(encoded(start_request()), infinite);
}

TEST(EtherDaqRequest, CommandCodesAndDataBytes) {
  EXPECT_EQ(encoded(stop_request()), (Bytes8{0x12, 0x34, 0x00, 0x00, 0, 0, 0, 0}));
  EXPECT_EQ(encoded(bias_request(true)), (Bytes8{0x12, 0x34, 0x00, 0x42, 0, 0, 0, 0xFF}));
  EXPECT_EQ(encoded(bias_request(false)), (Bytes8{0x12, 0x34, 0x00, 0x42, 0, 0, 0, 0x00}));
  EXPECT_EQ(encoded(filter_request(Filter::kHz15)), (Bytes8{0x12, 0x34, 0x00, 0x81, 0, 0, 0, 4}));
  // 1 kHz: period 1 ms; 100 Hz: 10 ms.
  EXPECT_EQ(encoded(speed_request(1000.0)), (Bytes8{0x12, 0x34, 0x00, 0x82, 0, 0, 0, 1}));
  EXPECT_EQ(encoded(speed_request(100.0)), (Bytes8{0x12, 0x34, 0x00, 0x82, 0, 0, 0, 10}));
  // All four data bytes are big-endian (a 16-bit-only packer would get this wrong).
  EXPECT_EQ(encoded({Command::kStartStreaming, 0x01020304u}),
            (Bytes8{0x12, 0x34, 0x00, 0x02, 0x01, 0x02, 0x03, 0x04}));
}

TEST(EtherDaqRequest, DecodeHandMadeAndRejectBadOnes) {
  const Bytes8 bytes{0x12, 0x34, 0x00, 0x82, 0x00, 0x00, 0x01, 0x00};
  Request r;
  ASSERT_EQ(decode(bytes, r), DecodeStatus::kOk);
  EXPECT_EQ(r.command, Command::kSetSpeed);
  EXPECT_EQ(r.data, 256u);

  const Bytes8 bad_header{0x34, 0x12, 0x00, 0x02, 0, 0, 0, 0};
  EXPECT_EQ(decode(bad_header, r), DecodeStatus::kBadHeader);
  const Bytes8 bad_command{0x12, 0x34, 0x00, 0x03, 0, 0, 0, 0};
  EXPECT_EQ(decode(bad_command, r), DecodeStatus::kUnknownCommand);
  const std::array<std::uint8_t, 7> short_one{0x12, 0x34, 0x00, 0x02, 0, 0, 0};
  EXPECT_EQ(decode(short_one, r), DecodeStatus::kWrongSize);
  const std::array<std::uint8_t, 9> long_one{0x12, 0x34, 0x00, 0x02, 0, 0, 0, 0, 0};
  EXPECT_EQ(decode(long_one, r), DecodeStatus::kWrongSize);
}

TEST(EtherDaqRequest, RoundTripEveryCommand) {
  for (Command c : {Command::kStop, Command::kStartStreaming, Command::kBias, Command::kSetFilter,
                    Command::kSetSpeed}) {
    const Request in{c, 0xA1B2C3D4u};
    Request out;
    ASSERT_EQ(decode(encoded(in), out), DecodeStatus::kOk);
    EXPECT_EQ(out, in);
  }
}

TEST(EtherDaqRequest, SpeedDataIsWholeMilliseconds) {
  EXPECT_EQ(speed_data(1000.0), 1u);
  EXPECT_EQ(speed_data(500.0), 2u);
  EXPECT_EQ(speed_data(333.0), 3u);
  EXPECT_EQ(speed_data(5000.0), 1u);  // faster than the sensor can: clamped to 1 kHz
  EXPECT_EQ(speed_data(0.0), 0u);
  EXPECT_EQ(speed_data(-1.0), 0u);
  EXPECT_DOUBLE_EQ(rate_from_speed_data(4), 250.0);
  EXPECT_EQ(rate_from_speed_data(0), 0.0);
}

// A record written out by hand: hs 0x01020304, ft 0x0A0B0C0D, status 0, then
// Fx = 1, Fy = -1, Fz = 0x12345678, Tx = INT32_MIN, Ty = INT32_MAX, Tz = -100000.
const Bytes36 kRecordBytes{
    0x01, 0x02, 0x03, 0x04,  // hs_sequence
    0x0A, 0x0B, 0x0C, 0x0D,  // ft_sequence
    0x00, 0x00, 0x00, 0x00,  // status
    0x00, 0x00, 0x00, 0x01,  // Fx
    0xFF, 0xFF, 0xFF, 0xFF,  // Fy
    0x12, 0x34, 0x56, 0x78,  // Fz
    0x80, 0x00, 0x00, 0x00,  // Tx
    0x7F, 0xFF, 0xFF, 0xFF,  // Ty
    0xFF, 0xFE, 0x79, 0x60,  // Tz = -100000
};

TEST(EtherDaqRecord, DecodeHandMadeBigEndian) {
  Record r;
  ASSERT_EQ(decode(kRecordBytes, r), DecodeStatus::kOk);
  EXPECT_EQ(r.hs_sequence, 0x01020304u);
  EXPECT_EQ(r.ft_sequence, 0x0A0B0C0Du);
  EXPECT_EQ(r.status, 0u);
  EXPECT_EQ(r.counts[0], 1);
  EXPECT_EQ(r.counts[1], -1);
  EXPECT_EQ(r.counts[2], 0x12345678);
  EXPECT_EQ(r.counts[3], std::numeric_limits<std::int32_t>::min());
  EXPECT_EQ(r.counts[4], std::numeric_limits<std::int32_t>::max());
  EXPECT_EQ(r.counts[5], -100000);
}

TEST(EtherDaqRecord, EncodeMatchesHandMadeBytes) {
  Record r;
  r.hs_sequence = 0x01020304u;
  r.ft_sequence = 0x0A0B0C0Du;
  r.status = 0;
  r.counts = {1, -1, 0x12345678, std::numeric_limits<std::int32_t>::min(),
              std::numeric_limits<std::int32_t>::max(), -100000};
  Bytes36 out{};
  encode(r, out);
  EXPECT_EQ(out, kRecordBytes);
}

TEST(EtherDaqRecord, StatusWordBigEndian) {
  Bytes36 b = kRecordBytes;
  b[8] = 0x80;
  b[11] = 0x01;
  Record r;
  ASSERT_EQ(decode(b, r), DecodeStatus::kOk);
  EXPECT_EQ(r.status, 0x80000001u);
}

TEST(EtherDaqRecord, RejectsWrongSizes) {
  Record r;
  const std::vector<std::uint8_t> short_one(kRecordBytes.begin(), kRecordBytes.begin() + 35);
  EXPECT_EQ(decode(short_one, r), DecodeStatus::kWrongSize);
  std::vector<std::uint8_t> long_one(kRecordBytes.begin(), kRecordBytes.end());
  long_one.push_back(0);
  EXPECT_EQ(decode(long_one, r), DecodeStatus::kWrongSize);
  EXPECT_EQ(decode(std::span<const std::uint8_t>(), r), DecodeStatus::kWrongSize);
}

TEST(EtherDaqScaling, CountsPerUnit) {
  // Default calibration of the sample code: 10000 counts/N, 100000 counts/(N m).
  const std::array<std::int32_t, 6> c{12345, -20000, 1, 50000, -1, 250000};
  const Vec6 w = to_wrench(c, kDefaultCountsPerForce, kDefaultCountsPerTorque);
  EXPECT_DOUBLE_EQ(w[0], 1.2345);
  EXPECT_DOUBLE_EQ(w[1], -2.0);
  EXPECT_DOUBLE_EQ(w[2], 1e-4);
  EXPECT_DOUBLE_EQ(w[3], 0.5);
  EXPECT_DOUBLE_EQ(w[4], -1e-5);
  EXPECT_DOUBLE_EQ(w[5], 2.5);

  // A different calibration scales forces and torques independently.
  const Vec6 w2 = to_wrench(c, 1000.0, 2000.0);
  EXPECT_DOUBLE_EQ(w2[0], 12.345);
  EXPECT_DOUBLE_EQ(w2[3], 25.0);
}

TEST(EtherDaqScaling, ToCountsRoundsAndSaturates) {
  Vec6 w;
  w << 1.23456, -0.00004, -0.00016, 0.1234567, 1e9, -1e9;
  const auto c = to_counts(w, kDefaultCountsPerForce, kDefaultCountsPerTorque);
  EXPECT_EQ(c[0], 12346);
  EXPECT_EQ(c[1], 0);   // -0.4 -> 0
  EXPECT_EQ(c[2], -2);  // -1.6 -> -2
  EXPECT_EQ(c[3], 12346);
  EXPECT_EQ(c[4], std::numeric_limits<std::int32_t>::max());
  EXPECT_EQ(c[5], std::numeric_limits<std::int32_t>::min());

  // Halves round away from zero (exact binary halves, unit scale).
  Vec6 halves;
  halves << 0.5, -0.5, 2.5, -2.5, 1.5, 0.25;
  EXPECT_EQ(to_counts(halves, 1.0, 1.0), (std::array<std::int32_t, 6>{1, -1, 3, -3, 2, 0}));

  Vec6 nan = Vec6::Constant(std::numeric_limits<double>::quiet_NaN());
  for (std::int32_t v : to_counts(nan, 1.0, 1.0)) EXPECT_EQ(v, 0);
}

TEST(EtherDaqScaling, RoundTripWithinHalfACount) {
  Vec6 w;
  w << 12.3, -45.6, 789.0, -1.25, 3.5, -0.003;
  const auto c = to_counts(w, kDefaultCountsPerForce, kDefaultCountsPerTorque);
  const Vec6 back = to_wrench(c, kDefaultCountsPerForce, kDefaultCountsPerTorque);
  for (int i = 0; i < 3; ++i) EXPECT_LE(std::abs(back[i] - w[i]), 0.5 / kDefaultCountsPerForce);
  for (int i = 3; i < 6; ++i) EXPECT_LE(std::abs(back[i] - w[i]), 0.5 / kDefaultCountsPerTorque);
}

}  // namespace
}  // namespace coweld::etherdaq
