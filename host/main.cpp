// coweld: the host command-line tool. Each command group lives in host/cli/<group>_commands.cpp
// and registers itself here. Errors: a message on stderr; one rule for every command (README):
// exit 2 when the command line itself is wrong (an unknown, malformed, missing or contradicting
// option: UsageError), 1 when the work fails, including every input file that is missing or
// wrong (its message names file, line and key).
#include "host/cli/busload_commands.hpp"
#include "host/cli/calibrate_commands.hpp"
#include "host/cli/cli_util.hpp"
#include "host/cli/kin_commands.hpp"
#include "host/cli/link_commands.hpp"
#include "host/cli/map_commands.hpp"
#include "host/cli/plan_commands.hpp"
#include "host/cli/robot_commands.hpp"
#include "host/cli/sim_commands.hpp"
#include "host/cli/view_commands.hpp"

#include <CLI/CLI.hpp>

#include <iostream>

int main(int argc, char** argv) {
  CLI::App app{"coweld: plan, check, upload and monitor cooperative multi-robot welding jobs"};
  app.set_version_flag("--version", "coweld 0.1.0");
  app.require_subcommand(1);
  coweld::cli::add_busload_commands(app);
  coweld::cli::add_calibrate_commands(app);
  coweld::cli::add_kin_commands(app);
  coweld::cli::add_link_commands(app);
  coweld::cli::add_map_commands(app);
  coweld::cli::add_plan_commands(app);
  coweld::cli::add_robot_commands(app);
  coweld::cli::add_sim_commands(app);
  coweld::cli::add_view_commands(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;  // CLI11 parse errors are bad arguments
  } catch (const coweld::cli::UsageError& e) {
    std::cerr << "coweld: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "coweld: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
