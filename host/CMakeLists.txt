# coweld_host: planning, mapping, job compiler, link, reports. coweld is the CLI program.
coweld_component(coweld_host host coweld_firmware_core coweld_board_sim coweld_common
  CLI11::CLI11 nlohmann_json::nlohmann_json PkgConfig::SODIUM_PC)
add_executable(coweld main.cpp)
target_link_libraries(coweld PRIVATE coweld_host coweld_warnings)
