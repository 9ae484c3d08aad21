# One target per board port. sim: the simulated cell; linux: PREEMPT_RT hardware port.
coweld_component(coweld_board_sim board/sim coweld_common)
coweld_component(coweld_board_linux board/linux coweld_common)
