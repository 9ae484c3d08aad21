#pragma once
// Worst-case CAN bus load of a CANopen CSP configuration (CiA 402 drives, CiA 301 SYNC and PDOs).
//
// Frame time: a classic frame with an 11-bit id and n data bytes has 47 + 8n bits including
// the 3-bit intermission; of those, the 34 + 8n bits from SOF to the CRC end are stuffed, one
// stuff bit per 4 after the first in the worst case (alternating runs of 5), so
//     bits(n) = 47 + 8n + floor((34 + 8n - 1) / 4).
// n = 8: 47 + 64 + 24 = 135 bits = 0.135 ms at 1 Mbit/s; n = 0 (SYNC): 55 bits.
//
// Load of one bus per cycle: one SYNC, one RPDO and one TPDO per axis, plus (optional) the
// drives' heartbeats averaged over the cycle; load = busy time per cycle / period.
// Host-side check (throws); the pure figures are noexcept.

#include <span>
#include <string>

namespace coweld {

/// Worst-case bit count of a classic 11-bit-id data frame with `data_bytes` (0..8) bytes.
constexpr int can_frame_bits_worst(int data_bytes) noexcept {
  const int n = data_bytes < 0 ? 0 : (data_bytes > 8 ? 8 : data_bytes);
  return 47 + 8 * n + (34 + 8 * n - 1) / 4;
}
/// Worst-case time on the wire, s.
constexpr double can_frame_time_worst(int data_bytes, double bitrate) noexcept {
  return can_frame_bits_worst(data_bytes) / bitrate;
}

struct CanBusLoadConfig {
  std::string bus = "can0";        // for messages
  int axes = 6;
  double bitrate = 1e6;            // bit/s
  int sync_bytes = 0;              // SYNC without counter
  int rpdo_bytes = 6;              // controlword + target position
  int tpdo_bytes = 6;              // statusword + actual position
  double heartbeat_period = 0.0;   // s, of each drive; 0 = heartbeats not counted
};

struct CanBusLoad {
  int bits_per_cycle = 0;        // SYNC + PDOs, worst case
  double heartbeat_bits_per_s = 0;
  double busy_per_cycle = 0;     // s, incl. the heartbeat share
  double load = 0;               // busy_per_cycle / period (1 = 100 %)
};

CanBusLoad can_bus_load(const CanBusLoadConfig& config, double period) noexcept;

/// Shortest period whose load is at most `limit` (0 < limit <= 1); +infinity when the
/// heartbeats alone exceed the limit.
double shortest_feasible_period(const CanBusLoadConfig& config, double limit) noexcept;

/// Empty when the load is within the limit, else a message naming the bus, load and limit.
std::string can_bus_load_problem(const CanBusLoadConfig& config, double period, double limit);

/// Throws std::runtime_error with can_bus_load_problem's message for the first bus over the
/// limit (and for a non-positive period, limit or bitrate).
void check_can_bus_load(std::span<const CanBusLoadConfig> buses, double period, double limit);

}  // namespace coweld
