// coweld-fw: the controller firmware program.
// Today it prints the state machine (--print-state-machine). The run phase (start-up on a
// board, the cyclic executive, comms) is not built yet and the program says so instead of
// pretending to run.
#include "firmware/state_machine.hpp"

#include <CLI/CLI.hpp>

#include <cstdio>
#include <string>
#include <vector>

int main(int argc, char** argv) {
  CLI::App app{"coweld-fw: cooperative welding cell controller"};
  app.set_version_flag("--version", "coweld-fw 0.1.0");
  bool print_sm = false;
  std::string board;
  std::string config;
  app.add_flag("--print-state-machine", print_sm, "Print every transition of the state machine, one per line");
  app.add_option("--board", board, "sim | linux")->check(CLI::IsMember({"sim", "linux"}));
  app.add_option("--config", config, "Controller configuration file");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  if (print_sm) {
    const std::size_t n = coweld::fw::print_state_machine(nullptr, 0);
    std::vector<char> buf(n + 1);
    coweld::fw::print_state_machine(buf.data(), buf.size());
    std::fputs(buf.data(), stdout);
    return 0;
  }
  std::fprintf(stderr, "coweld-fw: the run phase (--board %s --config ...) is not implemented yet; "
                       "use --print-state-machine, or coweld sim for a closed-loop run\n",
               board.empty() ? "?" : board.c_str());
  return 1;
}
