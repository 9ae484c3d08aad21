// CiA 402 / CiA 301 constants: statusword and controlword decoding against the standard's
// tables (written here as bit patterns, a second formulation), COB-IDs, frame layouts
// against hand-made byte buffers.
#include "common/fieldbus/canopen_sdo.hpp"
#include "common/fieldbus/cia402.hpp"

#include <gtest/gtest.h>

#include <array>
#include <string_view>
#include <vector>

namespace coweld::cia402 {
namespace {

// Pattern over the listed bits, most significant first; 'x' = don't care.
bool matches(std::uint16_t word, std::string_view pattern, const std::vector<int>& bits) {
  for (std::size_t k = 0; k < pattern.size(); ++k) {
    if (pattern[k] == 'x') continue;
    const bool bit = (word >> bits[k]) & 1u;
    if (bit != (pattern[k] == '1')) return false;
  }
  return true;
}

struct StatusRow {
  PowerState state;
  std::string_view pattern;  // bits 6 5 3 2 1 0 (CiA 402, statusword state coding)
};
constexpr std::array<StatusRow, 8> kStatusTable{{
    {PowerState::kNotReadyToSwitchOn, "0x0000"},
    {PowerState::kSwitchOnDisabled, "1x0000"},
    {PowerState::kReadyToSwitchOn, "010001"},
    {PowerState::kSwitchedOn, "010011"},
    {PowerState::kOperationEnabled, "010111"},
    {PowerState::kQuickStopActive, "000111"},
    {PowerState::kFaultReactionActive, "0x1111"},
    {PowerState::kFault, "0x1000"},
}};

TEST(Cia402Statusword, DecodesEveryStateOfTheTable) {
  // Typical words of real drives (bit 4 voltage, bit 9 remote, high bits vary).
  struct Case {
    std::uint16_t sw;
    PowerState state;
  };
  const Case cases[] = {
      {0x0000, PowerState::kNotReadyToSwitchOn}, {0x0020, PowerState::kNotReadyToSwitchOn},
      {0x0040, PowerState::kSwitchOnDisabled},   {0x0250, PowerState::kSwitchOnDisabled},
      {0x0060, PowerState::kSwitchOnDisabled},   {0x0021, PowerState::kReadyToSwitchOn},
      {0x0231, PowerState::kReadyToSwitchOn},    {0x0023, PowerState::kSwitchedOn},
      {0x0233, PowerState::kSwitchedOn},         {0x0027, PowerState::kOperationEnabled},
      {0x1637, PowerState::kOperationEnabled},   {0x3237, PowerState::kOperationEnabled},
      {0x0007, PowerState::kQuickStopActive},    {0x0217, PowerState::kQuickStopActive},
      {0x000F, PowerState::kFaultReactionActive}, {0x002F, PowerState::kFaultReactionActive},
      {0x0008, PowerState::kFault},              {0x0218, PowerState::kFault},
      {0x0028, PowerState::kFault},              {0x0001, PowerState::kUnknown},
      {0x0041, PowerState::kUnknown},            {0x0003, PowerState::kUnknown},
  };
  for (const Case& c : cases)
    EXPECT_EQ(decode_statusword(c.sw), c.state) << std::hex << "statusword 0x" << c.sw;
}

TEST(Cia402Statusword, AgreesWithThePatternTableForAllWords) {
  const std::vector<int> bits{6, 5, 3, 2, 1, 0};
  for (unsigned w = 0; w <= 0xFFFF; ++w) {
    const auto sw = static_cast<std::uint16_t>(w);
    int hits = 0;
    PowerState expected = PowerState::kUnknown;
    for (const StatusRow& row : kStatusTable)
      if (matches(sw, row.pattern, bits)) {
        ++hits;
        expected = row.state;
      }
    ASSERT_LE(hits, 1) << "table rows overlap at 0x" << std::hex << w;
    ASSERT_EQ(decode_statusword(sw), expected) << "statusword 0x" << std::hex << w;
  }
}

TEST(Cia402Statusword, CanonicalBitsRoundTrip) {
  for (const StatusRow& row : kStatusTable) {
    EXPECT_EQ(decode_statusword(statusword_bits(row.state)), row.state) << to_string(row.state);
    // The drive ORs in bits 7..15 (remote, target reached, CSP bits): the state must survive.
    EXPECT_EQ(decode_statusword(statusword_bits(row.state) | 0xFF80), row.state) << to_string(row.state);
  }
  EXPECT_EQ(decode_statusword(statusword_bits(PowerState::kUnknown)), PowerState::kUnknown);
  EXPECT_STREQ(to_string(PowerState::kOperationEnabled), "Operation enabled");
  EXPECT_STREQ(to_string(PowerState::kQuickStopActive), "Quick stop active");
}

TEST(Cia402Controlword, AgreesWithTheCommandTable) {
  // Device control commands, bits 7 3 2 1 0 (CiA 402). With bit 7 clear the five rows are
  // disjoint and cover every word; bit 7 set is "fault reset".
  struct Row {
    Command command;
    std::string_view pattern;
  };
  const Row table[] = {
      {Command::kShutdown, "0x110"},        {Command::kSwitchOn, "00111"},
      {Command::kEnableOperation, "01111"}, {Command::kDisableVoltage, "0xx0x"},
      {Command::kQuickStop, "0x01x"},
  };
  const std::vector<int> bits{7, 3, 2, 1, 0};
  for (unsigned w = 0; w < 0x80; ++w) {
    int hits = 0;
    Command expected{};
    for (const Row& r : table)
      if (matches(static_cast<std::uint16_t>(w), r.pattern, bits)) {
        ++hits;
        expected = r.command;
      }
    ASSERT_EQ(hits, 1) << "controlword 0x" << std::hex << w;
    EXPECT_EQ(decode_controlword(static_cast<std::uint16_t>(w)), expected) << std::hex << w;
    EXPECT_EQ(decode_controlword(static_cast<std::uint16_t>(w | 0x80)), Command::kFaultReset);
  }
  EXPECT_EQ(decode_controlword(kCmdShutdown), Command::kShutdown);
  EXPECT_EQ(decode_controlword(kCmdSwitchOn), Command::kSwitchOn);
  EXPECT_EQ(decode_controlword(kCmdEnableOperation), Command::kEnableOperation);
  EXPECT_EQ(decode_controlword(kCmdDisableVoltage), Command::kDisableVoltage);
  EXPECT_EQ(decode_controlword(kCmdQuickStop), Command::kQuickStop);
  EXPECT_EQ(decode_controlword(kCmdFaultReset), Command::kFaultReset);
  EXPECT_EQ(static_cast<int>(Mode::kCyclicSyncPosition), 8);
}

TEST(Cia402Cob, IdsAndClassification) {
  EXPECT_EQ(kCobNmt, 0x000);
  EXPECT_EQ(kCobSync, 0x080);
  EXPECT_EQ(cob_emcy(5), 0x085);
  EXPECT_EQ(cob_tpdo1(5), 0x185);
  EXPECT_EQ(cob_rpdo1(5), 0x205);
  EXPECT_EQ(cob_sdo_tx(5), 0x585);
  EXPECT_EQ(cob_sdo_rx(5), 0x605);
  EXPECT_EQ(cob_heartbeat(127), 0x77F);
  struct Case {
    std::uint16_t id;
    CobKind kind;
    std::uint8_t node;
  };
  const Case cases[] = {
      {0x000, CobKind::kNmt, 0},   {0x080, CobKind::kSync, 0},       {0x081, CobKind::kEmcy, 1},
      {0x0FF, CobKind::kEmcy, 127}, {0x183, CobKind::kTpdo1, 3},     {0x206, CobKind::kRpdo1, 6},
      {0x584, CobKind::kSdoTx, 4}, {0x604, CobKind::kSdoRx, 4},      {0x708, CobKind::kHeartbeat, 8},
      {0x100, CobKind::kOther, 0}, {0x280, CobKind::kOther, 0},      {0x001, CobKind::kOther, 0},
      {0x700, CobKind::kOther, 0}, {0x181 + 0x100, CobKind::kOther, 0},  // TPDO2: not used
  };
  for (const Case& c : cases) {
    const CobId cob = classify_cob(c.id);
    EXPECT_EQ(cob.kind, c.kind) << std::hex << c.id;
    EXPECT_EQ(cob.node, c.node) << std::hex << c.id;
  }
}

void expect_bytes(const CanFrame& f, std::uint16_t id, std::vector<std::uint8_t> bytes) {
  EXPECT_EQ(f.id, id);
  ASSERT_EQ(f.dlc, bytes.size());
  for (std::size_t i = 0; i < bytes.size(); ++i) EXPECT_EQ(f.data[i], bytes[i]) << "byte " << i;
}

TEST(Cia402Frames, LayoutsMatchHandMadeBytes) {
  expect_bytes(make_nmt(NmtCommand::kStart, 0), 0x000, {0x01, 0x00});
  expect_bytes(make_nmt(NmtCommand::kResetNode, 7), 0x000, {0x81, 0x07});
  expect_bytes(make_sync(), 0x080, {});
  // controlword 0x000F, target -2 counts (two's complement, little-endian)
  expect_bytes(make_rpdo1(3, {0x000F, -2}), 0x203, {0x0F, 0x00, 0xFE, 0xFF, 0xFF, 0xFF});
  expect_bytes(make_tpdo1(3, {0x1637, 0x12345678}), 0x183, {0x37, 0x16, 0x78, 0x56, 0x34, 0x12});
  expect_bytes(make_heartbeat(2, NmtState::kOperational), 0x702, {0x05});
  expect_bytes(make_emcy(2, {0x2310, 0x03}), 0x082, {0x10, 0x23, 0x03, 0, 0, 0, 0, 0});
  expect_bytes(make_sdo_download(4, 0x6060, 0, 8, 1), 0x604, {0x2F, 0x60, 0x60, 0x00, 0x08, 0, 0, 0});
  expect_bytes(make_sdo_download_ack(4, 0x6060, 0), 0x584, {0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0});
  expect_bytes(make_sdo_abort(4, 0x6061, 0, kAbortNoObject), 0x584,
               {0x80, 0x61, 0x60, 0x00, 0x00, 0x00, 0x02, 0x06});
}

TEST(Cia402Frames, ParsersInvertTheBuilders) {
  const auto tpdo = parse_tpdo1(make_tpdo1(9, {0x0237, -123456}));
  ASSERT_TRUE(tpdo);
  EXPECT_EQ(tpdo->statusword, 0x0237);
  EXPECT_EQ(tpdo->actual, -123456);
  const auto rpdo = parse_rpdo1(make_rpdo1(9, {0x0007, 2147483647}));
  ASSERT_TRUE(rpdo);
  EXPECT_EQ(rpdo->controlword, 0x0007);
  EXPECT_EQ(rpdo->target, 2147483647);
  EXPECT_EQ(parse_heartbeat(make_heartbeat(1, NmtState::kPreOperational)), NmtState::kPreOperational);
  EXPECT_EQ(parse_heartbeat(make_heartbeat(1, NmtState::kBootUp)), NmtState::kBootUp);
  const auto emcy = parse_emcy(make_emcy(1, {kEmcyFollowingError, 0x20}));
  ASSERT_TRUE(emcy);
  EXPECT_EQ(emcy->code, 0x8611);
  EXPECT_EQ(emcy->error_register, 0x20);
  const auto ack = parse_sdo_server_reply(make_sdo_download_ack(1, 0x6060, 0));
  ASSERT_TRUE(ack);
  EXPECT_EQ(ack->kind, SdoReplyKind::kDownloadAck);
  EXPECT_EQ(ack->index, 0x6060);
  const auto abort = parse_sdo_server_reply(make_sdo_abort(1, 0x6060, 0, kAbortValueRange));
  ASSERT_TRUE(abort);
  EXPECT_EQ(abort->kind, SdoReplyKind::kAbort);
  EXPECT_EQ(abort->abort_code, kAbortValueRange);
  // Wrong lengths are refused.
  CanFrame short_pdo = make_tpdo1(1, {});
  short_pdo.dlc = 4;
  EXPECT_FALSE(parse_tpdo1(short_pdo));
  CanFrame bad_hb = make_heartbeat(1, NmtState::kOperational);
  bad_hb.data[0] = 0x33;
  EXPECT_FALSE(parse_heartbeat(bad_hb));
}

}  // namespace
}  // namespace coweld::cia402
