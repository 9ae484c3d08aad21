#pragma once
// Search progress on stderr: a bar redrawn in place on a terminal, plain lines otherwise
// (logs, CI), one per tenth of the run.
#include "host/plan/genetic_search.hpp"

namespace coweld::cli {
plan::ProgressFn make_progress(const char* what);
}
