#pragma once
// `coweld calibrate RUN.lcmlog --job JOB`: the base error of each transfer robot against the
// reference one, from a recorded closed-chain run (host/calib/base_calibration.hpp).
#include <CLI/CLI.hpp>

namespace coweld::cli {
void add_calibrate_commands(CLI::App& app);
}
