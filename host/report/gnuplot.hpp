#pragma once
// Runs a gnuplot script (Debian's gnuplot-nox renders the PNGs of the reports). Its messages
// go to `log`; throws std::runtime_error naming the log when gnuplot fails.
#include <filesystem>

namespace coweld::report {

void run_gnuplot(const std::filesystem::path& script, const std::filesystem::path& log);

}  // namespace coweld::report
