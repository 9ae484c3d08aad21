#pragma once
// CRC-32 (IEEE 802.3 / zlib / PNG: reflected polynomial 0xEDB88320, init and final xor
// 0xFFFFFFFF; check value CRC-32("123456789") = 0xCBF43926), computed by zlib.
// noexcept and allocation-free: the firmware checks job files with it.

#include <cstdint>
#include <span>

namespace coweld {

/// CRC-32 of `data`, continuing from `crc` (the CRC of the bytes before it; 0 to start), so
/// crc32(b, crc32(a)) == crc32(a followed by b).
std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t crc = 0) noexcept;

}  // namespace coweld
