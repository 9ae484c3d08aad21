# coweld_host: planning, mapping, job compiler, link, reports. coweld is the CLI program.
# Maps and collision checks (host/map): OctoMap and FCL (built with OctoMap support) from the
# Debian packages' CMake config files (/usr/share/octomap, /usr/lib/x86_64-linux-gnu/cmake/fcl).
find_package(octomap REQUIRED)
find_package(fcl REQUIRED)
coweld_component(coweld_host host coweld_firmware_core coweld_board_sim coweld_common
  CLI11::CLI11 nlohmann_json::nlohmann_json PkgConfig::SODIUM_PC fcl octomap octomath)
add_executable(coweld main.cpp)
target_link_libraries(coweld PRIVATE coweld_host coweld_warnings)
