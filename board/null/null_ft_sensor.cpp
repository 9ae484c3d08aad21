#include "board/null/null_ft_sensor.hpp"

#include <cmath>

namespace coweld::board {

void NullFtSensor::step(double now) noexcept {
  std::array<std::uint8_t, 16> in{};
  for (;;) {
    std::size_t n = 0;
    const DatagramStatus st = link_.receive(in, n);
    if (st == DatagramStatus::kEmpty || st == DatagramStatus::kNotOpen) break;
    etherdaq::Request r;
    if (st != DatagramStatus::kOk || etherdaq::decode({in.data(), n}, r) != etherdaq::DecodeStatus::kOk) continue;
    if (r.command == etherdaq::Command::kSetSpeed && r.data > 0) period_ = static_cast<double>(r.data) * 1e-3;
    if (r.command == etherdaq::Command::kStartStreaming) {
      streaming_ = true;
      t0_ = now;
      k_ = 0;
      sequence_ = 0;
    }
    if (r.command == etherdaq::Command::kStop) streaming_ = false;
  }
  while (streaming_ && t0_ + static_cast<double>(k_) * period_ <= now + 1e-9) {
    etherdaq::Record rec;
    rec.hs_sequence = ++sequence_;
    rec.ft_sequence = sequence_;
    for (std::size_t i = 0; i < 6; ++i) {
      rec.counts[i] = static_cast<std::int32_t>(std::lround(wrench_[i] * (i < 3 ? counts_per_force_ : counts_per_torque_)));
    }
    // A live converter's least significant bit: Tz toggles by one count (1e-5 N m at the
    // default 1e5 counts per N m), so the controller's frozen-sensor check sees a sensor alive.
    rec.counts[5] += static_cast<std::int32_t>(sequence_ & 1u);
    std::array<std::uint8_t, etherdaq::kRecordSize> out{};
    etherdaq::encode(rec, out);
    if (link_.send(out) == DatagramStatus::kOk) ++sent_;
    ++k_;
  }
}

}  // namespace coweld::board
