#pragma once
// The object dictionary of a simulated CANopen device (CiA 301 7.4): a fixed-capacity table of
// entries (index, sub-index, type, access, value, factory value, optional range) and at most
// one VISIBLE_STRING (read-only, sub-index 0, e.g. the device name 0x1008). The table knows
// the generic rules an SDO server checks before an object's own (CiA 301 abort codes):
//   read   no such index 0x06020000, no such sub-index 0x06090011, write-only 0x06010001
//   write  the same two, read-only or const 0x06010002, indicated size != the object's size
//          0x06070010, outside [min, max] 0x06090030
// What a write means (PDO mapping rules, modes, side effects) is the device's (sim_cia402_drive).
// Values are the bits of the low size_of(type) bytes, as on the wire; INTEGERs compare signed.
// Fixed capacity, noexcept, no allocation: the device is linked into a bare-metal image too.

#include "common/fieldbus/drive_setup.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

namespace coweld::sim {

enum class ObjAccess : std::uint8_t {
  kRo,  // read-only: the device changes it (statusword, position actual value)
  kRw,
  kWo,     // write-only: a read aborts
  kConst,  // read-only and never changes (sub-index 0 of a record)
};
const char* to_string(ObjAccess a) noexcept;

struct OdEntry {
  std::uint16_t index = 0;
  std::uint8_t sub = 0;
  cia402::ObjType type = cia402::ObjType::kU32;
  ObjAccess access = ObjAccess::kRw;
  bool ranged = false;        // min / max apply to SDO writes
  std::uint32_t value = 0;    // bits
  std::uint32_t factory = 0;  // bits: the value after a reset (no "store parameters" here)
  std::uint32_t min = 0;      // bits, compared as the type reads them
  std::uint32_t max = 0;
};

/// The number the bits of an object of type `t` stand for (sign-extended for INTEGERs).
std::int64_t od_number(cia402::ObjType t, std::uint32_t bits) noexcept;

class SimObjectDictionary {
 public:
  static constexpr std::size_t kMaxEntries = 80;
  static constexpr std::size_t kMaxStringSize = 32;

  // ---- start-up (the device fills its table once) ----
  /// False when full or (index, sub) is already present.
  bool add(std::uint16_t index, std::uint8_t sub, cia402::ObjType type, ObjAccess access,
           std::uint32_t factory) noexcept;
  /// With an SDO write range [min, max] (numbers of the type, e.g. -6 for an INTEGER8).
  bool add_ranged(std::uint16_t index, std::uint8_t sub, cia402::ObjType type, ObjAccess access,
                  std::uint32_t factory, std::int64_t min, std::int64_t max) noexcept;
  /// The one VISIBLE_STRING, read-only at (index, 0); truncated to kMaxStringSize bytes.
  bool add_string(std::uint16_t index, const char* text) noexcept;

  // ---- lookup ----
  OdEntry* find(std::uint16_t index, std::uint8_t sub) noexcept;
  const OdEntry* find(std::uint16_t index, std::uint8_t sub) const noexcept;
  /// Any entry (or the string) at this index.
  bool has_index(std::uint16_t index) const noexcept;
  bool is_string(std::uint16_t index, std::uint8_t sub) const noexcept {
    return string_index_ != 0 && index == string_index_ && sub == 0;
  }
  const char* string() const noexcept { return string_.data(); }
  std::size_t string_size() const noexcept { return string_size_; }

  /// The bits of (index, sub); 0 when absent.
  std::uint32_t get(std::uint16_t index, std::uint8_t sub) const noexcept;
  /// The number (sign-extended for INTEGERs); 0 when absent.
  std::int64_t number(std::uint16_t index, std::uint8_t sub) const noexcept;
  /// The device's own write: no access or range check, masked to the type. False when absent.
  bool set(std::uint16_t index, std::uint8_t sub, std::uint32_t bits) noexcept;

  // ---- the generic SDO checks: 0 = allowed, else the abort code ----
  std::uint32_t check_read(std::uint16_t index, std::uint8_t sub) const noexcept;
  /// `size` is the indicated size (1, 2, 4) or 0 when the client did not indicate one.
  std::uint32_t check_write(std::uint16_t index, std::uint8_t sub, std::uint32_t bits,
                            std::uint8_t size) const noexcept;
  bool in_range(const OdEntry& e, std::uint32_t bits) const noexcept;

  /// Every entry with first <= index <= last back to its factory value.
  void restore_factory(std::uint16_t first, std::uint16_t last) noexcept;

  std::size_t size() const noexcept { return count_; }
  const OdEntry& entry(std::size_t i) const noexcept { return entries_[i]; }

 private:
  std::array<OdEntry, kMaxEntries> entries_{};
  std::size_t count_ = 0;
  std::uint16_t string_index_ = 0;  // 0 = none
  std::array<char, kMaxStringSize + 1> string_{};
  std::size_t string_size_ = 0;
};

}  // namespace coweld::sim
