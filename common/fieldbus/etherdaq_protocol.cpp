#include "common/fieldbus/etherdaq_protocol.hpp"

#include <cmath>
#include <limits>

namespace coweld::etherdaq {

const char* to_string(DecodeStatus s) noexcept {
  switch (s) {
    case DecodeStatus::kOk: return "ok";
    case DecodeStatus::kWrongSize: return "wrong size";
    case DecodeStatus::kBadHeader: return "bad header";
    case DecodeStatus::kUnknownCommand: return "unknown command";
  }
  return "?";
}

namespace {
bool known_command(std::uint16_t c) noexcept {
  switch (static_cast<Command>(c)) {
    case Command::kStop:
    case Command::kStartStreaming:
    case Command::kBias:
    case Command::kSetFilter:
    case Command::kSetSpeed: return true;
  }
  return false;
}
}  // namespace

void encode(const Request& r, std::span<std::uint8_t, kRequestSize> out) noexcept {
  store_be16(out.data(), kRequestHeader);
  store_be16(out.data() + 2, static_cast<std::uint16_t>(r.command));
  store_be32(out.data() + 4, r.data);
}

DecodeStatus decode(std::span<const std::uint8_t> bytes, Request& out) noexcept {
  if (bytes.size() != kRequestSize) return DecodeStatus::kWrongSize;
  if (load_be16(bytes.data()) != kRequestHeader) return DecodeStatus::kBadHeader;
  const std::uint16_t command = load_be16(bytes.data() + 2);
  if (!known_command(command)) return DecodeStatus::kUnknownCommand;
  out.command = static_cast<Command>(command);
  out.data = load_be32(bytes.data() + 4);
  return DecodeStatus::kOk;
}

Request stop_request() noexcept { return {Command::kStop, 0}; }
Request start_request(std::uint32_t samples) noexcept { return {Command::kStartStreaming, samples}; }
Request bias_request(bool on) noexcept { return {Command::kBias, on ? kBiasOn : kBiasOff}; }
Request filter_request(Filter f) noexcept {
  return {Command::kSetFilter, static_cast<std::uint32_t>(f)};
}
Request speed_request(double rate_hz) noexcept { return {Command::kSetSpeed, speed_data(rate_hz)}; }

std::uint32_t speed_data(double rate_hz) noexcept {
  if (!(rate_hz > 0.0)) return 0;
  const double ms = std::round(1000.0 / rate_hz);
  if (ms < 1.0) return 1;
  if (ms > 4294967295.0) return 0xFFFFFFFFu;
  return static_cast<std::uint32_t>(ms);
}

double rate_from_speed_data(std::uint32_t data) noexcept {
  return data == 0 ? 0.0 : 1000.0 / static_cast<double>(data);
}

void encode(const Record& r, std::span<std::uint8_t, kRecordSize> out) noexcept {
  store_be32(out.data(), r.hs_sequence);
  store_be32(out.data() + 4, r.ft_sequence);
  store_be32(out.data() + 8, r.status);
  for (std::size_t i = 0; i < 6; ++i) {
    // Two's complement bit pattern: int32 -> uint32 is well defined, the reverse is in C++20.
    store_be32(out.data() + 12 + 4 * i, static_cast<std::uint32_t>(r.counts[i]));
  }
}

DecodeStatus decode(std::span<const std::uint8_t> bytes, Record& out) noexcept {
  if (bytes.size() != kRecordSize) return DecodeStatus::kWrongSize;
  out.hs_sequence = load_be32(bytes.data());
  out.ft_sequence = load_be32(bytes.data() + 4);
  out.status = load_be32(bytes.data() + 8);
  for (std::size_t i = 0; i < 6; ++i) {
    out.counts[i] = static_cast<std::int32_t>(load_be32(bytes.data() + 12 + 4 * i));
  }
  return DecodeStatus::kOk;
}

Vec6 to_wrench(const std::array<std::int32_t, 6>& counts, double counts_per_force,
               double counts_per_torque) noexcept {
  Vec6 w;
  for (int i = 0; i < 3; ++i) {
    w[i] = static_cast<double>(counts[static_cast<std::size_t>(i)]) / counts_per_force;
    w[i + 3] = static_cast<double>(counts[static_cast<std::size_t>(i + 3)]) / counts_per_torque;
  }
  return w;
}

namespace {
std::int32_t saturate(double v) noexcept {
  constexpr double lo = static_cast<double>(std::numeric_limits<std::int32_t>::min());
  constexpr double hi = static_cast<double>(std::numeric_limits<std::int32_t>::max());
  if (std::isnan(v)) return 0;
  const double r = std::round(v);
  if (r <= lo) return std::numeric_limits<std::int32_t>::min();
  if (r >= hi) return std::numeric_limits<std::int32_t>::max();
  return static_cast<std::int32_t>(r);
}
}  // namespace

std::array<std::int32_t, 6> to_counts(const Vec6& wrench, double counts_per_force,
                                      double counts_per_torque) noexcept {
  std::array<std::int32_t, 6> c{};
  for (int i = 0; i < 3; ++i) {
    c[static_cast<std::size_t>(i)] = saturate(wrench[i] * counts_per_force);
    c[static_cast<std::size_t>(i + 3)] = saturate(wrench[i + 3] * counts_per_torque);
  }
  return c;
}

}  // namespace coweld::etherdaq
