#include "common/fieldbus/can_bus_load.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace coweld {

namespace {
double heartbeat_bits_per_s(const CanBusLoadConfig& c) noexcept {
  if (c.heartbeat_period <= 0) return 0.0;
  return c.axes * can_frame_bits_worst(1) / c.heartbeat_period;
}
int cycle_bits(const CanBusLoadConfig& c) noexcept {
  return can_frame_bits_worst(c.sync_bytes) +
         c.axes * (can_frame_bits_worst(c.rpdo_bytes) + can_frame_bits_worst(c.tpdo_bytes));
}
}  // namespace

CanBusLoad can_bus_load(const CanBusLoadConfig& config, double period) noexcept {
  CanBusLoad r;
  r.bits_per_cycle = cycle_bits(config);
  r.heartbeat_bits_per_s = heartbeat_bits_per_s(config);
  r.busy_per_cycle = (r.bits_per_cycle + r.heartbeat_bits_per_s * period) / config.bitrate;
  r.load = r.busy_per_cycle / period;
  return r;
}

double shortest_feasible_period(const CanBusLoadConfig& config, double limit) noexcept {
  // load(T) = B / (rate T) + H / rate <= limit  <=>  T >= B / (rate limit - H)
  const double margin = config.bitrate * limit - heartbeat_bits_per_s(config);
  if (margin <= 0) return std::numeric_limits<double>::infinity();
  return cycle_bits(config) / margin;
}

std::string can_bus_load_problem(const CanBusLoadConfig& config, double period, double limit) {
  char buf[320];
  if (!(period > 0) || !(limit > 0) || !(config.bitrate > 0) || config.axes < 0) {
    std::snprintf(buf, sizeof buf,
                  "CAN bus '%s': invalid load check (period %g s, limit %g, bitrate %g bit/s, %d axes)",
                  config.bus.c_str(), period, limit, config.bitrate, config.axes);
    return buf;
  }
  const CanBusLoad l = can_bus_load(config, period);
  if (l.load <= limit) return {};
  std::snprintf(buf, sizeof buf,
                "CAN bus '%s' load %.1f %% exceeds the limit %.1f %% (%d axes, cycle %.3f ms, "
                "%.0f kbit/s: %.3f ms busy per cycle worst case; shortest feasible cycle %.3f ms)",
                config.bus.c_str(), 100.0 * l.load, 100.0 * limit, config.axes, 1e3 * period,
                config.bitrate / 1e3, 1e3 * l.busy_per_cycle,
                1e3 * shortest_feasible_period(config, limit));
  return buf;
}

void check_can_bus_load(std::span<const CanBusLoadConfig> buses, double period, double limit) {
  for (const CanBusLoadConfig& b : buses) {
    const std::string problem = can_bus_load_problem(b, period, limit);
    if (!problem.empty()) throw std::runtime_error(problem);
  }
}

}  // namespace coweld
