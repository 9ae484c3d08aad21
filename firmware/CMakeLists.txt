# firmware: the controller, by thread and phase.
#
# coweld_fw_rt, the real-time core, built under the RT rules (no exceptions, no RTTI) and
# linked to no board, no LCM, no YAML, no file system (tools/check-layers checks its
# includes): runtime (cyclic executive, cycle statistics, latency probe), safety (state
# machine, supervisor), fieldbus (CANopen master, CiA 401 I/O, F/T driver, UDP CAN bus),
# control (cell controller, path follower, job program and store).
coweld_library(coweld_fw_rt RT
  DIRS firmware/runtime firmware/safety firmware/fieldbus firmware/control
  DEPS coweld_board_port coweld_common_rt)
# coweld_fw_link: the comms thread and what it runs (LCM link server, job receiver, command
# verifier, message conversion). Start-up and non-RT: may allocate and throw.
coweld_library(coweld_fw_link DIRS firmware/link DEPS coweld_fw_rt coweld_common coweld_lcm_types)
# coweld_fw_app: the composition root (picks a board and wires it to the core), the
# controller configuration reader and preflight. Only this links the boards.
coweld_library(coweld_fw_app DIRS firmware/app
  DEPS coweld_fw_link coweld_board_sim coweld_board_linux coweld_common nlohmann_json::nlohmann_json PkgConfig::INIH_PC)
add_executable(coweld-fw app/main.cpp)
target_link_libraries(coweld-fw PRIVATE coweld_fw_app CLI11::CLI11 coweld_warnings)
