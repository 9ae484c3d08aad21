#pragma once
// What went wrong on a CANopen bus, as the master latches it (plain data, RT-safe), and its
// text: "node 13 object 0x6060:00: SDO abort 0x06090030 (invalid value for parameter)".
// The cell's fault record (common/link/fault.hpp) carries it in two numbers: measured = code,
// limit = pack_detail(); format_canopen_detail() turns them back into that text.

#include <cstddef>
#include <cstdint>

namespace coweld::fw {

enum class CanopenFaultKind : std::uint8_t {
  kNone,
  kHeartbeatTimeout,   // node silent longer than its heartbeat timeout
  kPdoTimeout,         // TPDO1 missing more than max_missed_tpdo cycles in a row; code = cycles
  kEmergency,          // EMCY received: code = error code, error_register
  kFollowingError,     // statusword bit 13 in CSP; code = statusword
  kDriveFault,         // statusword reports Fault / Fault reaction active; code = 0x603F when read
  kUnexpectedBoot,     // boot-up message while the node was started (power-cycle or reset)
  kSdoAbort,           // the drive refused an SDO; object, code = abort code
  kSdoTimeout,         // an SDO request unanswered after every attempt; object
  kStartTimeout,       // no TPDO1 within start_timeout of NMT start
  kTransitionTimeout,  // power-state step not confirmed; code = PowerState reached
  kTargetStep,         // set_targets step too large; code = |step| in counts (saturated)
  kBusOff,             // the CAN controller went bus off
  kBusError,           // a frame could not be sent (an error other than a full queue)
  kNoBootup,           // no boot-up message within boot_timeout of reset communication
  kWrongIdentity,      // 0x1000 / 0x1018 differs from the configured; object, code = read, expected
  kVerifyMismatch,     // an object read back differs from what was written; object, code, expected
  kNoCsp,              // 0x6502 without cyclic synchronous position; code = 0x6502
  kModeDisplay,        // 0x6061 is not 8 after the mode write; code = 0x6061
  kUnits,              // 0x6092 feed constant per revolution differs from the configured scale
  kOutsideLimits,      // the position at bring-up lies outside the joint limits; code = counts
  kZeroNotCalibrated,  // enable refused: the axis's zero is not marked calibrated
  kFarFromParking,     // enable refused: the power-up position is far from the recorded parking pose
};
const char* to_string(CanopenFaultKind k) noexcept;

struct CanopenFault {
  CanopenFaultKind kind = CanopenFaultKind::kNone;
  std::uint8_t node = 0;  // 0 = the bus itself
  std::uint32_t code = 0;
  std::uint8_t error_register = 0;
  std::uint16_t index = 0;  // the object concerned, 0 = none
  std::uint8_t sub = 0;
  std::uint32_t expected = 0;
  double time = 0;  // s, begin_cycle time of detection
};

/// kind | node << 8 | index << 16 | sub << 32 | error register << 40 | 1 << 48 (the mark that
/// tells it from a plain number), exact in a double.
double pack_detail(const CanopenFault& f) noexcept;
/// The inverse for the fields it packs (expected is not in it); kind kNone for a number
/// pack_detail did not make.
CanopenFault unpack_detail(double detail, double code) noexcept;

/// "node 13 object 0x6060:00: SDO abort 0x06090030 (invalid value for parameter)"; EMCY codes
/// with their CiA 301/402 class ("EMCY 0x8611 (following error), error register 0x21 (generic,
/// manufacturer)"). Returns the length written (truncated to n - 1).
std::size_t format_canopen_fault(const CanopenFault& f, char* buf, std::size_t n) noexcept;

/// The class of an emergency error code ("current", "voltage", "temperature", "communication",
/// "following error", ...), from its high bits as CiA 301 table 21 and CiA 402 define them.
const char* describe_emcy(std::uint16_t code) noexcept;

}  // namespace coweld::fw
