#pragma once
// The smallest EtherDAQ sensor (common/fieldbus/etherdaq_protocol.hpp) behind a datagram
// endpoint, for boards without a simulated cell (board/null, the bare-metal image): it obeys
// SetSpeed, StartStreaming and StopStreaming, and streams one record per sample period with a
// constant load (counts = round(wrench * counts per unit)). No allocation, no exceptions, no
// OS: step(now) is called from the board's clock hook. board/sim/sim_ft_server is the full
// simulated sensor (sources, bias, faults) for hosted tests.

#include "board/datagram.hpp"
#include "common/fieldbus/etherdaq_protocol.hpp"

#include <array>
#include <cstdint>

namespace coweld::board {

class NullFtSensor {
 public:
  /// `link` is opened by the caller and outlives the sensor.
  explicit NullFtSensor(Datagram& link) noexcept : link_(link) {}

  /// Counts per N and per N m (the sensor's calibration).
  void set_scale(double counts_per_force, double counts_per_torque) noexcept {
    counts_per_force_ = counts_per_force;
    counts_per_torque_ = counts_per_torque;
  }
  /// The constant load [N, N m] the sensor reads (Tz with its last count toggling, as a live
  /// converter's does).
  void set_wrench(const std::array<double, 6>& w) noexcept { wrench_ = w; }
  /// Applies the pending requests, then sends the records due up to `now` [s].
  void step(double now) noexcept;
  bool streaming() const noexcept { return streaming_; }
  std::uint64_t sent() const noexcept { return sent_; }

 private:
  Datagram& link_;
  double counts_per_force_ = etherdaq::kDefaultCountsPerForce;
  double counts_per_torque_ = etherdaq::kDefaultCountsPerTorque;
  std::array<double, 6> wrench_{};
  bool streaming_ = false;
  double period_ = 1e-3;
  double t0_ = 0.0;
  std::uint64_t k_ = 0;
  std::uint32_t sequence_ = 0;
  std::uint64_t sent_ = 0;
};

}  // namespace coweld::board
