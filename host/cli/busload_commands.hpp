#pragma once
// `coweld busload --config FILE [--period S] [--json]`: the worst-case CAN load of every robot's
// bus in a controller configuration (firmware/fw_config.hpp, common/can_bus_load.hpp), the
// same check coweld-fw makes at start-up, printed instead of refused. Exit 1 when a bus is over
// the configured bus_load_limit, 2 for a bad file or argument.
#include <CLI/CLI.hpp>

#include <optional>
#include <ostream>
#include <string>

namespace coweld::cli {

struct BusloadOptions {
  std::string config;             // controller configuration file
  std::optional<double> period;   // s; the file's period when absent
  bool json = false;
};

/// Writes the report to `out`; true when every bus is within the limit. Throws UsageError for
/// a bad period or a configuration that does not read.
bool run_busload(const BusloadOptions& options, std::ostream& out);

void add_busload_commands(CLI::App& app);

}  // namespace coweld::cli
