# coweld_firmware_core: the controller (executive, state machine, control pipeline, CANopen,
# F/T driver, comms). coweld-fw is its program; the host links the core to simulate in-process.
coweld_component(coweld_firmware_core firmware coweld_common)
if(EXISTS "${CMAKE_CURRENT_SOURCE_DIR}/main.cpp")
  add_executable(coweld-fw main.cpp)
  target_link_libraries(coweld-fw PRIVATE coweld_firmware_core coweld_board_sim coweld_board_linux CLI11::CLI11 coweld_warnings)
endif()
# The composition root (firmware/fw_runtime) picks a board: it links both ports.
target_link_libraries(coweld_firmware_core PUBLIC coweld_board_sim coweld_board_linux)
