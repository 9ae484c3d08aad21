#include "host/cli/busload_commands.hpp"

#include "common/fieldbus/can_bus_load.hpp"
#include "firmware/app/fw_config.hpp"
#include "host/cli/cli_util.hpp"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <stdexcept>

namespace coweld::cli {
namespace {

struct BusRow {
  std::string robot;
  CanBusLoadConfig bus;
  int frames_per_cycle = 0;        // SYNC + one RPDO and one TPDO per axis
  double heartbeat_frames = 0.0;   // per cycle, averaged
  CanBusLoad load;
  double shortest_period = 0.0;    // s; +inf when the heartbeats alone exceed the limit
  bool ok = false;
};

std::string pad(std::string s, std::size_t width) {
  if (s.size() < width) s.append(width - s.size(), ' ');
  return s;
}

std::string ms(double s) { return std::isfinite(s) ? fixed(1e3 * s, 3) + " ms" : "none"; }

}  // namespace

bool run_busload(const BusloadOptions& o, std::ostream& out) {
  if (o.period && !(*o.period > 0.0 && *o.period <= 0.1)) {
    throw UsageError("--period: expected a cycle time in (0, 0.1] s, got " + std::to_string(*o.period));
  }
  fw::FwConfig config;
  try {
    config = fw::read_fw_config_for_host(o.config);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(std::string("--config: ") + e.what());
  }
  const double period = o.period.value_or(config.period);
  const double limit = config.bus_load_limit;

  std::vector<BusRow> rows;
  bool all_ok = true;
  for (const auto& r : config.robots) {
    BusRow row;
    row.robot = r.name;
    row.bus = fw::bus_load_config(r);
    row.frames_per_cycle = 1 + 2 * row.bus.axes;
    row.heartbeat_frames = row.bus.heartbeat_period > 0 ? row.bus.axes * period / row.bus.heartbeat_period : 0.0;
    row.load = can_bus_load(row.bus, period);
    row.shortest_period = shortest_feasible_period(row.bus, limit);
    row.ok = row.load.load <= limit;
    all_ok = all_ok && row.ok;
    rows.push_back(row);
  }

  if (o.json) {
    nlohmann::json buses = nlohmann::json::array();
    for (const auto& b : rows) {
      buses.push_back({{"robot", b.robot},
                       {"bus", b.bus.bus},
                       {"bitrate", b.bus.bitrate},
                       {"axes", b.bus.axes},
                       {"frames_per_cycle", b.frames_per_cycle},
                       {"heartbeat_frames_per_cycle", b.heartbeat_frames},
                       {"bits_per_cycle", b.load.bits_per_cycle},
                       {"busy_per_cycle", b.load.busy_per_cycle},
                       {"load", b.load.load},
                       {"limit", limit},
                       {"ok", b.ok},
                       {"shortest_period", std::isfinite(b.shortest_period)
                                               ? nlohmann::json(b.shortest_period)
                                               : nlohmann::json(nullptr)}});
    }
    out << nlohmann::json{{"config", config.file.string()}, {"name", config.name}, {"period", period},
                          {"limit", limit}, {"ok", all_ok}, {"buses", buses}}
               .dump()
        << "\n";
    return all_ok;
  }

  out << "config " << config.file.string() << " (" << config.name << "), cycle " << ms(period)
      << (o.period ? " (--period)" : "") << ", bus load limit " << fixed(100.0 * limit, 1) << " %\n"
      << "worst case per cycle: SYNC + one RPDO and one TPDO per axis, heartbeats averaged\n";
  out << pad("robot", 10) << pad("bus", 18) << pad("bitrate", 14) << pad("frames/cycle", 18)
      << pad("busy/cycle", 12) << pad("load", 10) << pad("limit", 9) << pad("verdict", 9)
      << "shortest period\n";
  for (const auto& b : rows) {
    std::string frames = std::to_string(b.frames_per_cycle);
    if (b.heartbeat_frames > 0) frames += " + " + fixed(b.heartbeat_frames, 2) + " hb";
    out << pad(b.robot, 10) << pad(b.bus.bus, 18)
        << pad(fixed(b.bus.bitrate / 1e3, 0) + " kbit/s", 14) << pad(frames, 18)
        << pad(ms(b.load.busy_per_cycle), 12) << pad(fixed(100.0 * b.load.load, 2) + " %", 10)
        << pad(fixed(100.0 * limit, 1) + " %", 9) << pad(b.ok ? "OK" : "REFUSED", 9)
        << ms(b.shortest_period) << "\n";
  }
  return all_ok;
}

ControllerSummary read_controller_summary(const std::string& file) {
  const fw::FwConfig config = fw::read_fw_config_for_host(file);
  ControllerSummary s;
  s.file = config.file.string();
  s.name = config.name;
  s.cell_id = std::string(config.cell_id.name());
  s.period = config.period;
  for (const auto& r : config.robots) {
    s.robot_names.push_back(r.name);
    s.robot_models.push_back(r.model.name);
  }
  return s;
}

void add_busload_commands(CLI::App& app) {
  auto opts = std::make_shared<BusloadOptions>();
  auto period = std::make_shared<double>(0.0);
  CLI::App* cmd = app.add_subcommand(
      "busload", "Worst-case CAN bus load of each robot's bus in a controller configuration");
  cmd->add_option("--config", opts->config, "Controller configuration (format coweld-fw/1)")
      ->required();  // a missing file is the reader's error (exit 1), not CLI11's (2)
  CLI::Option* p = cmd->add_option("--period", *period, "Cycle time in s (default: the file's period)");
  cmd->add_flag("--json", opts->json, "Print one JSON object instead of the table");
  cmd->callback([opts, period, p] {
    if (p->count() > 0) opts->period = *period;
    if (!run_busload(*opts, std::cout)) {
      throw std::runtime_error("a CAN bus is over the load limit at this cycle time (see the table)");
    }
  });
}

}  // namespace coweld::cli
