# An example configuration for a real controller board (PREEMPT_RT Linux) running the paper
# cell: tools/flash installs it as /etc/coweld/controller.yaml and the service starts
# `coweld-fw --board linux --config /etc/coweld/controller.yaml`. Every key is documented in
# firmware/fw_config.hpp. Adapt the node ids, encoder scaling and addresses to the hardware:
# the values below are placeholders for a typical wiring, not measured.
format: coweld-fw/1
name: paper-linux
period: 0.004                 # s: 250 Hz; worst-case bus load 36.7 % at 1 Mbit/s (coweld busload)
overrun_limit: 3
lcm_url: udpm://239.255.76.67:7667?ttl=0      # the cell network, not routed
# The host's Ed25519 public key, installed with the config (tools/flash --key host.pub). The
# controller refuses to start without it: every job and motion command must be signed.
host_public_key_file: host.pub
job_capacity_mb: 32
telemetry_decimation: 10      # 25 Hz telemetry
rt: {priority: 80, cpu: 1, lock_memory: true}  # CPU 1 isolated (isolcpus=1 nohz_full=1)
bus_load_limit: 0.8
safety: {speed_factor: 1.0, following_window: 0.02, position_margin: 0.0,
         ft_timeout_cycles: 3, drive_timeout_cycles: 3}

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
    heartbeat_timeout: 0.2
    ft: {address: 192.168.1.11, port: 49152, counts_per_force: 1000000,
         counts_per_torque: 1000000, rate: 1000}
  - name: robot2
    model: er16-1600
    can: {kind: socketcan, interface: can1, bitrate: 1000000}
    nodes: [1, 2, 3, 4, 5, 6]
    counts_per_rad: [166886.05360752725, 166886.05360752725, 166886.05360752725,
                     166886.05360752725, 166886.05360752725, 166886.05360752725]
    zero_counts: [0, 0, 0, 0, 0, 0]
    heartbeat_timeout: 0.2
    ft: {address: 192.168.1.12, port: 49152, counts_per_force: 1000000,
         counts_per_torque: 1000000, rate: 1000}
  - name: robot3
    model: ier8-720
    can: {kind: socketcan, interface: can2, bitrate: 1000000}
    nodes: [1, 2, 3, 4, 5, 6]
    counts_per_rad: [166886.05360752725, 166886.05360752725, 166886.05360752725,
                     166886.05360752725, 166886.05360752725, 166886.05360752725]
    zero_counts: [0, 0, 0, 0, 0, 0]
    heartbeat_timeout: 0.2
