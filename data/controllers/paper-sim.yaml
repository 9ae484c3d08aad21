# The simulated controller board for the paper cell (data/cells/paper.yaml): what
# `coweld-fw --board sim --config paper-sim.yaml` reads at start-up. Every key is documented in
# firmware/app/fw_config.hpp. Units SI.
#
# The simulated board builds the cell named under sim: its plant, its calibration errors and its
# disturbance; the robots below must be that cell's robots, same names and models, same order.
format: coweld-fw/1
name: paper-sim
period: 0.005                 # s: 200 Hz, the paper's control rate
overrun_limit: 3              # overruns in a row -> E-stop
lcm_url: memq://              # in-process LCM: host and controller in one program
# No host key here: add host_public_key (64 hex chars) or host_public_key_file to accept the
# jobs a particular host signs (common/link/signing.hpp); without one no signed job verifies.
# No controller key either: give controller_secret_key_file (or coweld-fw --controller-secret-key
# FILE) for the key the controller signs its answers with; coweld-fw refuses to run without one.
job_capacity_mb: 32           # each of the two job buffers (active and staging)
telemetry_decimation: 10      # 20 Hz telemetry
rt: {priority: 80, cpu: -1, lock_memory: false}   # a simulation need not pin or lock
bus_load_limit: 0.8
# Following window (rad, against the target each measurement answers): 0.005 at standstill
# (about 5 mm at the TCP of a 1 m arm) growing to 0.02 at a joint's speed limit; the simulated
# servos (50 Hz) use about a quarter of it (tests/integration/test_fw_controller_paths.cpp).
safety: {speed_factor: 1.0, following_window: 0.005, following_window_at_speed: 0.02,
         position_margin: 0.0, ft_timeout_cycles: 3, drive_timeout_cycles: 3}

# Encoders: 20-bit single-turn on the joint side, 2^20 / (2 pi) counts per rad (the simulated
# drives' resolution). Node ids 1..6 on each robot's own simulated bus.
robots:
  - name: robot1              # transfer robot, holds pipe a
    model: er16-1600
    can: {kind: inproc, bitrate: 1000000}
    nodes: [1, 2, 3, 4, 5, 6]
    counts_per_rad: [166886.05360752725, 166886.05360752725, 166886.05360752725,
                     166886.05360752725, 166886.05360752725, 166886.05360752725]
    zero_counts: [0, 0, 0, 0, 0, 0]
    heartbeat_timeout: 0.2
    drives:
      identity: {vendor: 0x000C0E1D, product: 0x00000402}   # the simulated servo (board/sim/sim_cia402_drive.hpp)
    # port 0: the simulated sensor; counts per N and per N m not given: the EtherDAQ sample
    # code's defaults, 10000 and 100000 (common/fieldbus/etherdaq_protocol.hpp), which the
    # simulated sensor then streams in.
    ft: {address: 127.0.0.1, port: 0, rate: 1000}
  - name: robot2              # transfer robot, holds pipe b
    model: er16-1600
    can: {kind: inproc, bitrate: 1000000}
    nodes: [1, 2, 3, 4, 5, 6]
    counts_per_rad: [166886.05360752725, 166886.05360752725, 166886.05360752725,
                     166886.05360752725, 166886.05360752725, 166886.05360752725]
    zero_counts: [0, 0, 0, 0, 0, 0]
    heartbeat_timeout: 0.2
    drives:
      identity: {vendor: 0x000C0E1D, product: 0x00000402}   # the simulated servo (board/sim/sim_cia402_drive.hpp)
    ft: {address: 127.0.0.1, port: 0, rate: 1000}
  - name: robot3              # welding robot (torch): no F/T sensor
    model: ier8-720
    can: {kind: inproc, bitrate: 1000000}
    nodes: [1, 2, 3, 4, 5, 6]
    counts_per_rad: [166886.05360752725, 166886.05360752725, 166886.05360752725,
                     166886.05360752725, 166886.05360752725, 166886.05360752725]
    zero_counts: [0, 0, 0, 0, 0, 0]
    heartbeat_timeout: 0.2
    drives:
      identity: {vendor: 0x000C0E1D, product: 0x00000402}   # the simulated servo (board/sim/sim_cia402_drive.hpp)

sim:
  cell: paper.yaml            # next to this file's ../cells/, or a shipped cell name
