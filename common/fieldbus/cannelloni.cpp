#include "common/fieldbus/cannelloni.hpp"

namespace coweld::cannelloni {

namespace {
void store_be32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (24 - 8 * i));
}
std::uint32_t load_be32(const std::uint8_t* p) noexcept {
  return (static_cast<std::uint32_t>(p[0]) << 24) | (static_cast<std::uint32_t>(p[1]) << 16) |
         (static_cast<std::uint32_t>(p[2]) << 8) | static_cast<std::uint32_t>(p[3]);
}
}  // namespace

std::size_t encode(std::span<const CanFrame> frames, std::uint8_t seq_no,
                   std::span<std::uint8_t> out) noexcept {
  if (frames.size() > 0xFFFF || out.size() < kHeaderSize) return 0;
  std::size_t pos = kHeaderSize;
  for (const CanFrame& f : frames) {
    if (f.id > kCanMaxId || f.dlc > kCanMaxDlc) return 0;
    if (pos + kFrameBaseSize + f.dlc > out.size()) return 0;
    store_be32(&out[pos], f.id | (f.error ? kErrFlag : 0u));
    out[pos + 4] = f.dlc;
    pos += kFrameBaseSize;
    for (std::uint8_t i = 0; i < f.dlc; ++i) out[pos++] = f.data[i];
  }
  out[0] = kVersion;
  out[1] = kOpData;
  out[2] = seq_no;
  out[3] = static_cast<std::uint8_t>(frames.size() >> 8);
  out[4] = static_cast<std::uint8_t>(frames.size());
  return pos;
}

const char* to_string(DecodeStatus s) noexcept {
  switch (s) {
    case DecodeStatus::kOk: return "ok";
    case DecodeStatus::kTooShort: return "datagram shorter than the header";
    case DecodeStatus::kWrongVersion: return "not cannelloni version 2";
    case DecodeStatus::kWrongOpCode: return "not a DATA datagram";
    case DecodeStatus::kTruncated: return "frame extends past the datagram";
  }
  return "unknown";
}

DecodeResult decode(std::span<const std::uint8_t> d, std::span<CanFrame> out) noexcept {
  DecodeResult r;
  if (d.size() < kHeaderSize) return {DecodeStatus::kTooShort, 0, 0, 0};
  if (d[0] != kVersion) return {DecodeStatus::kWrongVersion, 0, 0, 0};
  if (d[1] != kOpData) return {DecodeStatus::kWrongOpCode, 0, 0, 0};
  r.seq_no = d[2];
  const std::size_t count = (static_cast<std::size_t>(d[3]) << 8) | d[4];
  std::size_t pos = kHeaderSize;
  for (std::size_t i = 0; i < count; ++i) {
    if (pos + kFrameBaseSize > d.size()) {
      r.status = DecodeStatus::kTruncated;
      return r;
    }
    const std::uint32_t can_id = load_be32(&d[pos]);
    const std::uint8_t len_byte = d[pos + 4];
    pos += kFrameBaseSize;
    const bool fd = (len_byte & kFdFlag) != 0;
    if (fd) ++pos;  // CAN FD flags byte
    const std::size_t len = len_byte & 0x7F;
    const bool rtr = (can_id & kRtrFlag) != 0;
    const std::size_t data_len = rtr ? 0 : len;
    if (pos + data_len > d.size()) {
      r.status = DecodeStatus::kTruncated;
      return r;
    }
    const bool classic = !fd && !rtr && (can_id & kEffFlag) == 0 && len <= kCanMaxDlc;
    if (!classic || r.frames == out.size()) {
      ++r.skipped;
    } else {
      CanFrame& f = out[r.frames++];
      f = CanFrame{};
      f.error = (can_id & kErrFlag) != 0;
      f.id = static_cast<std::uint16_t>(can_id & kCanMaxId);
      f.dlc = static_cast<std::uint8_t>(len);
      for (std::size_t k = 0; k < len; ++k) f.data[k] = d[pos + k];
    }
    pos += data_len;
  }
  return r;
}

}  // namespace coweld::cannelloni
