#pragma once
// `coweld sim JOB`: the job closed-loop on the simulated cell.
#include <CLI/CLI.hpp>

namespace coweld::cli {
void add_sim_commands(CLI::App& app);
}
