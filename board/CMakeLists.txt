# board: the port the firmware runs on (board/*.hpp: clock, discrete I/O, CAN bus, datagrams;
# board/port.hpp says what a new port implements) and its implementations.
# coweld_board_port: the interfaces and their status names, under the RT rules.
coweld_library(coweld_board_port RT DIRS board DEPS coweld_common_rt)
# linux: the PREEMPT_RT hardware port (clock, SocketCAN, UDP sockets, RT set-up, probes).
coweld_library(coweld_board_linux DIRS board/linux DEPS coweld_board_port)
# sim: the simulated cell (plant, drives, I/O node, F/T sensors) and the in-process buses.
coweld_library(coweld_board_sim DIRS board/sim DEPS coweld_board_port coweld_common)
# null: a port with no OS at all (virtual time, in-memory I/O), for the RT core's tests and
# the bare-metal build.
coweld_library(coweld_board_null RT DIRS board/null DEPS coweld_board_port)
