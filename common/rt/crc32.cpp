#include "common/rt/crc32.hpp"

#include <zlib.h>

namespace coweld {

std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t crc) noexcept {
  // zlib returns its initial value (0) for a null buffer, which would drop `crc`.
  if (data.empty()) return crc;
  // crc32_z takes a size_t length, so a large job needs no chunking.
  return static_cast<std::uint32_t>(::crc32_z(crc, data.data(), data.size()));
}

}  // namespace coweld
