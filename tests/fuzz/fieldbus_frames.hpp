#pragma once
// CAN frames a fuzz input describes, for the targets that play a bus (fuzz_canopen_master,
// fuzz_cia401_io): a kind byte picks the COB-ID around a node (so that most frames reach the
// code that handles them rather than the "not for us" return), then DLC and data.

#include "common/fieldbus/can_frame.hpp"
#include "tests/fuzz/byte_reader.hpp"

#include <algorithm>
#include <cstdint>

namespace coweld::fuzz {

/// A frame "from" `node` (or any id): TPDO1..4, SDO reply, heartbeat / boot-up, EMCY, an
/// error report, or a raw 11-bit id; DLC 0..8; data from the input.
inline CanFrame read_frame(ByteReader& in, std::uint8_t node) {
  CanFrame f;
  const std::uint8_t kind = in.u8();
  static constexpr std::uint16_t kBases[] = {0x180, 0x280, 0x380, 0x480, 0x580, 0x700, 0x080, 0x200, 0x600, 0x000};
  switch (kind % 12) {
    case 10: f.id = static_cast<std::uint16_t>((in.u8() | (in.u8() << 8)) & 0x7FF); break;
    case 11:
      f.error = true;
      f.id = static_cast<std::uint16_t>(in.u8() | (in.u8() << 8));
      break;
    default: f.id = static_cast<std::uint16_t>(kBases[kind % 12 % 10] + (kind % 12 == 9 ? 0 : node)); break;
  }
  f.dlc = static_cast<std::uint8_t>(in.u8() % 9);
  for (std::uint8_t i = 0; i < f.dlc; ++i) f.data[i] = in.u8();
  return f;
}

}  // namespace coweld::fuzz
