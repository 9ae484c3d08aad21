#pragma once
// CANopen (CiA 301) predefined connection set and CiA 402 drive profile, shared by the
// firmware's master and the simulated drives so both read the same constants.
//
// Process data used here (fixed mapping, both directions 6 bytes, little-endian as CANopen):
//   RPDO1 (master -> drive, 0x200 + node): controlword u16, target position i32 (counts)
//   TPDO1 (drive -> master, 0x180 + node): statusword u16, position actual value i32 (counts)
// Both are synchronous: the drive applies RPDO1 and samples TPDO1 at each SYNC (0x080).
// SDO (both ends): common/fieldbus/canopen_sdo.hpp.

#include "common/fieldbus/can_frame.hpp"

#include <cstdint>
#include <optional>

namespace coweld::cia402 {

inline constexpr std::uint8_t kMinNode = 1;
inline constexpr std::uint8_t kMaxNode = 127;
constexpr bool valid_node(std::uint8_t node) noexcept { return node >= kMinNode && node <= kMaxNode; }

// ---- COB-IDs (CiA 301 predefined connection set) --------------------------------------------
inline constexpr std::uint16_t kCobNmt = 0x000;
inline constexpr std::uint16_t kCobSync = 0x080;
inline constexpr std::uint16_t kCobEmcyBase = 0x080;  // + node (1..127); 0x080 itself is SYNC
inline constexpr std::uint16_t kCobTpdo1Base = 0x180;
inline constexpr std::uint16_t kCobRpdo1Base = 0x200;
inline constexpr std::uint16_t kCobSdoTxBase = 0x580;  // server (drive) -> client (master)
inline constexpr std::uint16_t kCobSdoRxBase = 0x600;  // client (master) -> server (drive)
inline constexpr std::uint16_t kCobHeartbeatBase = 0x700;

constexpr std::uint16_t cob_emcy(std::uint8_t node) noexcept { return static_cast<std::uint16_t>(kCobEmcyBase + node); }
constexpr std::uint16_t cob_tpdo1(std::uint8_t node) noexcept { return static_cast<std::uint16_t>(kCobTpdo1Base + node); }
constexpr std::uint16_t cob_rpdo1(std::uint8_t node) noexcept { return static_cast<std::uint16_t>(kCobRpdo1Base + node); }
constexpr std::uint16_t cob_sdo_tx(std::uint8_t node) noexcept { return static_cast<std::uint16_t>(kCobSdoTxBase + node); }
constexpr std::uint16_t cob_sdo_rx(std::uint8_t node) noexcept { return static_cast<std::uint16_t>(kCobSdoRxBase + node); }
constexpr std::uint16_t cob_heartbeat(std::uint8_t node) noexcept { return static_cast<std::uint16_t>(kCobHeartbeatBase + node); }

enum class CobKind : std::uint8_t { kNmt, kSync, kEmcy, kTpdo1, kRpdo1, kSdoTx, kSdoRx, kHeartbeat, kOther };
struct CobId {
  CobKind kind = CobKind::kOther;
  std::uint8_t node = 0;  // 0 for NMT, SYNC and kOther
};
/// Split an 11-bit identifier into its function and node (CiA 301 function code = id >> 7).
CobId classify_cob(std::uint16_t id) noexcept;

// ---- NMT -------------------------------------------------------------------------------------
enum class NmtCommand : std::uint8_t {
  kStart = 0x01,
  kStop = 0x02,
  kEnterPreOperational = 0x80,
  kResetNode = 0x81,
  kResetCommunication = 0x82,
};
/// NMT state as a heartbeat reports it.
enum class NmtState : std::uint8_t {
  kBootUp = 0x00,
  kStopped = 0x04,
  kOperational = 0x05,
  kPreOperational = 0x7F,
  kUnknown = 0xFF,  // not a wire value: nothing heard yet
};
const char* to_string(NmtState s) noexcept;

// ---- Controlword (0x6040) --------------------------------------------------------------------
inline constexpr std::uint16_t kCwSwitchOn = 1u << 0;
inline constexpr std::uint16_t kCwEnableVoltage = 1u << 1;
inline constexpr std::uint16_t kCwQuickStop = 1u << 2;  // active low: 0 = quick stop
inline constexpr std::uint16_t kCwEnableOperation = 1u << 3;
inline constexpr std::uint16_t kCwFaultReset = 1u << 7;  // acts on the rising edge
inline constexpr std::uint16_t kCwHalt = 1u << 8;

// The commands' canonical words (CiA 402 device control table).
inline constexpr std::uint16_t kCmdShutdown = 0x0006;
inline constexpr std::uint16_t kCmdSwitchOn = 0x0007;
inline constexpr std::uint16_t kCmdDisableVoltage = 0x0000;
inline constexpr std::uint16_t kCmdQuickStop = 0x0002;
inline constexpr std::uint16_t kCmdDisableOperation = 0x0007;
inline constexpr std::uint16_t kCmdEnableOperation = 0x000F;
inline constexpr std::uint16_t kCmdFaultReset = 0x0080;

/// What a drive reads from a controlword (bit 7 is reported separately as an edge by the
/// drive; here it only wins over the others as in the standard's table).
enum class Command : std::uint8_t {
  kShutdown,
  kSwitchOn,          // also "disable operation" (same bits; meaning depends on the state)
  kEnableOperation,   // "switch on + enable operation"
  kDisableVoltage,
  kQuickStop,
  kFaultReset,        // bit 7 set
};
Command decode_controlword(std::uint16_t cw) noexcept;

// ---- Statusword (0x6041) ---------------------------------------------------------------------
inline constexpr std::uint16_t kSwReadyToSwitchOn = 1u << 0;
inline constexpr std::uint16_t kSwSwitchedOn = 1u << 1;
inline constexpr std::uint16_t kSwOperationEnabled = 1u << 2;
inline constexpr std::uint16_t kSwFault = 1u << 3;
inline constexpr std::uint16_t kSwVoltageEnabled = 1u << 4;
inline constexpr std::uint16_t kSwQuickStop = 1u << 5;  // active low: 0 = quick stop active
inline constexpr std::uint16_t kSwSwitchOnDisabled = 1u << 6;
inline constexpr std::uint16_t kSwWarning = 1u << 7;
inline constexpr std::uint16_t kSwRemote = 1u << 9;
inline constexpr std::uint16_t kSwTargetReached = 1u << 10;
inline constexpr std::uint16_t kSwCspFollowsCommand = 1u << 12;  // CSP: drive follows the target
inline constexpr std::uint16_t kSwCspFollowingError = 1u << 13;  // CSP: following error

enum class PowerState : std::uint8_t {
  kNotReadyToSwitchOn,
  kSwitchOnDisabled,
  kReadyToSwitchOn,
  kSwitchedOn,
  kOperationEnabled,
  kQuickStopActive,
  kFaultReactionActive,
  kFault,
  kUnknown,  // bit pattern matches no state (or nothing received yet)
};
const char* to_string(PowerState s) noexcept;

/// The power state a statusword reports (masks of the CiA 402 state table).
PowerState decode_statusword(std::uint16_t sw) noexcept;
/// The canonical state bits of `s` (bits 0-3, 5, 6, plus voltage enabled where the state has
/// it); the drive ORs in bits 7-15. decode_statusword(statusword_bits(s)) == s for every state.
std::uint16_t statusword_bits(PowerState s) noexcept;

// ---- Modes of operation (0x6060) -------------------------------------------------------------
enum class Mode : std::int8_t {
  kNone = 0,
  kProfilePosition = 1,
  kVelocity = 2,
  kProfileVelocity = 3,
  kProfileTorque = 4,
  kHoming = 6,
  kInterpolatedPosition = 7,
  kCyclicSyncPosition = 8,
  kCyclicSyncVelocity = 9,
  kCyclicSyncTorque = 10,
};

// ---- Object dictionary indices used here -----------------------------------------------------
inline constexpr std::uint16_t kObjControlword = 0x6040;
inline constexpr std::uint16_t kObjStatusword = 0x6041;
inline constexpr std::uint16_t kObjModesOfOperation = 0x6060;
inline constexpr std::uint16_t kObjPositionActual = 0x6064;
inline constexpr std::uint16_t kObjTargetPosition = 0x607A;

// ---- Emergency error codes (CiA 301 / 402 classes) -------------------------------------------
inline constexpr std::uint16_t kEmcyNoError = 0x0000;  // "error reset": a fault went away
inline constexpr std::uint16_t kEmcyGeneric = 0x1000;
inline constexpr std::uint16_t kEmcyOverCurrent = 0x2310;
inline constexpr std::uint16_t kEmcyOverVoltage = 0x3210;
inline constexpr std::uint16_t kEmcyTemperature = 0x4310;
inline constexpr std::uint16_t kEmcyHeartbeat = 0x8130;
inline constexpr std::uint16_t kEmcyFollowingError = 0x8611;

// ---- Little-endian payload helpers (CANopen byte order) --------------------------------------
constexpr std::uint16_t load_le16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
constexpr std::uint32_t load_le32(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
constexpr void store_le16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
constexpr void store_le32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}

// ---- Frames ----------------------------------------------------------------------------------
inline constexpr std::uint8_t kPdo1Size = 6;

struct Rpdo1 {
  std::uint16_t controlword = 0;
  std::int32_t target = 0;  // counts
};
struct Tpdo1 {
  std::uint16_t statusword = 0;
  std::int32_t actual = 0;  // counts
};
struct Emcy {
  std::uint16_t code = 0;
  std::uint8_t error_register = 0;  // 0x1001
};

CanFrame make_nmt(NmtCommand cmd, std::uint8_t node /* 0 = all */) noexcept;
CanFrame make_sync() noexcept;
CanFrame make_rpdo1(std::uint8_t node, const Rpdo1& pdo) noexcept;
CanFrame make_tpdo1(std::uint8_t node, const Tpdo1& pdo) noexcept;
CanFrame make_heartbeat(std::uint8_t node, NmtState state) noexcept;
CanFrame make_emcy(std::uint8_t node, const Emcy& emcy) noexcept;

// Parsers check the length only (the caller has classified the COB-ID).
std::optional<Rpdo1> parse_rpdo1(const CanFrame& f) noexcept;
std::optional<Tpdo1> parse_tpdo1(const CanFrame& f) noexcept;
std::optional<NmtState> parse_heartbeat(const CanFrame& f) noexcept;
std::optional<Emcy> parse_emcy(const CanFrame& f) noexcept;

}  // namespace coweld::cia402
