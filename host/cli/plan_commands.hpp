#pragma once
// `coweld plan` and `coweld job info|dump`.
#include <CLI/CLI.hpp>

namespace coweld::cli {
void add_plan_commands(CLI::App& app);
}
