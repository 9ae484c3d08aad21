// coweld: the host command-line tool. Each command group lives in host/cli/<group>.cpp.
#include <CLI/CLI.hpp>

#include <iostream>

int main(int argc, char** argv) {
  CLI::App app{"coweld: plan, check, upload and monitor cooperative multi-robot welding jobs"};
  app.set_version_flag("--version", "coweld 0.1.0");
  app.require_subcommand(1);
  CLI11_PARSE(app, argc, argv);
  return 0;
}
