#include "common/rt/crc32.hpp"

#include <array>

#if !defined(COWELD_NO_ZLIB) && __has_include(<zlib.h>)
#include <zlib.h>
#define COWELD_CRC32_ZLIB 1
#else
#define COWELD_CRC32_ZLIB 0
#endif

namespace coweld {
namespace {

constexpr std::array<std::uint32_t, 256> make_table() noexcept {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) != 0 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}
constexpr std::array<std::uint32_t, 256> kTable = make_table();

}  // namespace

std::uint32_t crc32_portable(std::span<const std::uint8_t> data, std::uint32_t crc) noexcept {
  std::uint32_t c = crc ^ 0xFFFFFFFFu;
  for (const std::uint8_t b : data) c = kTable[(c ^ b) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t crc) noexcept {
#if COWELD_CRC32_ZLIB
  // zlib returns its initial value (0) for a null buffer, which would drop `crc`.
  if (data.empty()) return crc;
  // crc32_z takes a size_t length, so a large job needs no chunking.
  return static_cast<std::uint32_t>(::crc32_z(crc, data.data(), data.size()));
#else
  return crc32_portable(data, crc);
#endif
}

}  // namespace coweld
