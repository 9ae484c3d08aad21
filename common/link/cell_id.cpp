#include "common/link/cell_id.hpp"

namespace coweld::link {

const char* to_string(CellIdError e) noexcept {
  switch (e) {
    case CellIdError::kOk: return "ok";
    case CellIdError::kEmpty: return "is empty (1..32 characters of a-z, 0-9 and '-')";
    case CellIdError::kTooLong: return "is longer than 32 characters";
    case CellIdError::kBadChar: return "has a character outside a-z, 0-9 and '-'";
  }
  return "?";
}

CellIdError check_cell_id(std::string_view name) noexcept {
  if (name.empty()) return CellIdError::kEmpty;
  if (name.size() > kCellIdSize) return CellIdError::kTooLong;
  for (const char ch : name) {
    const bool ok = (ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '-';
    if (!ok) return CellIdError::kBadChar;
  }
  return CellIdError::kOk;
}

CellIdError CellId::parse(std::string_view name, CellId& out) noexcept {
  const CellIdError e = check_cell_id(name);
  if (e != CellIdError::kOk) return e;
  out.bytes_.fill(0);
  std::memcpy(out.bytes_.data(), name.data(), name.size());
  return CellIdError::kOk;
}

bool cell_of_message(std::span<const std::uint8_t> encoded, CellId& out) noexcept {
  if (encoded.size() < 8 + kCellIdSize) return false;
  std::uint8_t wire[kCellIdSize];
  std::memcpy(wire, encoded.data() + 8, kCellIdSize);
  out = CellId::from_wire(wire);
  return true;
}

std::string_view CellId::name() const noexcept {
  std::size_t n = 0;
  while (n < kCellIdSize && bytes_[n] != 0) ++n;
  return {reinterpret_cast<const char*>(bytes_.data()), n};
}

}  // namespace coweld::link
