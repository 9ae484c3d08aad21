#include "host/report/gnuplot.hpp"

#include <cstdlib>
#include <stdexcept>
#include <string>

namespace coweld::report {

void run_gnuplot(const std::filesystem::path& script, const std::filesystem::path& log) {
  const std::string cmd = "gnuplot '" + script.string() + "' 2>'" + log.string() + "'";
  if (std::system(cmd.c_str()) != 0) {
    throw std::runtime_error("gnuplot failed (is gnuplot-nox installed? see " + log.string() + ")");
  }
}

}  // namespace coweld::report
