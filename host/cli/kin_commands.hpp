#pragma once
// `coweld kin fk|ik`: forward and inverse kinematics of one robot model.
#include <CLI/CLI.hpp>

namespace coweld::cli {
void add_kin_commands(CLI::App& app);
}
