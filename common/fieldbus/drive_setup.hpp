#pragma once
// What the controller writes into a CiA 402 drive before it lets it move, as a list in the
// spirit of a concise DCF (CiA 306: index, sub-index, type, value), and what it expects to
// read from the drive (identity, supported modes, units). default_drive_setup() generates the
// list from what coweld needs:
//   - the process data it assumes (firmware/fieldbus/canopen_master.hpp): RPDO1 = controlword
//     0x6040 + target position 0x607A, TPDO1 = statusword 0x6041 + position actual 0x6064,
//     both synchronous (transmission type 1); remapped the CiA 301 way: COB-ID invalid (bit 31),
//     mapping count 0, entries, count, COB-ID valid;
//   - heartbeat producer 0x1017, the master as heartbeat consumer 0x1016:1, communication
//     cycle period 0x1006, interpolation period 0x60C2;
//   - the reactions: 0x6007 abort connection (quick stop on a lost master), 0x605A quick stop
//     (ramp 0x6085, then stay in Quick stop active: the axis holds under torque), 0x605C
//     disable operation (ramp 0x6084, then disable), following error window/timeout 0x6065/66,
//     software position limits 0x607D, mode of operation 0x6060 = 8 (CSP).
// A configuration may append objects of its own (vendor objects) and override values.
// Plain data, fixed capacity, noexcept: the list lives in the RT master.

#include <array>
#include <cstddef>
#include <cstdint>

namespace coweld::cia402 {

// ---- Objects (CiA 301 communication profile, CiA 402 drive profile) --------------------------
inline constexpr std::uint16_t kObjDeviceType = 0x1000;
inline constexpr std::uint16_t kObjErrorRegister = 0x1001;
inline constexpr std::uint16_t kObjErrorHistory = 0x1003;
inline constexpr std::uint16_t kObjCyclePeriod = 0x1006;  // us
inline constexpr std::uint16_t kObjDeviceName = 0x1008;   // VISIBLE_STRING (segmented upload)
inline constexpr std::uint16_t kObjConsumerHeartbeat = 0x1016;
inline constexpr std::uint16_t kObjProducerHeartbeat = 0x1017;  // ms
inline constexpr std::uint16_t kObjIdentity = 0x1018;           // 1 vendor, 2 product, 3 revision, 4 serial
inline constexpr std::uint16_t kObjRpdo1Comm = 0x1400;
inline constexpr std::uint16_t kObjRpdo1Map = 0x1600;
inline constexpr std::uint16_t kObjTpdo1Comm = 0x1800;
inline constexpr std::uint16_t kObjTpdo1Map = 0x1A00;
inline constexpr std::uint16_t kObjErrorCode = 0x603F;
inline constexpr std::uint16_t kObjAbortConnection = 0x6007;
inline constexpr std::uint16_t kObjQuickStopOption = 0x605A;
inline constexpr std::uint16_t kObjShutdownOption = 0x605B;
inline constexpr std::uint16_t kObjDisableOperationOption = 0x605C;
inline constexpr std::uint16_t kObjModesDisplay = 0x6061;
inline constexpr std::uint16_t kObjFollowingWindow = 0x6065;
inline constexpr std::uint16_t kObjFollowingTimeout = 0x6066;
inline constexpr std::uint16_t kObjSoftwareLimits = 0x607D;  // 1 min, 2 max
inline constexpr std::uint16_t kObjProfileDeceleration = 0x6084;
inline constexpr std::uint16_t kObjQuickStopDeceleration = 0x6085;
inline constexpr std::uint16_t kObjEncoderResolution = 0x608F;  // 1 increments, 2 motor revolutions
inline constexpr std::uint16_t kObjGearRatio = 0x6091;          // 1 motor revolutions, 2 shaft revolutions
inline constexpr std::uint16_t kObjFeedConstant = 0x6092;       // 1 feed, 2 shaft revolutions
inline constexpr std::uint16_t kObjInterpolationPeriod = 0x60C2;  // 1 value u8, 2 index i8 (10^index s)
inline constexpr std::uint16_t kObjSupportedModes = 0x6502;      // bit 7 = CSP

inline constexpr std::uint32_t kCobIdInvalid = 0x80000000u;  // PDO COB-ID bit 31
inline constexpr std::uint16_t kDeviceProfile402 = 0x0192;    // low 16 bits of 0x1000
inline constexpr std::uint32_t kSupportsCsp = 1u << 7;        // 0x6502
/// A PDO mapping entry: index << 16 | sub << 8 | bit length.
constexpr std::uint32_t pdo_map_entry(std::uint16_t index, std::uint8_t sub, std::uint8_t bits) noexcept {
  return static_cast<std::uint32_t>(index) << 16 | static_cast<std::uint32_t>(sub) << 8 | bits;
}

// ---- Values ----------------------------------------------------------------------------------
enum class ObjType : std::uint8_t { kU8, kI8, kU16, kI16, kU32, kI32 };
constexpr std::uint8_t size_of(ObjType t) noexcept {
  return t == ObjType::kU8 || t == ObjType::kI8 ? 1 : (t == ObjType::kU16 || t == ObjType::kI16 ? 2 : 4);
}
const char* to_string(ObjType t) noexcept;  // "u8", "i16", ...
/// The CiA 306 data type number (0x0002 INTEGER8 ... 0x0007 UNSIGNED32).
std::uint16_t cia306_type(ObjType t) noexcept;

/// One object to write. `value` holds the bits of the low size_of(type) bytes (a negative
/// INTEGER16 is stored as its two's complement in the low 16 bits).
struct ObjWrite {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  ObjType type = ObjType::kU32;
  std::uint32_t value = 0;
};
/// The raw bits of `v` for an object of type `t`.
constexpr std::uint32_t obj_bits(ObjType t, std::int64_t v) noexcept {
  const std::uint8_t n = size_of(t);
  const auto u = static_cast<std::uint64_t>(v);
  return static_cast<std::uint32_t>(n == 4 ? u & 0xFFFFFFFFu : u & ((1ull << (8 * n)) - 1));
}

inline constexpr std::size_t kMaxDriveObjects = 48;

struct DriveObjectList {
  std::array<ObjWrite, kMaxDriveObjects> items{};
  std::size_t count = 0;

  /// Append; false when full.
  bool add(std::uint16_t index, std::uint8_t sub, ObjType type, std::uint32_t value) noexcept;
  /// Replace the last write of (index, sub) or append; false when full.
  bool set(std::uint16_t index, std::uint8_t sub, ObjType type, std::uint32_t value) noexcept;
  /// Position of the last write of (index, sub), or -1.
  int find_last(std::uint16_t index, std::uint8_t sub) const noexcept;
  /// True when item i is the last write of its (index, sub): the value read back must equal it.
  bool is_final(std::size_t i) const noexcept;
};

/// What the drive must report before coweld configures it. 0 = not checked, except the
/// device profile (0x1000 low 16 bits = 402), which always is.
struct DriveIdentity {
  std::uint32_t device_type = 0;  // whole 0x1000 when non-zero
  std::uint32_t vendor = 0;       // 0x1018:1
  std::uint32_t product = 0;      // 0x1018:2
  std::uint32_t revision = 0;     // 0x1018:3
};

/// The numbers default_drive_setup() derives the list from.
struct DriveSetupParams {
  std::uint8_t node = 1;
  std::uint8_t master_node = 127;           // the master's heartbeat id
  double period = 0.004;                    // s: SYNC period = interpolation period
  double heartbeat_period = 0.05;           // s: drive heartbeat producer (0x1017); 0 = none
  double master_heartbeat_timeout = 0.15;   // s: drive's consumer time for the master (0x1016:1); 0 = none
  std::int16_t abort_connection_option = 3; // 0x6007: 3 = quick stop
  std::int16_t quick_stop_option = 6;       // 0x605A: 6 = quick stop ramp, stay in Quick stop active
  std::int16_t disable_operation_option = 1;// 0x605C: 1 = slow-down ramp, then disable
  std::uint32_t quick_stop_deceleration = 0;// 0x6085, position units / s^2 (counts); 0 = not written
  std::uint32_t profile_deceleration = 0;   // 0x6084, for 0x605C; 0 = not written
  std::uint32_t following_window = 0;       // 0x6065, counts; 0 = not written
  std::uint16_t following_timeout_ms = 0;   // 0x6066
  bool limits = false;                      // 0x607D written from min/max
  std::int32_t limit_min = 0;
  std::int32_t limit_max = 0;
};

/// The generated list (in the order it must be written). False when a value does not fit
/// (a period that is not a whole number of 0.1 ms, a heartbeat over 65.535 s).
bool default_drive_setup(const DriveSetupParams& p, DriveObjectList& out) noexcept;

/// 0x60C2 for a period: value * 10^index s with value <= 255; false when not exact to 1 us.
bool interpolation_period(double period, std::uint8_t& value, std::int8_t& index) noexcept;

}  // namespace coweld::cia402
