# An example configuration for a real controller board (PREEMPT_RT Linux) running the paper
# cell: tools/flash installs it as /etc/coweld/controller.yaml and the service starts
# `coweld-fw --board linux --config /etc/coweld/controller.yaml`. Every key is documented in
# firmware/app/fw_config.hpp. Adapt the node ids, encoder scaling and addresses to the hardware:
# the values below are placeholders for a typical wiring, not measured.
format: coweld-fw/1
name: paper-linux
# The cell on the link (1..32 of a-z 0-9 -; default: name): the controller acts only on
# messages for it, and the host names it (coweld ... --cell-id paper-linux, or --controller
# THIS_FILE). Give each controller sharing a network its own.
cell_id: paper-linux
# s: 200 Hz, the paper's 5 ms cycle and the cells' planner.controller_period (a job must be
# planned at this period: coweld plan CELL --controller THIS_FILE). Worst-case bus load 29.5 %
# per robot bus at 1 Mbit/s (coweld busload; common/fieldbus/can_bus_load.cpp): SYNC 55 bits +
# 6 x (RPDO 115 + TPDO 115) = 1435 bits per cycle, plus 6 heartbeats of 65 bits every 0.05 s
# (heartbeat_timeout / 4) = 7800 bit/s; (1435 + 7800 x 0.005) / 1e6 = 1.474 ms per 5 ms = 29.48 %.
period: 0.005
overrun_limit: 3
lcm_url: udpm://239.255.76.67:7667?ttl=0      # the cell network, not routed
# The host's Ed25519 public key, installed with the config (tools/flash --key host.pub). The
# controller refuses to start without it: every job and motion command must be signed.
host_public_key_file: host.pub
# The controller's own Ed25519 secret key: it signs every answer (acks, status, telemetry), and
# the host pins its public half (coweld upload/start/status ... --controller-key board.pub).
# `coweld key gen --controller --out board` makes the pair on the host, tools/flash
# --controller-key board.key installs it (0600, owned by the service user coweld). The
# controller refuses to start without it, or when group or others may read it.
controller_secret_key_file: controller.key
job_capacity_mb: 32
telemetry_decimation: 10      # 20 Hz telemetry
rt: {priority: 80, cpu: 1, lock_memory: true}  # CPU 1 isolated (isolcpus=1 nohz_full=1)
bus_load_limit: 0.8
# Following window (rad, against the target each measurement answers): a starting point for
# real drives, 0.01 at standstill growing to 0.04 at a joint's speed limit; tighten it once
# the report of a first run (coweld log report: "joint following (checked)") shows the lag.
safety: {speed_factor: 1.0, following_window: 0.01, following_window_at_speed: 0.04,
         position_margin: 0.0, ft_timeout_cycles: 3, drive_timeout_cycles: 3}

# One CAN bus per robot at 1 Mbit/s (the interfaces are brought up at this bitrate by
# systemd-networkd, see data/systemd/80-coweld-can.network; tools/preflight checks it).
robots:
  - name: robot1
    model: er16-1600
    can: {kind: socketcan, interface: can0, bitrate: 1000000}
    nodes: [1, 2, 3, 4, 5, 6]
    counts_per_rad: [166886.05360752725, 166886.05360752725, 166886.05360752725,
                     166886.05360752725, 166886.05360752725, 166886.05360752725]
    zero_counts: [0, 0, 0, 0, 0, 0]
    zero_calibrated: false       # placeholder zeros: measure each axis against a known pose, then true
    heartbeat_timeout: 0.2
    # Counts per N and per N m: the EtherDAQ sample code's defaults (10000, 100000; see
    # common/fieldbus/etherdaq_protocol.hpp), the only documented values. Your sensor's are on
    # its calibration page (netftcalapi.xml: calcpf, calcpt): write them here, then prove them
    # with the sensor on the robot: coweld-fw --ft-check --load-kg M --load-offset X,Y,Z.
    ft: {address: 192.168.1.11, port: 49152, counts_per_force: 10000,
         counts_per_torque: 100000, rate: 1000}
  - name: robot2
    model: er16-1600
    can: {kind: socketcan, interface: can1, bitrate: 1000000}
    nodes: [1, 2, 3, 4, 5, 6]
    counts_per_rad: [166886.05360752725, 166886.05360752725, 166886.05360752725,
                     166886.05360752725, 166886.05360752725, 166886.05360752725]
    zero_counts: [0, 0, 0, 0, 0, 0]
    zero_calibrated: false       # placeholder zeros: measure each axis against a known pose, then true
    heartbeat_timeout: 0.2
    ft: {address: 192.168.1.12, port: 49152, counts_per_force: 10000,   # as robot1's
         counts_per_torque: 100000, rate: 1000}
  - name: robot3
    model: ier8-720
    can: {kind: socketcan, interface: can2, bitrate: 1000000}
    nodes: [1, 2, 3, 4, 5, 6]
    counts_per_rad: [166886.05360752725, 166886.05360752725, 166886.05360752725,
                     166886.05360752725, 166886.05360752725, 166886.05360752725]
    zero_counts: [0, 0, 0, 0, 0, 0]
    zero_calibrated: false       # placeholder zeros: measure each axis against a known pose, then true
    heartbeat_timeout: 0.2

# The cell's discrete I/O: a CANopen CiA 401 module with 16 digital inputs and 16 digital
# outputs (24 V), node 32, on a CAN bus of its own (can3: the robots' CANopen masters read every
# frame of their bus, so the module cannot share one). At start and after every boot-up of the
# module the controller writes its heartbeat time (0x1017), its TPDO1 event timer (0x1800:05) and
# the communication-error reaction of every output (0x6206/0x6207: grippers and clamp hold,
# the arc goes off), then starts it (NMT). The E-stop reads active while the chain input is
# open, no TPDO1 came for input_timeout_cycles, or the heartbeat is lost or not operational.
io:
  can: {kind: socketcan, interface: can3, bitrate: 1000000}
  node: 32
  output_bytes: 2               # 16 outputs: RPDO1 = 0x6200 sub 1..2
  input_bytes: 2                # 16 inputs:  TPDO1 = 0x6000 sub 1..2
  heartbeat_timeout_cycles: 40  # 0.2 s at 5 ms
  input_timeout_cycles: 20      # 0.1 s without the inputs -> E-stop
  heartbeat_producer_ms: 50     # the module's heartbeat, four per timeout
  tpdo_event_timer_ms: 20       # the inputs at least every 20 ms, and on every change
  outputs:                      # bit 0..15 = DO1..DO16
    gripper.robot1: 0           # 1 = close (robot1 and robot2 carry the pipe)
    gripper.robot2: 1
    clamp: 2                    # 1 = clamp the pipe in its fixture
    arc: 3                      # 1 = arc enable of the power source (robot3 welds)
  inputs:                       # bit 0..15 = DI1..DI16
    part_present: 0             # 1 = a pipe in the fixture (inductive sensor)
    estop_chain_ok: 1           # 1 = E-stop chain closed (safety relay's feedback contact)
    collision.robot1: {bit: 2, invert: true}   # breakaway sensors open on a collision
    collision.robot2: {bit: 3, invert: true}
    collision.robot3: {bit: 4, invert: true}
