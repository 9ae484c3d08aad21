#pragma once
// A cell's name on the link: several cells (each one controller) may share one LCM multicast
// group, and every message on every channel carries the cell it is for or from
// (common/lcm/*.lcm, the first field: `byte cell_id[32]`). A controller acts only on messages
// that carry its own cell id and counts the others (status_t.link_foreign_cell); the host takes
// only answers of the cell it asked. The id is inside what is signed both ways (the host's
// begin, commit and command messages in link_protocol.hpp; the controller's answers are
// signed over their whole LCM encoding), so a message re-labelled for another cell does not
// verify there.
//
// A valid id is a short name: 1..32 characters of [a-z0-9-] (a hostname-like label, so it
// reads the same in a log, a file name and a shell). On the wire it is 32 bytes, the name then
// zeros. All zeros ("no cell") appears on the wire only in a status_request_t, where it means
// "every controller on the group, answer".
//
// noexcept and allocation-free (the controller's comms thread compares it on every message).

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>

namespace coweld::link {

inline constexpr std::size_t kCellIdSize = 32;

enum class CellIdError : std::uint8_t {
  kOk,
  kEmpty,     // no characters
  kTooLong,   // more than kCellIdSize
  kBadChar,   // a character outside [a-z0-9-]
};
const char* to_string(CellIdError e) noexcept;

/// Why `name` is not a valid cell id (kOk when it is).
CellIdError check_cell_id(std::string_view name) noexcept;

class CellId {
 public:
  using Bytes = std::array<std::uint8_t, kCellIdSize>;

  /// "No cell" (all zeros): a status request to every controller.
  CellId() noexcept = default;

  /// `name` as a cell id, or kEmpty..kBadChar (then `out` is left alone).
  static CellIdError parse(std::string_view name, CellId& out) noexcept;

  /// The 32 bytes as they came on the wire (any content: compare, never trust).
  static CellId from_wire(const std::uint8_t (&wire)[kCellIdSize]) noexcept {
    CellId c;
    std::memcpy(c.bytes_.data(), wire, kCellIdSize);
    return c;
  }
  void to_wire(std::uint8_t (&wire)[kCellIdSize]) const noexcept {
    std::memcpy(wire, bytes_.data(), kCellIdSize);
  }

  [[nodiscard]] bool empty() const noexcept { return bytes_[0] == 0; }
  [[nodiscard]] const Bytes& bytes() const noexcept { return bytes_; }
  /// The name: the bytes up to the first zero (a wire id of garbage reads as its bytes).
  [[nodiscard]] std::string_view name() const noexcept;

  friend bool operator==(const CellId& a, const CellId& b) noexcept { return a.bytes_ == b.bytes_; }

 private:
  Bytes bytes_{};
};

/// The cell id of an encoded coweld message (any type of common/lcm: its first field, bytes
/// [8, 40) after the 8-byte LCM fingerprint), read without decoding or verifying it, so that a
/// host can tell another cell's answer (signed with another controller's key) from a forged
/// one. False when `encoded` is shorter than that.
bool cell_of_message(std::span<const std::uint8_t> encoded, CellId& out) noexcept;

}  // namespace coweld::link
