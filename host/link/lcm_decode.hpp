#pragma once
// The host's one way to decode an LCM message. lcm-gen's decoders throw (std::length_error,
// std::bad_alloc) on a negative or huge array or string length in the bytes, and LCM calls
// the handlers from its C dispatch loop: an exception thrown there ends the program. Every
// handler therefore subscribes raw and decodes with decode_message, which never throws and
// takes a message only when it decodes exactly (its type's hash, every byte used).
//
// One length no catch can save: a string's int32 length of INT32_MIN. The generated decoder
// checks `length > remaining` (false for a negative one) and assigns `length - 1` bytes, which
// overflows int and wraps to INT32_MAX: std::string then copies 2 GiB from a message of a few
// hundred bytes (a crash, found by tests/fuzz/fuzz_host_answers). So the message types with
// strings (job_ack_t, status_t) have every string length checked against the bytes first, at
// the offsets of their LCM layout (tests/host/test_malformed_answers.cpp checks that these
// offsets find the strings the generated encoder writes).

#include <climits>
#include <cstddef>
#include <cstdint>

namespace coweld_lcm {
class job_ack_t;
class status_t;
}  // namespace coweld_lcm

namespace coweld::link {

namespace lcm_wire {

/// Big-endian reads at a cursor over the message, failing (not reading) past its end.
struct Cursor {
  const std::uint8_t* p;
  std::size_t size;
  std::size_t at = 0;

  bool skip(std::size_t n) noexcept {
    if (n > size - at) return false;
    at += n;
    return true;
  }
  bool i32(std::int32_t& v) noexcept {
    if (4 > size - at) return false;
    const std::uint32_t u = (std::uint32_t{p[at]} << 24) | (std::uint32_t{p[at + 1]} << 16) |
                            (std::uint32_t{p[at + 2]} << 8) | std::uint32_t{p[at + 3]};
    v = static_cast<std::int32_t>(u);
    at += 4;
    return true;
  }
  bool i16(std::int16_t& v) noexcept {
    if (2 > size - at) return false;
    v = static_cast<std::int16_t>((p[at] << 8) | p[at + 1]);
    at += 2;
    return true;
  }
  /// An LCM string: int32 length (its NUL included, so at least 1) and that many bytes.
  bool string() noexcept {
    std::int32_t n = 0;
    return i32(n) && n >= 1 && skip(static_cast<std::size_t>(n));
  }
};

/// Types without strings: nothing to check before the generated decoder.
template <class T>
bool strings_fit(const T*, const std::uint8_t*, std::size_t) noexcept {
  return true;
}

/// job_ack_t: fingerprint 8, cell_id 32, upload_id 8, state 1, received 4, count 4, sequence 8,
/// missing_total 4, missing_count 2, missing[missing_count] x 4, then reason.
inline bool strings_fit(const coweld_lcm::job_ack_t*, const std::uint8_t* p, std::size_t n) noexcept {
  Cursor c{p, n};
  std::int16_t missing = 0;
  return c.skip(8 + 32 + 8 + 1 + 4 + 4 + 8 + 4) && c.i16(missing) && missing >= 0 &&
         c.skip(4 * static_cast<std::size_t>(missing)) && c.string();
}

/// status_t: fingerprint 8, cell_id 32, cycle 8, t 8, state 1, state_name, fault_kind 1,
/// fault_robot, fault_axis, fault_sensor 2 each, fault_measured, fault_limit, fault_cycle 8
/// each, fault_text.
inline bool strings_fit(const coweld_lcm::status_t*, const std::uint8_t* p, std::size_t n) noexcept {
  Cursor c{p, n};
  return c.skip(8 + 32 + 8 + 8 + 1) && c.string() && c.skip(1 + 2 + 2 + 2 + 8 + 8 + 8) && c.string();
}

}  // namespace lcm_wire

/// True when `data` (size bytes) is one whole message of type T, decoded into `out`; false
/// for anything else (short, long, another type, a length the decoder refuses or throws on).
template <class T>
[[nodiscard]] bool decode_message(const void* data, std::size_t size, T& out) noexcept {
  if (data == nullptr || size > static_cast<std::size_t>(INT_MAX)) return false;
  if (!lcm_wire::strings_fit(&out, static_cast<const std::uint8_t*>(data), size)) return false;
  try {
    return out.decode(data, 0, static_cast<int>(size)) == static_cast<int>(size);
  } catch (...) {
    return false;
  }
}

}  // namespace coweld::link
