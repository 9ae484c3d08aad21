#pragma once
// `coweld busload --config FILE [--period S] [--json]`: the worst-case CAN load of every robot's
// bus in a controller configuration (firmware/app/fw_config.hpp, common/fieldbus/can_bus_load.hpp), the
// same check coweld-fw makes at start-up, printed instead of refused. Exit 1 when a bus is over
// the configured bus_load_limit, 2 for a bad file or argument.
#include <CLI/CLI.hpp>

#include <optional>
#include <ostream>
#include <string>
#include <vector>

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

/// A controller configuration as `coweld plan --controller FILE` (and the link commands'
/// --controller, for its cell id) use it, read by the
/// firmware's own reader (fw::read_fw_config_for_host: every check but the bus
/// load, which is the board's business, and without opening the key file the controller
/// holds). Here because host/ reaches firmware/ only through
/// this file and host/demo (tools/check-layers). Throws what the reader throws
/// (std::runtime_error "file:line:col: key: what").
struct ControllerSummary {
  std::string file;
  std::string name;
  std::string cell_id;                    // its cell on the link (cell_id, or the name)
  double period = 0.0;                    // s
  std::vector<std::string> robot_names;   // in the configuration's order
  std::vector<std::string> robot_models;  // the robot files' model names, same order
};
ControllerSummary read_controller_summary(const std::string& file);

}  // namespace coweld::cli
