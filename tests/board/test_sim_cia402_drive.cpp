// The simulated CiA 402 drive (board/sim/sim_cia402_drive) held to CiA 301 / 402 from the
// master's end of an in-process bus: boot-up and the factory state (predefined connection
// set, event-driven TPDO1 of the statusword), every SDO abort code it promises, the PDO
// remapping rules, the whole default_drive_setup() list written and read back, the segmented
// upload of 0x1008, heartbeat producer and consumer (each 0x6007 reaction), the quick-stop and
// disable-operation ramps against v^2 / 2a, CSP without 0x60C2, power cycle and resets, each
// SimDriveFaultKind, and a job's worth of CSP cycles (SYNC first, RPDO1 after) that allocate
// nothing.

#include "board/sim/inproc_can_bus.hpp"
#include "board/sim/sim_cia402_drive.hpp"
#include "common/fieldbus/canopen_sdo.hpp"
#include "common/fieldbus/cia402.hpp"
#include "common/fieldbus/drive_setup.hpp"
#include "support/alloc_counter.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace coweld::sim {
namespace {

using cia402::NmtCommand;
using cia402::NmtState;
using cia402::ObjType;
using cia402::PowerState;

constexpr std::uint8_t kNode = 5;
constexpr std::uint8_t kMasterNode = 127;
constexpr double kPeriod = 0.004;  // SYNC period = interpolation period of the setup list
constexpr std::int32_t kStart = 1000;
constexpr std::uint32_t kNoReply = 0xFFFFFFFFu;
constexpr std::uint32_t kQuickStopDecel = 200000;  // counts/s^2
constexpr std::uint32_t kProfileDecel = 100000;

struct Rx {
  double t = 0;
  CanFrame f;
};

SimDriveConfig drive_config() {
  SimDriveConfig c;
  c.node = kNode;
  c.initial_counts = kStart;
  c.counts_per_rev = 1u << 20;
  return c;
}

cia402::DriveSetupParams setup_params() {
  cia402::DriveSetupParams p;
  p.node = kNode;
  p.master_node = kMasterNode;
  p.period = kPeriod;
  p.heartbeat_period = 0.05;
  p.master_heartbeat_timeout = 0.15;
  p.quick_stop_deceleration = kQuickStopDecel;
  p.profile_deceleration = kProfileDecel;
  p.following_window = 20000;
  p.following_timeout_ms = 100;
  p.limits = true;
  p.limit_min = -10000000;
  p.limit_max = 10000000;
  return p;
}

/// The master's end: one drive on an in-process bus, every frame it sends logged with the time.
class Bench {
 public:
  explicit Bench(const SimDriveConfig& c = drive_config()) : drives(bus.device()) {
    EXPECT_TRUE(drives.add(c));
    advance(kPeriod);  // power on
  }

  SimCia402Drive& d() { return drives.drive(0); }

  void advance(double dt) {
    t += dt;
    drives.step(t);
    CanFrame f;
    while (bus.master().receive(f) == CanStatus::kOk) log.push_back({t, f});
  }
  void send(const CanFrame& f) { ASSERT_EQ(bus.master().send(f), CanStatus::kOk); }

  std::vector<Rx> frames(std::uint16_t id, std::size_t from = 0) const {
    std::vector<Rx> out;
    for (std::size_t i = from; i < log.size(); ++i)
      if (log[i].f.id == id) out.push_back(log[i]);
    return out;
  }
  std::vector<cia402::Emcy> emcys(std::size_t from = 0) const {
    std::vector<cia402::Emcy> out;
    for (const Rx& r : frames(cia402::cob_emcy(kNode), from)) out.push_back(*cia402::parse_emcy(r.f));
    return out;
  }

  /// One SDO request and the drive's answer (after one step), if any.
  std::optional<cia402::SdoServerReply> sdo(const CanFrame& request) {
    const std::size_t from = log.size();
    send(request);
    advance(1e-3);
    const std::vector<Rx> r = frames(cia402::cob_sdo_tx(kNode), from);
    if (r.empty()) return std::nullopt;
    EXPECT_EQ(r.size(), 1u);
    return cia402::parse_sdo_server_reply(r.front().f);
  }
  /// 0 = acknowledged, else the abort code (kNoReply: no answer).
  std::uint32_t write(std::uint16_t index, std::uint8_t sub, std::uint32_t value, std::uint8_t size) {
    const auto r = sdo(cia402::make_sdo_download(kNode, index, sub, value, size));
    if (!r) return kNoReply;
    if (r->kind == cia402::SdoReplyKind::kAbort) {
      EXPECT_EQ(r->index, index);
      EXPECT_EQ(r->subindex, sub);
      return r->abort_code;
    }
    EXPECT_EQ(r->kind, cia402::SdoReplyKind::kDownloadAck);
    return 0;
  }
  std::uint32_t write(const cia402::ObjWrite& w) {
    return write(w.index, w.sub, w.value, cia402::size_of(w.type));
  }
  /// 0 = value read (expedited), else the abort code.
  std::uint32_t read(std::uint16_t index, std::uint8_t sub, std::uint32_t& value) {
    const auto r = sdo(cia402::make_sdo_upload_request(kNode, index, sub));
    if (!r) return kNoReply;
    if (r->kind == cia402::SdoReplyKind::kAbort) return r->abort_code;
    EXPECT_EQ(r->kind, cia402::SdoReplyKind::kUploadExpedited);
    value = r->value;
    return 0;
  }
  std::uint32_t value(std::uint16_t index, std::uint8_t sub) {
    std::uint32_t v = 0;
    EXPECT_EQ(read(index, sub, v), 0u) << std::hex << index << ":" << int(sub);
    return v;
  }
  void nmt(NmtCommand c) {
    send(cia402::make_nmt(c, kNode));
    advance(1e-3);
  }

  /// Write the whole list default_drive_setup() produces, each acknowledged.
  void configure(const cia402::DriveSetupParams& p = setup_params()) {
    cia402::DriveObjectList list;
    ASSERT_TRUE(cia402::default_drive_setup(p, list));
    for (std::size_t i = 0; i < list.count; ++i)
      ASSERT_EQ(write(list.items[i]), 0u)
          << "item " << i << " " << std::hex << list.items[i].index << ":" << int(list.items[i].sub);
  }

  /// A master cycle: SYNC first, then RPDO1 (controlword, target), then the period passes.
  void cycle(std::uint16_t cw, std::int32_t target, bool heartbeat = false) {
    send(cia402::make_sync());
    send(cia402::make_rpdo1(kNode, {cw, target}));
    if (heartbeat) send(cia402::make_heartbeat(kMasterNode, NmtState::kOperational));
    advance(kPeriod);
  }
  /// Shutdown, switch on, enable operation with target = actual (configured, operational).
  void enable(bool heartbeat = false) {
    for (const std::uint16_t cw : {cia402::kCmdShutdown, cia402::kCmdSwitchOn, cia402::kCmdEnableOperation})
      for (int k = 0; k < 3; ++k) cycle(cw, d().actual(), heartbeat);
    ASSERT_EQ(d().state(), PowerState::kOperationEnabled);
  }
  /// Move at `step` counts per cycle for n cycles; returns the last target sent.
  std::int32_t move(std::int32_t step, int n, bool heartbeat = false) {
    std::int32_t x = d().target();
    for (int k = 0; k < n; ++k) cycle(cia402::kCmdEnableOperation, x += step, heartbeat);
    return x;
  }

  InprocCanBus bus;
  SimCia402Drives drives;
  std::vector<Rx> log;
  double t = 0;
};

// ---- boot-up and factory state -----------------------------------------------------------------

TEST(SimCia402Drive, SendsBootUpAtPowerOnAndStaysSilentWithTheFactoryHeartbeat) {
  Bench b;
  const std::vector<Rx> hb = b.frames(cia402::cob_heartbeat(kNode));
  ASSERT_EQ(hb.size(), 1u);
  EXPECT_EQ(hb[0].f.dlc, 1);
  EXPECT_EQ(hb[0].f.data[0], 0x00);
  EXPECT_EQ(b.d().nmt(), NmtState::kPreOperational);
  EXPECT_EQ(b.d().state(), PowerState::kSwitchOnDisabled);
  for (int k = 0; k < 500; ++k) b.advance(1e-3);
  EXPECT_EQ(b.frames(cia402::cob_heartbeat(kNode)).size(), 1u);  // 0x1017 = 0
  EXPECT_TRUE(b.log.size() == 1u) << b.log.size();
}

TEST(SimCia402Drive, FactoryDictionaryIsThePredefinedConnectionSet) {
  SimDriveConfig c = drive_config();
  c.serial = 0;
  Bench b(c);
  EXPECT_EQ(b.value(0x1000, 0), 0x00020192u);
  EXPECT_EQ(b.value(0x1018, 0), 4u);
  EXPECT_EQ(b.value(0x1018, 1), kSimDriveVendor);
  EXPECT_EQ(b.value(0x1018, 2), kSimDriveProduct);
  EXPECT_EQ(b.value(0x1018, 3), kSimDriveRevision);
  EXPECT_EQ(b.value(0x1018, 4), kNode);  // serial 0 = the node id
  EXPECT_EQ(b.value(0x1400, 1), 0x205u);
  EXPECT_EQ(b.value(0x1400, 2), 255u);
  EXPECT_EQ(b.value(0x1600, 0), 1u);
  EXPECT_EQ(b.value(0x1600, 1), 0x60400010u);
  EXPECT_EQ(b.value(0x1800, 1), 0x185u);
  EXPECT_EQ(b.value(0x1800, 2), 255u);
  EXPECT_EQ(b.value(0x1A00, 0), 1u);
  EXPECT_EQ(b.value(0x1A00, 1), 0x60410010u);
  EXPECT_EQ(b.value(0x1017, 0), 0u);
  EXPECT_EQ(b.value(0x1016, 1), 0u);
  EXPECT_EQ(b.value(0x1006, 0), 0u);
  EXPECT_EQ(b.value(0x6060, 0), 0u);
  EXPECT_EQ(b.value(0x6061, 0), 0u);
  EXPECT_EQ(b.value(0x60C2, 1), 0u);
  EXPECT_EQ(b.value(0x60C2, 2), 0u);
  EXPECT_EQ(b.value(0x6007, 0), 1u);
  EXPECT_EQ(b.value(0x605A, 0), 2u);
  EXPECT_EQ(b.value(0x605C, 0), 1u);
  EXPECT_EQ(b.value(0x6065, 0), 5000u);
  EXPECT_EQ(b.value(0x607D, 1), 0u);
  EXPECT_EQ(b.value(0x607D, 2), 0u);
  EXPECT_EQ(b.value(0x6502, 0), 0xA1u);
  EXPECT_EQ(b.value(0x608F, 1), 1u << 20);
  EXPECT_EQ(b.value(0x6092, 1), 1u << 20);
  EXPECT_EQ(b.value(0x6092, 2), 1u);
  EXPECT_EQ(b.value(0x6064, 0), static_cast<std::uint32_t>(kStart));
  EXPECT_EQ(b.value(0x6041, 0), 0x0240u);  // Switch on disabled, remote
}

TEST(SimCia402Drive, FactoryTpdo1IsTheStatuswordSentOnChangeAndRpdo1AppliesAtOnce) {
  Bench b;
  const std::uint16_t tpdo = cia402::cob_tpdo1(kNode);
  b.nmt(NmtCommand::kStart);
  std::vector<Rx> t = b.frames(tpdo);
  ASSERT_EQ(t.size(), 1u);  // once on entering Operational
  EXPECT_EQ(t[0].f.dlc, 2);
  EXPECT_EQ(cia402::load_le16(t[0].f.data.data()), 0x0240);
  for (int k = 0; k < 5; ++k) {
    b.send(cia402::make_sync());
    b.advance(kPeriod);
  }
  EXPECT_EQ(b.frames(tpdo).size(), 1u);  // nothing changed: event-driven, not on SYNC
  b.nmt(NmtCommand::kStop);
  b.nmt(NmtCommand::kStart);
  ASSERT_EQ(b.frames(tpdo).size(), 2u);  // again on entering Operational, the data unchanged
  // A 2-byte RPDO1 (controlword only, type 255): applied without a SYNC.
  CanFrame rpdo = cia402::make_rpdo1(kNode, {cia402::kCmdShutdown, 0});
  rpdo.dlc = 2;
  b.send(rpdo);
  b.advance(1e-3);
  EXPECT_EQ(b.d().state(), PowerState::kReadyToSwitchOn);
  t = b.frames(tpdo);
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(cia402::decode_statusword(cia402::load_le16(t[2].f.data.data())), PowerState::kReadyToSwitchOn);
  EXPECT_TRUE(b.emcys().empty());
}

// ---- SDO server -----------------------------------------------------------------------------

TEST(SimCia402Drive, SdoAbortCodes) {
  Bench b;
  std::uint32_t v = 0;
  EXPECT_EQ(b.write(0x2100, 0, 1, 1), cia402::kAbortNoObject);
  EXPECT_EQ(b.read(0x2100, 0, v), cia402::kAbortNoObject);
  EXPECT_EQ(b.read(0x1018, 7, v), cia402::kAbortNoSubindex);
  EXPECT_EQ(b.write(0x1018, 7, 1, 4), cia402::kAbortNoSubindex);
  EXPECT_EQ(b.write(0x1000, 0, 0x00020192, 4), cia402::kAbortReadOnly);
  EXPECT_EQ(b.write(0x1018, 0, 4, 1), cia402::kAbortReadOnly);  // const
  EXPECT_EQ(b.write(0x6041, 0, 0, 2), cia402::kAbortReadOnly);
  EXPECT_EQ(b.write(0x1008, 0, 0x41414141, 4), cia402::kAbortReadOnly);
  EXPECT_EQ(b.read(kObjSimEmitEmcy, 0, v), cia402::kAbortWriteOnly);
  EXPECT_EQ(b.write(0x1017, 0, 50, 4), cia402::kAbortLength);
  EXPECT_EQ(b.write(0x6060, 0, 8, 2), cia402::kAbortLength);
  EXPECT_EQ(b.write(0x6007, 0, 4, 2), cia402::kAbortValueRange);
  EXPECT_EQ(b.write(0x605A, 0, 3, 2), cia402::kAbortValueRange);
  EXPECT_EQ(b.write(0x605A, 0, 7, 2), cia402::kAbortValueRange);
  EXPECT_EQ(b.write(0x605C, 0, 2, 2), cia402::kAbortValueRange);
  EXPECT_EQ(b.write(0x6060, 0, 9, 1), cia402::kAbortValueRange);     // CSV: not in 0x6502
  EXPECT_EQ(b.write(0x6060, 0, 0xFF, 1), cia402::kAbortValueRange);  // -1: manufacturer mode
  EXPECT_EQ(b.write(0x60C2, 2, 1, 1), cia402::kAbortValueRange);
  EXPECT_EQ(b.write(0x1003, 0, 1, 1), cia402::kAbortValueRange);
  EXPECT_EQ(b.write(0x1400, 2, 250, 1), cia402::kAbortValueRange);
  EXPECT_EQ(b.write(0x1600, 0, 5, 1), cia402::kAbortValueRange);
  EXPECT_EQ(b.write(0x6091, 1, 0, 4), cia402::kAbortValueRange);
  EXPECT_EQ(b.write(0x1400, 1, 0x300, 4), cia402::kAbortValueRange);        // new id while valid
  EXPECT_EQ(b.write(0x1600, 1, 0x607A0020, 4), cia402::kAbortDeviceState);  // COB-ID valid
  // Nothing refused was stored.
  EXPECT_EQ(b.value(0x6007, 0), 1u);
  EXPECT_EQ(b.value(0x605A, 0), 2u);
  EXPECT_EQ(b.value(0x6060, 0), 0u);
  EXPECT_EQ(b.value(0x1400, 1), 0x205u);
  // Mapping checks at sub0 (COB-ID invalid, pre-operational).
  ASSERT_EQ(b.write(0x1800, 1, 0x80000185u, 4), 0u);  // 0x1800:1 invalid
  ASSERT_EQ(b.write(0x1A00, 0, 0, 1), 0u);
  ASSERT_EQ(b.write(0x1A00, 2, 0x60400010, 4), 0u);  // the controlword in a TPDO
  EXPECT_EQ(b.write(0x1A00, 0, 2, 1), cia402::kAbortNotMappable);
  ASSERT_EQ(b.write(0x1A00, 2, 0x60640010, 4), 0u);  // position actual with a wrong length
  EXPECT_EQ(b.write(0x1A00, 0, 2, 1), cia402::kAbortNotMappable);
  ASSERT_EQ(b.write(0x1A00, 2, 0x60640020, 4), 0u);
  ASSERT_EQ(b.write(0x1A00, 3, 0x60640020, 4), 0u);
  EXPECT_EQ(b.write(0x1A00, 0, 3, 1), cia402::kAbortPdoLength);  // 80 bits
  EXPECT_EQ(b.write(0x1A00, 0, 2, 1), 0u);
  EXPECT_EQ(b.write(0x1A00, 3, 0, 4), cia402::kAbortDeviceState);  // entries only with sub0 = 0
  // Protocol: segmented download, an unknown command, a segment without an upload.
  CanFrame seg = cia402::make_sdo_download(kNode, 0x1006, 0, 0, 4);
  seg.data[0] = 0x21;  // download initiate, segmented, size indicated
  auto r = b.sdo(seg);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->kind, cia402::SdoReplyKind::kAbort);
  EXPECT_EQ(r->abort_code, cia402::kAbortCommand);
  CanFrame block = cia402::make_sdo_upload_request(kNode, 0x1000, 0);
  block.data[0] = 0xA0;  // block upload
  r = b.sdo(block);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->abort_code, cia402::kAbortCommand);
  r = b.sdo(cia402::make_sdo_upload_segment_request(kNode, false));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->abort_code, cia402::kAbortCommand);
  // No SDO in Stopped.
  b.nmt(NmtCommand::kStop);
  EXPECT_EQ(b.read(0x1000, 0, v), kNoReply);
  EXPECT_EQ(b.write(0x6007, 0, 2, 2), kNoReply);
  b.nmt(NmtCommand::kEnterPreOperational);
  EXPECT_EQ(b.value(0x6007, 0), 1u);
}

TEST(SimCia402Drive, SegmentedUploadOfTheDeviceNameChecksTheToggle) {
  Bench b;
  auto r = b.sdo(cia402::make_sdo_upload_request(kNode, 0x1008, 0));
  ASSERT_TRUE(r);
  ASSERT_EQ(r->kind, cia402::SdoReplyKind::kUploadSegmented);
  EXPECT_EQ(r->size, std::string(kSimDriveName).size());
  std::string name;
  bool toggle = false;
  for (int k = 0; k < 10; ++k) {
    r = b.sdo(cia402::make_sdo_upload_segment_request(kNode, toggle));
    ASSERT_TRUE(r);
    ASSERT_EQ(r->kind, cia402::SdoReplyKind::kUploadSegment);
    EXPECT_EQ(r->toggle, toggle);
    name.append(reinterpret_cast<const char*>(r->data), r->n);
    if (r->last) break;
    toggle = !toggle;
  }
  EXPECT_EQ(name, kSimDriveName);
  // The same toggle twice: aborted, and the transfer is over.
  ASSERT_EQ(b.sdo(cia402::make_sdo_upload_request(kNode, 0x1008, 0))->kind,
            cia402::SdoReplyKind::kUploadSegmented);
  ASSERT_EQ(b.sdo(cia402::make_sdo_upload_segment_request(kNode, false))->kind,
            cia402::SdoReplyKind::kUploadSegment);
  r = b.sdo(cia402::make_sdo_upload_segment_request(kNode, false));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->kind, cia402::SdoReplyKind::kAbort);
  EXPECT_EQ(r->abort_code, cia402::kAbortToggle);
  EXPECT_EQ(r->index, 0x1008);
  r = b.sdo(cia402::make_sdo_upload_segment_request(kNode, true));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->abort_code, cia402::kAbortCommand);
}

// ---- PDO remapping ----------------------------------------------------------------------------

TEST(SimCia402Drive, RemappingIsRefusedWhileValidOrOperationalAndAcceptedInPreOperational) {
  Bench b;
  EXPECT_EQ(b.write(0x1A00, 0, 0, 1), cia402::kAbortDeviceState);  // COB-ID valid
  ASSERT_EQ(b.write(0x1800, 1, 0x80000185u, 4), 0u);
  b.nmt(NmtCommand::kStart);
  EXPECT_EQ(b.write(0x1A00, 0, 0, 1), cia402::kAbortDeviceState);  // operational
  b.nmt(NmtCommand::kEnterPreOperational);
  ASSERT_EQ(b.write(0x1A00, 0, 0, 1), 0u);
  ASSERT_EQ(b.write(0x1A00, 1, 0x60410010, 4), 0u);
  ASSERT_EQ(b.write(0x1A00, 2, 0x60640020, 4), 0u);
  ASSERT_EQ(b.write(0x1A00, 0, 2, 1), 0u);
  ASSERT_EQ(b.write(0x1800, 2, 2, 1), 0u);  // every 2nd SYNC
  ASSERT_EQ(b.write(0x1800, 1, 0x185, 4), 0u);
  b.nmt(NmtCommand::kStart);
  const std::size_t from = b.log.size();
  for (int k = 0; k < 6; ++k) b.advance(kPeriod);
  EXPECT_TRUE(b.frames(cia402::cob_tpdo1(kNode), from).empty());  // synchronous: nothing without SYNC
  for (int k = 0; k < 4; ++k) {
    b.send(cia402::make_sync());
    b.advance(kPeriod);
  }
  const std::vector<Rx> t = b.frames(cia402::cob_tpdo1(kNode), from);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_EQ(t[0].f.dlc, 6);
  const auto pdo = cia402::parse_tpdo1(t[0].f);
  ASSERT_TRUE(pdo);
  EXPECT_EQ(pdo->statusword, 0x0240);
  EXPECT_EQ(pdo->actual, kStart);
}

TEST(SimCia402Drive, RpdoOfTheWrongLengthIsReported) {
  Bench b;
  b.configure();
  b.nmt(NmtCommand::kStart);
  std::size_t from = b.log.size();
  CanFrame rpdo = cia402::make_rpdo1(kNode, {cia402::kCmdShutdown, kStart});
  rpdo.dlc = 4;
  b.send(cia402::make_sync());
  b.send(rpdo);
  b.send(cia402::make_sync());
  b.advance(kPeriod);
  EXPECT_EQ(b.d().state(), PowerState::kSwitchOnDisabled);  // ignored
  std::vector<cia402::Emcy> e = b.emcys(from);
  ASSERT_EQ(e.size(), 1u);
  EXPECT_EQ(e[0].code, kEmcyPdoLength);
  from = b.log.size();
  rpdo.dlc = 8;
  for (int k = 0; k < 2; ++k) {
    b.send(rpdo);
    b.send(cia402::make_sync());
    b.advance(kPeriod);
  }
  EXPECT_EQ(b.d().state(), PowerState::kReadyToSwitchOn);  // the mapped bytes were used
  e = b.emcys(from);
  ASSERT_EQ(e.size(), 1u);  // once
  EXPECT_EQ(e[0].code, kEmcyPdoLengthExceeded);
  EXPECT_EQ(b.value(0x1003, 0), 2u);
  EXPECT_EQ(b.value(0x1003, 1) & 0xFFFF, kEmcyPdoLengthExceeded);  // newest first
  EXPECT_EQ(b.value(0x1003, 2) & 0xFFFF, kEmcyPdoLength);
}

// ---- the master's setup list ------------------------------------------------------------------

TEST(SimCia402Drive, DefaultSetupListIsAcceptedAndReadsBack) {
  Bench b;
  cia402::DriveObjectList list;
  ASSERT_TRUE(cia402::default_drive_setup(setup_params(), list));
  b.configure();
  int checked = 0;
  for (std::size_t i = 0; i < list.count; ++i) {
    if (!list.is_final(i)) continue;
    const cia402::ObjWrite& w = list.items[i];
    EXPECT_EQ(b.value(w.index, w.sub), w.value) << std::hex << w.index << ":" << int(w.sub);
    ++checked;
  }
  EXPECT_GT(checked, 20);
  EXPECT_EQ(b.value(0x6061, 0), 8u);
  EXPECT_EQ(b.d().mode(), cia402::Mode::kCyclicSyncPosition);
}

TEST(SimCia402Drive, WeldsWithTheSetupListSyncFirstAndRpdoAppliedAtTheNextSync) {
  Bench b;
  b.configure();
  b.nmt(NmtCommand::kStart);
  b.enable();
  EXPECT_EQ(b.d().target_at_enable(), kStart);
  EXPECT_EQ(b.d().actual_at_enable(), kStart);
  const std::size_t from = b.log.size();
  std::int32_t sent_before = b.d().target();
  for (int k = 0; k < 500; ++k) {
    const auto x = static_cast<std::int32_t>(std::lround(kStart + 20000.0 * std::sin(2.0 * M_PI * k * kPeriod)));
    b.cycle(cia402::kCmdEnableOperation, x);
    ASSERT_EQ(b.d().target(), sent_before) << k;  // the RPDO1 of the cycle before
    ASSERT_EQ(b.d().actual(), b.d().target());
    ASSERT_TRUE(b.d().statusword() & cia402::kSwCspFollowsCommand);
    sent_before = x;
  }
  const std::vector<Rx> t = b.frames(cia402::cob_tpdo1(kNode), from);
  ASSERT_EQ(t.size(), 500u);  // one per SYNC (type 1)
  EXPECT_EQ(cia402::parse_tpdo1(t.back().f)->actual, b.d().actual());
  EXPECT_TRUE(b.emcys(from).empty());
  EXPECT_EQ(b.d().state(), PowerState::kOperationEnabled);
}

TEST(SimCia402Drive, SoftwareLimitsClampAndFollowingErrorWaitsForItsTimeout) {
  Bench b;
  cia402::DriveSetupParams p = setup_params();
  p.limit_min = kStart - 5000;
  p.limit_max = kStart + 5000;
  p.following_window = 1000;
  p.following_timeout_ms = 20;
  b.configure(p);
  b.nmt(NmtCommand::kStart);
  b.enable();
  b.cycle(cia402::kCmdEnableOperation, kStart + 8000);
  b.cycle(cia402::kCmdEnableOperation, kStart + 8000);
  EXPECT_EQ(b.d().target(), kStart + 5000);
  EXPECT_TRUE(b.d().statusword() & (1u << 11));
  b.cycle(cia402::kCmdEnableOperation, kStart);
  b.cycle(cia402::kCmdEnableOperation, kStart);
  EXPECT_FALSE(b.d().statusword() & (1u << 11));
  b.d().freeze(true);
  b.cycle(cia402::kCmdEnableOperation, kStart + 2000);
  int cycles = 0;
  for (; cycles < 20 && !(b.d().statusword() & cia402::kSwCspFollowingError); ++cycles)
    b.cycle(cia402::kCmdEnableOperation, kStart + 2000);
  // Exceeded from the first SYNC that applied it; 20 ms = 5 SYNCs later.
  EXPECT_EQ(cycles, 6);
}

// ---- heartbeats ---------------------------------------------------------------------------------

TEST(SimCia402Drive, HeartbeatProducerKeepsItsPeriod) {
  SimDriveConfig c = drive_config();
  c.heartbeat_period = 0.1;
  Bench b(c);
  EXPECT_EQ(b.value(0x1017, 0), 100u);
  ASSERT_EQ(b.write(0x1017, 0, 20, 2), 0u);
  const std::size_t from = b.log.size();
  for (int k = 0; k < 500; ++k) b.advance(1e-3);
  const std::vector<Rx> hb = b.frames(cia402::cob_heartbeat(kNode), from);
  ASSERT_GE(hb.size(), 24u);
  ASSERT_LE(hb.size(), 26u);
  for (std::size_t i = 1; i < hb.size(); ++i) {
    EXPECT_NEAR(hb[i].t - hb[i - 1].t, 0.020, 1e-6) << i;
    EXPECT_EQ(hb[i].f.data[0], 0x7F);  // pre-operational
  }
  b.nmt(NmtCommand::kStart);
  for (int k = 0; k < 30; ++k) b.advance(1e-3);
  EXPECT_EQ(b.frames(cia402::cob_heartbeat(kNode)).back().f.data[0], 0x05);
  b.d().stop_heartbeat(true);
  const std::size_t quiet = b.log.size();
  for (int k = 0; k < 100; ++k) b.advance(1e-3);
  EXPECT_TRUE(b.frames(cia402::cob_heartbeat(kNode), quiet).empty());
}

class ConsumerTimeout : public ::testing::TestWithParam<int> {};

TEST_P(ConsumerTimeout, TakesThe6007Reaction) {
  const int option = GetParam();
  Bench b;
  cia402::DriveSetupParams p = setup_params();
  p.abort_connection_option = static_cast<std::int16_t>(option);
  b.configure(p);
  b.nmt(NmtCommand::kStart);
  // No heartbeat from the master yet: not monitored.
  for (int k = 0; k < 100; ++k) b.cycle(cia402::kCmdSwitchOn, b.d().actual());
  EXPECT_FALSE(b.d().consumer_timed_out());
  b.enable(true);
  b.move(400, 50, true);              // 100000 counts/s
  const double last_heartbeat = b.t;  // the last one was handled in the step at b.t
  const std::size_t from = b.log.size();
  double detected = -1;
  for (int k = 0; k < 1000; ++k) {  // the master is gone: no SYNC, RPDO or heartbeat
    b.advance(1e-3);
    if (detected < 0 && b.d().consumer_timed_out()) detected = b.t;
  }
  ASSERT_GT(detected, 0);
  EXPECT_GT(detected - last_heartbeat, 0.15);
  EXPECT_LE(detected - last_heartbeat, 0.15 + 1.5e-3);
  const std::vector<cia402::Emcy> e = b.emcys(from);
  ASSERT_FALSE(e.empty());
  EXPECT_EQ(e[0].code, cia402::kEmcyHeartbeat);
  EXPECT_TRUE(e[0].error_register & 0x10);
  EXPECT_TRUE(b.value(0x1001, 0) & 0x10);
  switch (option) {
    case 1:
      EXPECT_EQ(b.d().state(), PowerState::kFault);
      EXPECT_EQ(b.value(0x603F, 0), cia402::kEmcyHeartbeat);
      break;
    case 2: EXPECT_EQ(b.d().state(), PowerState::kSwitchOnDisabled); break;
    case 3: {
      EXPECT_EQ(b.d().state(), PowerState::kQuickStopActive);  // 0x605A = 6: ramp, then hold
      EXPECT_FALSE(b.d().ramping());
      EXPECT_NEAR(b.d().last_ramp_velocity(), 100000.0, 1.0);
      const double bound = 1e10 / (2.0 * kQuickStopDecel);
      EXPECT_LE(b.d().last_ramp_distance(), bound + 400);
      EXPECT_GE(b.d().last_ramp_distance(), bound - 400);
      break;
    }
    default: FAIL();
  }
  // The master is back: the latch clears.
  b.send(cia402::make_heartbeat(kMasterNode, NmtState::kOperational));
  b.advance(1e-3);
  EXPECT_FALSE(b.d().consumer_timed_out());
}

INSTANTIATE_TEST_SUITE_P(SimCia402Drive, ConsumerTimeout, ::testing::Values(1, 2, 3));

// ---- ramps ------------------------------------------------------------------------------------

TEST(SimCia402Drive, QuickStopOption6RampsWithinItsStoppingDistanceAndHolds) {
  Bench b;
  b.configure();  // 0x605A = 6, 0x6085 = kQuickStopDecel
  b.nmt(NmtCommand::kStart);
  b.enable();
  std::int32_t x = b.move(400, 50);
  b.cycle(cia402::kCmdQuickStop, x += 400);  // applied at the next SYNC
  std::vector<std::int32_t> targets{b.d().target()};
  for (int k = 0; k < 400; ++k) {
    b.cycle(cia402::kCmdQuickStop, x += 400);  // targets offered meanwhile are ignored
    targets.push_back(b.d().target());
    EXPECT_EQ(b.d().state(), PowerState::kQuickStopActive) << k;
    if (!b.d().ramping() && k > 2) break;
  }
  ASSERT_FALSE(b.d().ramping());
  const double v = 100000.0;
  const double a = kQuickStopDecel;
  EXPECT_NEAR(b.d().last_ramp_velocity(), v, 1.0);
  EXPECT_LE(b.d().last_ramp_distance(), v * v / (2 * a) + v * kPeriod);
  EXPECT_GE(b.d().last_ramp_distance(), v * v / (2 * a) - v * kPeriod);
  // targets[1]: the SYNC that applied the quick stop (the ramp steps from there).
  for (std::size_t i = 3; i < targets.size(); ++i) {  // decelerating, never reversing
    EXPECT_GE(targets[i] - targets[i - 1], 0) << i;
    EXPECT_LE(targets[i] - targets[i - 1], targets[i - 1] - targets[i - 2] + 1) << i;
  }
  const std::int32_t held = b.d().target();
  for (int k = 0; k < 20; ++k) b.cycle(cia402::kCmdQuickStop, x += 400);
  EXPECT_EQ(b.d().state(), PowerState::kQuickStopActive);
  EXPECT_EQ(b.d().target(), held);
  EXPECT_EQ(b.d().actual(), held);
  EXPECT_TRUE(b.d().statusword() & cia402::kSwTargetReached);
  // Transition 16: enable operation again, at the held position.
  for (int k = 0; k < 3; ++k) b.cycle(cia402::kCmdEnableOperation, held);
  EXPECT_EQ(b.d().state(), PowerState::kOperationEnabled);
  EXPECT_EQ(b.d().target_at_enable(), held);
}

TEST(SimCia402Drive, QuickStopOptions0And2EndSwitchOnDisabled) {
  for (const int option : {0, 2}) {
    Bench b;
    cia402::DriveSetupParams p = setup_params();
    p.quick_stop_option = static_cast<std::int16_t>(option);
    b.configure(p);
    b.nmt(NmtCommand::kStart);
    b.enable();
    std::int32_t x = b.move(400, 20);
    int cycles = 0;
    for (; cycles < 300 && b.d().state() != PowerState::kSwitchOnDisabled; ++cycles)
      b.cycle(cia402::kCmdQuickStop, x += 400);
    EXPECT_EQ(b.d().state(), PowerState::kSwitchOnDisabled) << option;
    EXPECT_NEAR(b.d().last_ramp_velocity(), 100000.0, 1.0) << option;
    if (option == 0) {  // at the SYNC that applies the command: torque off where it stands
      EXPECT_EQ(cycles, 2);
      EXPECT_EQ(b.d().last_ramp_distance(), 0);
    } else {  // 125 ramp steps of 4 ms
      EXPECT_GT(cycles, 120);
      EXPECT_NEAR(b.d().last_ramp_distance(), 1e10 / (2.0 * kQuickStopDecel), 400.0);
    }
  }
}

TEST(SimCia402Drive, DisableOperationOption1RampsThenSwitchedOn) {
  Bench b;
  b.configure();  // 0x605C = 1, 0x6084 = kProfileDecel
  b.nmt(NmtCommand::kStart);
  b.enable();
  std::int32_t x = b.move(200, 50);  // 50000 counts/s
  b.cycle(cia402::kCmdDisableOperation, x += 200);
  b.cycle(cia402::kCmdDisableOperation, x += 200);
  EXPECT_EQ(b.d().state(), PowerState::kOperationEnabled);  // still on the ramp
  EXPECT_TRUE(b.d().ramping());
  EXPECT_FALSE(b.d().statusword() & cia402::kSwCspFollowsCommand);
  for (int k = 0; k < 400 && b.d().ramping(); ++k) b.cycle(cia402::kCmdDisableOperation, x += 200);
  EXPECT_EQ(b.d().state(), PowerState::kSwitchedOn);
  const double v = 50000.0;
  const double a = kProfileDecel;
  EXPECT_NEAR(b.d().last_ramp_velocity(), v, 1.0);
  EXPECT_LE(b.d().last_ramp_distance(), v * v / (2 * a) + v * kPeriod);
  EXPECT_GE(b.d().last_ramp_distance(), v * v / (2 * a) - v * kPeriod);
  // 0x605C = 0: Switched on at once.
  ASSERT_EQ(b.write(0x605C, 0, 0, 2), 0u);
  b.enable();
  x = b.move(200, 20);
  b.cycle(cia402::kCmdDisableOperation, x);
  b.cycle(cia402::kCmdDisableOperation, x);
  EXPECT_EQ(b.d().state(), PowerState::kSwitchedOn);
  EXPECT_EQ(b.d().last_ramp_distance(), 0);
}

// ---- CSP without an interpolation period ------------------------------------------------------

TEST(SimCia402Drive, CspEnableIsRefusedWhileTheInterpolationPeriodIsZero) {
  Bench b;
  ASSERT_EQ(b.write(0x6060, 0, 8, 1), 0u);
  b.nmt(NmtCommand::kStart);
  const std::size_t from = b.log.size();
  CanFrame rpdo = cia402::make_rpdo1(kNode, {0, 0});
  rpdo.dlc = 2;  // factory RPDO1: the controlword only, applied at once
  for (const std::uint16_t cw :
       {cia402::kCmdShutdown, cia402::kCmdSwitchOn, cia402::kCmdEnableOperation, cia402::kCmdEnableOperation}) {
    cia402::store_le16(rpdo.data.data(), cw);
    b.send(rpdo);
    b.advance(kPeriod);
  }
  EXPECT_EQ(b.d().state(), PowerState::kSwitchedOn);
  std::vector<cia402::Emcy> e = b.emcys(from);
  ASSERT_EQ(e.size(), 1u);  // once for the run of enable commands
  EXPECT_EQ(e[0].code, kEmcyParameterError);
  ASSERT_EQ(b.write(0x60C2, 1, 4, 1), 0u);
  ASSERT_EQ(b.write(0x60C2, 2, 0xFD, 1), 0u);  // 4 ms
  b.send(rpdo);
  b.advance(kPeriod);
  EXPECT_EQ(b.d().state(), PowerState::kOperationEnabled);
  EXPECT_EQ(b.d().enable_count(), 1);
}

// ---- faults, resets, power ----------------------------------------------------------------------

TEST(SimCia402Drive, FaultRecordsTheErrorAndFaultResetKeepsTheHistory) {
  Bench b;
  b.configure();
  b.nmt(NmtCommand::kStart);
  b.enable();
  const std::size_t from = b.log.size();
  b.d().inject_emcy(cia402::kEmcyOverCurrent, 0x03);
  b.cycle(cia402::kCmdEnableOperation, b.d().target());
  EXPECT_EQ(b.d().state(), PowerState::kFault);
  EXPECT_EQ(b.value(0x603F, 0), cia402::kEmcyOverCurrent);
  EXPECT_EQ(b.value(0x1001, 0), 0x03u);
  EXPECT_EQ(b.value(0x1003, 0), 1u);
  EXPECT_EQ(b.value(0x1003, 1), 0x00032310u);
  for (const std::uint16_t cw : {cia402::kCmdDisableVoltage, cia402::kCmdFaultReset, cia402::kCmdFaultReset})
    b.cycle(cw, b.d().target());
  EXPECT_EQ(b.d().state(), PowerState::kSwitchOnDisabled);
  EXPECT_EQ(b.value(0x603F, 0), 0u);
  EXPECT_EQ(b.value(0x1001, 0), 0u);
  EXPECT_EQ(b.value(0x1003, 0), 1u);  // the history stays
  const std::vector<cia402::Emcy> e = b.emcys(from);
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e[0].code, cia402::kEmcyOverCurrent);
  EXPECT_EQ(e[1].code, cia402::kEmcyNoError);  // error reset
  ASSERT_EQ(b.write(0x1003, 0, 0, 1), 0u);
  EXPECT_EQ(b.value(0x1003, 0), 0u);
  EXPECT_EQ(b.value(0x1003, 1), 0u);
}

TEST(SimCia402Drive, ResetCommunicationRestoresTheCommunicationProfileOnly) {
  Bench b;
  b.configure();
  b.nmt(NmtCommand::kStart);
  b.cycle(cia402::kCmdShutdown, kStart);
  b.cycle(cia402::kCmdShutdown, kStart);
  ASSERT_EQ(b.d().state(), PowerState::kReadyToSwitchOn);
  const std::size_t from = b.log.size();
  b.nmt(NmtCommand::kResetCommunication);
  const std::vector<Rx> hb = b.frames(cia402::cob_heartbeat(kNode), from);
  ASSERT_EQ(hb.size(), 1u);
  EXPECT_EQ(hb[0].f.data[0], 0x00);
  EXPECT_EQ(b.d().nmt(), NmtState::kPreOperational);
  EXPECT_EQ(b.d().state(), PowerState::kReadyToSwitchOn);  // the power state is the application's
  EXPECT_EQ(b.value(0x1017, 0), 0u);
  EXPECT_EQ(b.value(0x1016, 1), 0u);
  EXPECT_EQ(b.value(0x1006, 0), 0u);
  EXPECT_EQ(b.value(0x1400, 2), 255u);
  EXPECT_EQ(b.value(0x1600, 0), 1u);
  EXPECT_EQ(b.value(0x1A00, 1), 0x60410010u);
  EXPECT_EQ(b.value(0x6060, 0), 8u);
  EXPECT_EQ(b.value(0x605A, 0), 6u);
  EXPECT_EQ(b.value(0x6007, 0), 3u);
  EXPECT_EQ(b.value(0x60C2, 1), 4u);
  EXPECT_EQ(b.value(0x6065, 0), 20000u);
  EXPECT_EQ(b.value(0x6085, 0), kQuickStopDecel);
}

TEST(SimCia402Drive, ResetNodeAndPowerCycleRestoreTheFactoryState) {
  for (const bool power_cycle : {false, true}) {
    Bench b;
    b.configure();
    b.nmt(NmtCommand::kStart);
    b.enable();
    const std::int32_t at = b.move(100, 10);
    b.cycle(cia402::kCmdEnableOperation, at);
    const std::int32_t actual = b.d().actual();
    const std::size_t from = b.log.size();
    if (power_cycle) {
      b.d().power_cycle(b.t);
      EXPECT_EQ(b.d().state(), PowerState::kNotReadyToSwitchOn);  // torque dropped
      EXPECT_EQ(b.d().nmt(), NmtState::kBootUp);
      b.advance(1e-3);
    } else {
      b.nmt(NmtCommand::kResetNode);
    }
    const std::vector<Rx> hb = b.frames(cia402::cob_heartbeat(kNode), from);
    ASSERT_EQ(hb.size(), 1u) << power_cycle;
    EXPECT_EQ(hb[0].f.data[0], 0x00);
    EXPECT_EQ(b.d().state(), PowerState::kSwitchOnDisabled);
    EXPECT_EQ(b.d().nmt(), NmtState::kPreOperational);
    EXPECT_EQ(b.d().actual(), actual);  // absolute encoder: the position stays
    EXPECT_EQ(b.d().mode(), cia402::Mode::kNone);
    EXPECT_EQ(b.value(0x6064, 0), static_cast<std::uint32_t>(actual));
    EXPECT_EQ(b.value(0x1017, 0), 0u);
    EXPECT_EQ(b.value(0x1600, 0), 1u);
    EXPECT_EQ(b.value(0x1400, 2), 255u);
    EXPECT_EQ(b.value(0x6060, 0), 0u);
    EXPECT_EQ(b.value(0x6061, 0), 0u);
    EXPECT_EQ(b.value(0x605A, 0), 2u);
    EXPECT_EQ(b.value(0x6007, 0), 1u);
    EXPECT_EQ(b.value(0x60C2, 1), 0u);
    EXPECT_EQ(b.value(0x6065, 0), 5000u);
    EXPECT_EQ(b.value(0x607D, 2), 0u);
  }
}

// ---- misbehaving drives -------------------------------------------------------------------------

TEST(SimCia402Drive, FaultKindNamesRoundTrip) {
  for (const SimDriveFaultKind k :
       {SimDriveFaultKind::kNone, SimDriveFaultKind::kWrongIdentity, SimDriveFaultKind::kAbortWrites,
        SimDriveFaultKind::kNoBootup, SimDriveFaultKind::kNoCsp}) {
    SimDriveFaultKind parsed = SimDriveFaultKind::kNone;
    ASSERT_TRUE(parse_sim_drive_fault(to_string(k), parsed)) << to_string(k);
    EXPECT_EQ(parsed, k);
  }
  EXPECT_STREQ(to_string(SimDriveFaultKind::kNoCsp), "no-csp");
  EXPECT_STREQ(to_string(SimDriveFaultKind::kWrongIdentity), "wrong-identity");
  SimDriveFaultKind k = SimDriveFaultKind::kNoCsp;
  EXPECT_FALSE(parse_sim_drive_fault("no_csp", k));
  EXPECT_FALSE(parse_sim_drive_fault("", k));
  EXPECT_EQ(k, SimDriveFaultKind::kNoCsp);
}

TEST(SimCia402Drive, FaultKindWrongIdentity) {
  SimDriveConfig c = drive_config();
  c.fault = SimDriveFaultKind::kWrongIdentity;
  Bench b(c);
  EXPECT_EQ(b.value(0x1018, 2), kSimDriveProduct + 1);
  EXPECT_EQ(b.value(0x1018, 1), kSimDriveVendor);
}

TEST(SimCia402Drive, FaultKindAbortWrites) {
  SimDriveConfig c = drive_config();
  c.fault = SimDriveFaultKind::kAbortWrites;
  Bench b(c);
  EXPECT_EQ(b.write(0x6060, 0, 8, 1), kAbortCannotStore);
  EXPECT_EQ(b.write(0x1017, 0, 50, 2), kAbortCannotStore);
  EXPECT_EQ(b.write(0x2100, 0, 1, 1), kAbortCannotStore);
  EXPECT_EQ(b.value(0x6060, 0), 0u);  // reads still work
}

TEST(SimCia402Drive, FaultKindNoBootup) {
  SimDriveConfig c = drive_config();
  c.fault = SimDriveFaultKind::kNoBootup;
  Bench b(c);
  EXPECT_TRUE(b.frames(cia402::cob_heartbeat(kNode)).empty());
  EXPECT_EQ(b.d().nmt(), NmtState::kPreOperational);
  EXPECT_EQ(b.write(0x6060, 0, 8, 1), 0u);  // otherwise it works
  b.nmt(NmtCommand::kResetCommunication);
  EXPECT_TRUE(b.frames(cia402::cob_heartbeat(kNode)).empty());
}

TEST(SimCia402Drive, FaultKindNoCsp) {
  SimDriveConfig c = drive_config();
  c.fault = SimDriveFaultKind::kNoCsp;
  Bench b(c);
  EXPECT_EQ(b.value(0x6502, 0) & cia402::kSupportsCsp, 0u);
  EXPECT_EQ(b.write(0x6060, 0, 8, 1), cia402::kAbortValueRange);
  EXPECT_EQ(b.write(0x6060, 0, 1, 1), 0u);  // profile position is still there
  EXPECT_EQ(b.value(0x6061, 0), 1u);
}

// ---- real time ------------------------------------------------------------------------------------

TEST(SimCia402Drive, StepsAllocateNothing) {
  Bench b;
  b.configure();
  b.nmt(NmtCommand::kStart);
  b.log.reserve(100000);
  long allocations = 0;
  {
    test::AllocCounter counter;
    b.enable(true);
    b.move(300, 100, true);
    b.cycle(cia402::kCmdQuickStop, b.d().target(), true);
    for (int k = 0; k < 200; ++k) b.cycle(cia402::kCmdQuickStop, b.d().target(), true);
    b.d().inject_emcy(cia402::kEmcyTemperature, 0x09);
    for (int k = 0; k < 5; ++k) b.cycle(cia402::kCmdFaultReset, b.d().target(), true);
    b.d().power_cycle(b.t);
    b.advance(kPeriod);
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(b.d().state(), PowerState::kSwitchOnDisabled);
}

}  // namespace
}  // namespace coweld::sim
