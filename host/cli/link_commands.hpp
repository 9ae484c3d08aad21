#pragma once
// The link commands of `coweld`: key gen, upload, start / pause / resume / stop / reset /
// estop, status, monitor, log record, report, and the end-to-end demo.
#include <CLI/CLI.hpp>

namespace coweld::cli {
void add_link_commands(CLI::App& app);
}  // namespace coweld::cli
