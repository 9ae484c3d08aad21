#include "board/sim/sim_object_dictionary.hpp"

#include "common/fieldbus/canopen_sdo.hpp"

namespace coweld::sim {

using cia402::ObjType;

const char* to_string(ObjAccess a) noexcept {
  switch (a) {
    case ObjAccess::kRo: return "ro";
    case ObjAccess::kRw: return "rw";
    case ObjAccess::kWo: return "wo";
    case ObjAccess::kConst: return "const";
  }
  return "?";
}

std::int64_t od_number(ObjType t, std::uint32_t bits) noexcept {
  switch (t) {
    case ObjType::kI8: return static_cast<std::int8_t>(bits & 0xFF);
    case ObjType::kI16: return static_cast<std::int16_t>(bits & 0xFFFF);
    case ObjType::kI32: return static_cast<std::int32_t>(bits);
    case ObjType::kU8: return bits & 0xFF;
    case ObjType::kU16: return bits & 0xFFFF;
    case ObjType::kU32: return bits;
  }
  return bits;
}

bool SimObjectDictionary::add(std::uint16_t index, std::uint8_t sub, ObjType type, ObjAccess access,
                              std::uint32_t factory) noexcept {
  if (count_ == entries_.size() || find(index, sub) != nullptr || is_string(index, sub)) return false;
  const std::uint32_t bits = cia402::obj_bits(type, factory);
  entries_[count_++] = OdEntry{index, sub, type, access, false, bits, bits, 0, 0};
  return true;
}

bool SimObjectDictionary::add_ranged(std::uint16_t index, std::uint8_t sub, ObjType type, ObjAccess access,
                                     std::uint32_t factory, std::int64_t min, std::int64_t max) noexcept {
  if (!add(index, sub, type, access, factory)) return false;
  OdEntry& e = entries_[count_ - 1];
  e.ranged = true;
  e.min = cia402::obj_bits(type, min);
  e.max = cia402::obj_bits(type, max);
  return true;
}

bool SimObjectDictionary::add_string(std::uint16_t index, const char* text) noexcept {
  if (string_index_ != 0 || index == 0 || find(index, 0) != nullptr) return false;
  string_index_ = index;
  std::size_t n = 0;
  for (; text != nullptr && text[n] != '\0' && n < kMaxStringSize; ++n) string_[n] = text[n];
  string_[n] = '\0';
  string_size_ = n;
  return true;
}

OdEntry* SimObjectDictionary::find(std::uint16_t index, std::uint8_t sub) noexcept {
  for (std::size_t i = 0; i < count_; ++i)
    if (entries_[i].index == index && entries_[i].sub == sub) return &entries_[i];
  return nullptr;
}

const OdEntry* SimObjectDictionary::find(std::uint16_t index, std::uint8_t sub) const noexcept {
  for (std::size_t i = 0; i < count_; ++i)
    if (entries_[i].index == index && entries_[i].sub == sub) return &entries_[i];
  return nullptr;
}

bool SimObjectDictionary::has_index(std::uint16_t index) const noexcept {
  if (string_index_ != 0 && index == string_index_) return true;
  for (std::size_t i = 0; i < count_; ++i)
    if (entries_[i].index == index) return true;
  return false;
}

std::uint32_t SimObjectDictionary::get(std::uint16_t index, std::uint8_t sub) const noexcept {
  const OdEntry* e = find(index, sub);
  return e != nullptr ? e->value : 0;
}

std::int64_t SimObjectDictionary::number(std::uint16_t index, std::uint8_t sub) const noexcept {
  const OdEntry* e = find(index, sub);
  return e != nullptr ? od_number(e->type, e->value) : 0;
}

bool SimObjectDictionary::set(std::uint16_t index, std::uint8_t sub, std::uint32_t bits) noexcept {
  OdEntry* e = find(index, sub);
  if (e == nullptr) return false;
  e->value = cia402::obj_bits(e->type, bits);
  return true;
}

bool SimObjectDictionary::in_range(const OdEntry& e, std::uint32_t bits) const noexcept {
  if (!e.ranged) return true;
  const std::int64_t v = od_number(e.type, bits);
  return v >= od_number(e.type, e.min) && v <= od_number(e.type, e.max);
}

std::uint32_t SimObjectDictionary::check_read(std::uint16_t index, std::uint8_t sub) const noexcept {
  if (is_string(index, sub)) return 0;
  const OdEntry* e = find(index, sub);
  if (e == nullptr) return has_index(index) ? cia402::kAbortNoSubindex : cia402::kAbortNoObject;
  return e->access == ObjAccess::kWo ? cia402::kAbortWriteOnly : 0;
}

std::uint32_t SimObjectDictionary::check_write(std::uint16_t index, std::uint8_t sub, std::uint32_t bits,
                                               std::uint8_t size) const noexcept {
  if (is_string(index, sub)) return cia402::kAbortReadOnly;
  const OdEntry* e = find(index, sub);
  if (e == nullptr) return has_index(index) ? cia402::kAbortNoSubindex : cia402::kAbortNoObject;
  if (e->access == ObjAccess::kRo || e->access == ObjAccess::kConst) return cia402::kAbortReadOnly;
  if (size != 0 && size != cia402::size_of(e->type)) return cia402::kAbortLength;
  if (!in_range(*e, cia402::obj_bits(e->type, bits))) return cia402::kAbortValueRange;
  return 0;
}

void SimObjectDictionary::restore_factory(std::uint16_t first, std::uint16_t last) noexcept {
  for (std::size_t i = 0; i < count_; ++i)
    if (entries_[i].index >= first && entries_[i].index <= last) entries_[i].value = entries_[i].factory;
}

}  // namespace coweld::sim
