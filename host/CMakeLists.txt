# coweld_host: planning, mapping, job compiler, link, reports. coweld is the CLI program.
# Maps and collision checks (host/map): OctoMap and FCL (built with OctoMap support) from the
# Debian packages' CMake config files (/usr/share/octomap, /usr/lib/x86_64-linux-gnu/cmake/fcl).
# The firmware's app library is linked for `coweld demo` (the controller in-process) and
# `coweld busload` (the controller configuration); nothing else in host/ includes firmware/.
find_package(octomap REQUIRED)
find_package(fcl REQUIRED)
coweld_library(coweld_host
  DIRS host host/calib host/cli host/demo host/job host/link host/map host/plan host/report host/sim
  DEPS coweld_fw_app coweld_board_sim coweld_common
    CLI11::CLI11 nlohmann_json::nlohmann_json PkgConfig::SODIUM_PC fcl octomap octomath)
add_executable(coweld main.cpp)
target_link_libraries(coweld PRIVATE coweld_host coweld_warnings)
