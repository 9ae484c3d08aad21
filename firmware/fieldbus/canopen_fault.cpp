#include "firmware/fieldbus/canopen_fault.hpp"

#include "common/fieldbus/canopen_sdo.hpp"
#include "common/fieldbus/cia402.hpp"

#include <cstdarg>
#include <cstdio>

namespace coweld::fw {

const char* to_string(CanopenFaultKind k) noexcept {
  switch (k) {
    case CanopenFaultKind::kNone: return "none";
    case CanopenFaultKind::kHeartbeatTimeout: return "heartbeat timeout";
    case CanopenFaultKind::kPdoTimeout: return "TPDO timeout (lost frames)";
    case CanopenFaultKind::kEmergency: return "emergency message";
    case CanopenFaultKind::kFollowingError: return "following error";
    case CanopenFaultKind::kDriveFault: return "drive fault";
    case CanopenFaultKind::kUnexpectedBoot: return "unexpected boot-up (drive reset or power-cycled)";
    case CanopenFaultKind::kSdoAbort: return "SDO abort";
    case CanopenFaultKind::kSdoTimeout: return "SDO timeout";
    case CanopenFaultKind::kStartTimeout: return "start timeout (no TPDO1 after NMT start)";
    case CanopenFaultKind::kTransitionTimeout: return "power-state transition timeout";
    case CanopenFaultKind::kTargetStep: return "target step too large";
    case CanopenFaultKind::kBusOff: return "bus off";
    case CanopenFaultKind::kBusError: return "CAN send error";
    case CanopenFaultKind::kNoBootup: return "no boot-up message after reset communication";
    case CanopenFaultKind::kWrongIdentity: return "wrong identity";
    case CanopenFaultKind::kVerifyMismatch: return "configuration read back differs";
    case CanopenFaultKind::kNoCsp: return "cyclic synchronous position not supported";
    case CanopenFaultKind::kModeDisplay: return "mode of operation display is not CSP";
    case CanopenFaultKind::kUnits: return "position units differ from the configured scale";
    case CanopenFaultKind::kOutsideLimits: return "position at bring-up outside the joint limits";
    case CanopenFaultKind::kZeroNotCalibrated: return "zero not marked calibrated";
    case CanopenFaultKind::kFarFromParking: return "power-up position far from the parking pose";
  }
  return "unknown";
}

namespace {
constexpr std::uint64_t kDetailMark = 1ull << 48;  // tells a packed detail from a plain limit
}  // namespace

double pack_detail(const CanopenFault& f) noexcept {
  const std::uint64_t v = static_cast<std::uint64_t>(f.kind) | static_cast<std::uint64_t>(f.node) << 8 |
                          static_cast<std::uint64_t>(f.index) << 16 | static_cast<std::uint64_t>(f.sub) << 32 |
                          static_cast<std::uint64_t>(f.error_register) << 40 | kDetailMark;
  return static_cast<double>(v);  // < 2^49: exact
}

CanopenFault unpack_detail(double detail, double code) noexcept {
  CanopenFault f;
  if (!(detail >= 0) || detail >= 562949953421312.0) return f;  // 2^49
  const auto v = static_cast<std::uint64_t>(detail);
  if ((v & kDetailMark) == 0) return f;  // not a packed detail (e.g. a cycle count)
  f.kind = static_cast<CanopenFaultKind>(v & 0xFF);
  if (f.kind > CanopenFaultKind::kFarFromParking) f.kind = CanopenFaultKind::kNone;
  f.node = static_cast<std::uint8_t>(v >> 8);
  f.index = static_cast<std::uint16_t>(v >> 16);
  f.sub = static_cast<std::uint8_t>(v >> 32);
  f.error_register = static_cast<std::uint8_t>(v >> 40);
  f.code = code >= 0 && code <= 4294967295.0 ? static_cast<std::uint32_t>(code) : 0;
  return f;
}

const char* describe_emcy(std::uint16_t code) noexcept {
  if (code == 0x0000) return "error reset or no error";
  if (code == 0x8130) return "life guard or heartbeat error";
  if (code == 0x8110) return "CAN overrun (objects lost)";
  if (code == 0x8120) return "CAN in error passive mode";
  if (code == 0x8140) return "recovered from bus off";
  if (code == 0x8210) return "PDO not processed due to length error";
  if (code == 0x8220) return "PDO length exceeded";
  if (code == 0x8611) return "following error";
  if (code == 0x6320) return "parameter error";
  switch (code >> 12) {
    case 0x1: return "generic error";
    case 0x2: return "current";
    case 0x3: return "voltage";
    case 0x4: return "temperature";
    case 0x5: return "device hardware";
    case 0x6: return "device software";
    case 0x7: return "additional modules";
    case 0x8: return (code >> 8) == 0x86 ? "positioning controller" : (code >> 8) == 0x81 ? "communication"
                                                                                          : "monitoring";
    case 0x9: return "external error";
    case 0xF: return "additional functions";
    case 0xFF: return "device specific";
    default: return "unknown class";
  }
}

namespace {

struct Text {
  char* buf;
  std::size_t n;
  int used = 0;
};

__attribute__((format(printf, 2, 3))) void add(Text& t, const char* fmt, ...) noexcept {
  if (t.used < 0 || static_cast<std::size_t>(t.used) >= t.n) return;
  std::va_list ap;
  va_start(ap, fmt);
  const int w = std::vsnprintf(t.buf + t.used, t.n - static_cast<std::size_t>(t.used), fmt, ap);
  va_end(ap);
  if (w > 0) t.used += w;
}

}  // namespace

std::size_t format_canopen_fault(const CanopenFault& f, char* buf, std::size_t n) noexcept {
  if (n == 0) return 0;
  Text t{buf, n};
  buf[0] = '\0';
  if (f.node != 0) add(t, "node %u ", static_cast<unsigned>(f.node));
  if (f.index != 0) add(t, "object 0x%04X:%02X ", static_cast<unsigned>(f.index), static_cast<unsigned>(f.sub));
  if (t.used > 0 && static_cast<std::size_t>(t.used) < n) {
    buf[t.used - 1] = ':';
    add(t, " ");
  }
  add(t, "%s", to_string(f.kind));
  switch (f.kind) {
    case CanopenFaultKind::kEmergency:
      add(t, ": EMCY 0x%04X (%s), error register 0x%02X", static_cast<unsigned>(f.code),
          describe_emcy(static_cast<std::uint16_t>(f.code)), static_cast<unsigned>(f.error_register));
      break;
    case CanopenFaultKind::kDriveFault:
      if (f.code != 0)
        add(t, ": error code 0x%04X (%s)", static_cast<unsigned>(f.code), describe_emcy(static_cast<std::uint16_t>(f.code)));
      break;
    case CanopenFaultKind::kSdoAbort:
      add(t, ": abort code 0x%08X (%s)", static_cast<unsigned>(f.code), cia402::describe_sdo_abort(f.code));
      break;
    case CanopenFaultKind::kWrongIdentity:
    case CanopenFaultKind::kVerifyMismatch:
      add(t, ": read 0x%08X", static_cast<unsigned>(f.code));
      if (f.expected != 0 || f.kind == CanopenFaultKind::kVerifyMismatch)
        add(t, ", expected 0x%08X", static_cast<unsigned>(f.expected));
      break;
    case CanopenFaultKind::kNoCsp: add(t, ": supported modes 0x%08X (bit 7 clear)", static_cast<unsigned>(f.code)); break;
    case CanopenFaultKind::kModeDisplay: add(t, ": 0x6061 = %d", static_cast<int>(static_cast<std::int8_t>(f.code))); break;
    case CanopenFaultKind::kUnits:
      add(t, ": drive feed %u position units per revolution", static_cast<unsigned>(f.code));
      if (f.expected != 0) add(t, ", configured %u", static_cast<unsigned>(f.expected));
      break;
    case CanopenFaultKind::kOutsideLimits:
      add(t, ": %d counts", static_cast<int>(static_cast<std::int32_t>(f.code)));
      break;
    case CanopenFaultKind::kPdoTimeout: add(t, ": %u cycles", static_cast<unsigned>(f.code)); break;
    case CanopenFaultKind::kTransitionTimeout:
      add(t, ": stuck in %s", cia402::to_string(static_cast<cia402::PowerState>(f.code)));
      break;
    default: break;
  }
  return t.used < 0 ? 0 : static_cast<std::size_t>(t.used) < n ? static_cast<std::size_t>(t.used) : n - 1;
}

}  // namespace coweld::fw
