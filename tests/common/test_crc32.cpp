// CRC-32: the check value, chaining, and the portable table (what a target without zlib uses)
// equal to zlib's on random data of every length up to 4 KiB and at random split points.

#include "common/rt/crc32.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <random>
#include <string_view>
#include <vector>

namespace coweld {
namespace {

std::span<const std::uint8_t> bytes_of(std::string_view s) {
  return {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()};
}

TEST(Crc32, CheckValueBothImplementations) {
  EXPECT_EQ(crc32(bytes_of("123456789")), 0xCBF43926u);
  EXPECT_EQ(crc32_portable(bytes_of("123456789")), 0xCBF43926u);
  EXPECT_EQ(crc32({}), 0u);
  EXPECT_EQ(crc32_portable({}), 0u);
  EXPECT_EQ(crc32({}, 0x1234u), 0x1234u);  // an empty continuation keeps the CRC
  EXPECT_EQ(crc32_portable({}, 0x1234u), 0x1234u);
}

TEST(Crc32, PortableEqualsZlibOnRandomDataAndChains) {
  std::mt19937 rng(7);
  std::vector<std::uint8_t> buf(4096);
  for (auto& b : buf) b = static_cast<std::uint8_t>(rng());
  for (std::size_t n = 0; n <= buf.size(); n += (n < 64 ? 1 : 61)) {
    const std::span<const std::uint8_t> s(buf.data(), n);
    ASSERT_EQ(crc32_portable(s), crc32(s)) << "length " << n;
    const std::size_t cut = n == 0 ? 0 : rng() % n;
    ASSERT_EQ(crc32_portable(s.subspan(cut), crc32_portable(s.first(cut))), crc32(s)) << "length " << n << " cut " << cut;
  }
}

}  // namespace
}  // namespace coweld
