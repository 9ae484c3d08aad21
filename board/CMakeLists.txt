# board: the port the firmware runs on (board/*.hpp: clock, discrete I/O, CAN bus, datagrams;
# board/port.hpp says what a new port implements) and its implementations.
# coweld_board_port: the interfaces and their status names, under the RT rules.
coweld_library(coweld_board_port RT DIRS board DEPS coweld_common_rt)
# linux: the PREEMPT_RT hardware port (clock, SocketCAN, UDP sockets, RT set-up, probes).
coweld_library(coweld_board_linux DIRS board/linux DEPS coweld_board_port)
# sim, in two: the simulated devices and in-process buses, which need no OS and no cell file
# (CiA 402 drives, the CiA 401 node, CAN and datagram pipes, the virtual clock; the bare-metal
# image and the RT core's tests use them), and the simulated cell around them (plant, cell
# board, F/T sensors), which reads the cell's models.
set(coweld_sim_devices board/sim/inproc_can_bus.cpp board/sim/inproc_datagram.cpp
  board/sim/sim_cia402_drive.cpp board/sim/sim_object_dictionary.cpp board/sim/sim_cia401_node.cpp
  board/sim/virtual_clock.cpp)
coweld_library(coweld_board_sim_devices FILES ${coweld_sim_devices} DEPS coweld_board_port)
coweld_library(coweld_board_sim DIRS board/sim EXCLUDE ${coweld_sim_devices}
  DEPS coweld_board_sim_devices coweld_common)
# null: a port with no OS at all (virtual time, in-memory I/O), for the RT core's tests and
# the bare-metal build.
coweld_library(coweld_board_null RT DIRS board/null DEPS coweld_board_port)
