#include "common/fieldbus/cia402.hpp"

namespace coweld::cia402 {

CobId classify_cob(std::uint16_t id) noexcept {
  const auto node = static_cast<std::uint8_t>(id & 0x7F);
  switch (id & 0x780) {
    case 0x000: return id == kCobNmt ? CobId{CobKind::kNmt, 0} : CobId{};
    case 0x080: return node == 0 ? CobId{CobKind::kSync, 0} : CobId{CobKind::kEmcy, node};
    case kCobTpdo1Base: return node == 0 ? CobId{} : CobId{CobKind::kTpdo1, node};
    case kCobRpdo1Base: return node == 0 ? CobId{} : CobId{CobKind::kRpdo1, node};
    case kCobSdoTxBase: return node == 0 ? CobId{} : CobId{CobKind::kSdoTx, node};
    case kCobSdoRxBase: return node == 0 ? CobId{} : CobId{CobKind::kSdoRx, node};
    case kCobHeartbeatBase: return node == 0 ? CobId{} : CobId{CobKind::kHeartbeat, node};
    default: return CobId{};
  }
}

const char* to_string(NmtState s) noexcept {
  switch (s) {
    case NmtState::kBootUp: return "boot-up";
    case NmtState::kStopped: return "stopped";
    case NmtState::kOperational: return "operational";
    case NmtState::kPreOperational: return "pre-operational";
    case NmtState::kUnknown: return "unknown";
  }
  return "invalid";
}

Command decode_controlword(std::uint16_t cw) noexcept {
  // Order matters: the table's patterns overlap; fault reset and the "x"-heavy commands win.
  if (cw & kCwFaultReset) return Command::kFaultReset;
  if ((cw & 0x0002) == 0) return Command::kDisableVoltage;  // 0 x x 0 x
  if ((cw & 0x0006) == 0x0002) return Command::kQuickStop;  // 0 x 0 1 x
  if ((cw & 0x0007) == 0x0006) return Command::kShutdown;   // 0 x 1 1 0
  if ((cw & 0x000F) == 0x0007) return Command::kSwitchOn;   // 0 0 1 1 1
  return Command::kEnableOperation;                         // 0 1 1 1 1
}

const char* to_string(PowerState s) noexcept {
  switch (s) {
    case PowerState::kNotReadyToSwitchOn: return "Not ready to switch on";
    case PowerState::kSwitchOnDisabled: return "Switch on disabled";
    case PowerState::kReadyToSwitchOn: return "Ready to switch on";
    case PowerState::kSwitchedOn: return "Switched on";
    case PowerState::kOperationEnabled: return "Operation enabled";
    case PowerState::kQuickStopActive: return "Quick stop active";
    case PowerState::kFaultReactionActive: return "Fault reaction active";
    case PowerState::kFault: return "Fault";
    case PowerState::kUnknown: return "Unknown";
  }
  return "invalid";
}

PowerState decode_statusword(std::uint16_t sw) noexcept {
  // CiA 402 state table: bits 6 5 3 2 1 0 (mask 0x6F), bit 5 a don't-care in four states.
  switch (sw & 0x4F) {
    case 0x00: return PowerState::kNotReadyToSwitchOn;
    case 0x40: return PowerState::kSwitchOnDisabled;
    case 0x0F: return PowerState::kFaultReactionActive;
    case 0x08: return PowerState::kFault;
    default: break;
  }
  switch (sw & 0x6F) {
    case 0x21: return PowerState::kReadyToSwitchOn;
    case 0x23: return PowerState::kSwitchedOn;
    case 0x27: return PowerState::kOperationEnabled;
    case 0x07: return PowerState::kQuickStopActive;
    default: return PowerState::kUnknown;
  }
}

std::uint16_t statusword_bits(PowerState s) noexcept {
  switch (s) {
    case PowerState::kNotReadyToSwitchOn: return 0x0000;
    case PowerState::kSwitchOnDisabled: return 0x0040;
    case PowerState::kReadyToSwitchOn: return 0x0031;
    case PowerState::kSwitchedOn: return 0x0033;
    case PowerState::kOperationEnabled: return 0x0037;
    case PowerState::kQuickStopActive: return 0x0017;
    case PowerState::kFaultReactionActive: return 0x001F;
    case PowerState::kFault: return 0x0018;
    case PowerState::kUnknown: break;
  }
  return 0x004F;  // matches no state
}

namespace {
CanFrame frame(std::uint16_t id, std::uint8_t dlc) noexcept {
  CanFrame f;
  f.id = id;
  f.dlc = dlc;
  return f;
}
}  // namespace

CanFrame make_nmt(NmtCommand cmd, std::uint8_t node) noexcept {
  CanFrame f = frame(kCobNmt, 2);
  f.data[0] = static_cast<std::uint8_t>(cmd);
  f.data[1] = node;
  return f;
}

CanFrame make_sync() noexcept { return frame(kCobSync, 0); }

CanFrame make_rpdo1(std::uint8_t node, const Rpdo1& pdo) noexcept {
  CanFrame f = frame(cob_rpdo1(node), kPdo1Size);
  store_le16(&f.data[0], pdo.controlword);
  store_le32(&f.data[2], static_cast<std::uint32_t>(pdo.target));
  return f;
}

CanFrame make_tpdo1(std::uint8_t node, const Tpdo1& pdo) noexcept {
  CanFrame f = frame(cob_tpdo1(node), kPdo1Size);
  store_le16(&f.data[0], pdo.statusword);
  store_le32(&f.data[2], static_cast<std::uint32_t>(pdo.actual));
  return f;
}

CanFrame make_heartbeat(std::uint8_t node, NmtState state) noexcept {
  CanFrame f = frame(cob_heartbeat(node), 1);
  f.data[0] = static_cast<std::uint8_t>(state);
  return f;
}

CanFrame make_emcy(std::uint8_t node, const Emcy& emcy) noexcept {
  CanFrame f = frame(cob_emcy(node), 8);
  store_le16(&f.data[0], emcy.code);
  f.data[2] = emcy.error_register;
  return f;
}

std::optional<Rpdo1> parse_rpdo1(const CanFrame& f) noexcept {
  if (f.error || f.dlc < kPdo1Size) return std::nullopt;
  return Rpdo1{load_le16(&f.data[0]), static_cast<std::int32_t>(load_le32(&f.data[2]))};
}

std::optional<Tpdo1> parse_tpdo1(const CanFrame& f) noexcept {
  if (f.error || f.dlc < kPdo1Size) return std::nullopt;
  return Tpdo1{load_le16(&f.data[0]), static_cast<std::int32_t>(load_le32(&f.data[2]))};
}

std::optional<NmtState> parse_heartbeat(const CanFrame& f) noexcept {
  if (f.error || f.dlc != 1) return std::nullopt;
  const std::uint8_t s = f.data[0] & 0x7F;  // bit 7 is the node-guarding toggle
  switch (s) {
    case 0x00: return NmtState::kBootUp;
    case 0x04: return NmtState::kStopped;
    case 0x05: return NmtState::kOperational;
    case 0x7F: return NmtState::kPreOperational;
    default: return std::nullopt;
  }
}

std::optional<Emcy> parse_emcy(const CanFrame& f) noexcept {
  if (f.error || f.dlc != 8) return std::nullopt;
  return Emcy{load_le16(&f.data[0]), f.data[2]};
}

}  // namespace coweld::cia402
