#pragma once
// `coweld view JOB`: the job in its cell as one self-contained HTML page (three.js inlined), and
// with --png stills of it taken by headless Chromium (host/view).
#include <CLI/CLI.hpp>

namespace coweld::cli {
void add_view_commands(CLI::App& app);
}
