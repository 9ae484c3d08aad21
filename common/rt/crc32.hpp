#pragma once
// CRC-32 (IEEE 802.3 / zlib / PNG: reflected polynomial 0xEDB88320, init and final xor
// 0xFFFFFFFF; check value CRC-32("123456789") = 0xCBF43926). Where zlib is there (every
// hosted build) zlib computes it; a target without zlib (the bare-metal build of the RT core)
// uses crc32_portable, a byte-wise table, which tests/common/test_crc32.cpp holds equal to
// zlib's. noexcept and allocation-free: the firmware checks job files with it.

#include <cstdint>
#include <span>

namespace coweld {

/// CRC-32 of `data`, continuing from `crc` (the CRC of the bytes before it; 0 to start), so
/// crc32(b, crc32(a)) == crc32(a followed by b).
std::uint32_t crc32(std::span<const std::uint8_t> data, std::uint32_t crc = 0) noexcept;

/// The same CRC without zlib (a byte-wise 256-entry table built at compile time; slower than
/// zlib's, which a host keeps).
std::uint32_t crc32_portable(std::span<const std::uint8_t> data, std::uint32_t crc = 0) noexcept;

}  // namespace coweld
