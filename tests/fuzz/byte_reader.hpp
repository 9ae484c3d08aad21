#pragma once
// The fuzz input read as a stream of bytes: past its end every read is 0, so a target's
// decisions never depend on reading out of bounds.
#include <cstddef>
#include <cstdint>

namespace coweld::fuzz {

struct ByteReader {
  const std::uint8_t* p;
  std::size_t n;
  bool empty() const { return n == 0; }
  std::uint8_t u8() {
    if (n == 0) return 0;
    --n;
    return *p++;
  }
  std::uint16_t u16() { return static_cast<std::uint16_t>(u8() | (u8() << 8)); }  // little-endian
  std::uint32_t u32() { return u8() | (u8() << 8) | (u8() << 16) | (static_cast<std::uint32_t>(u8()) << 24); }
};

}  // namespace coweld::fuzz
