#pragma once
// The controller's configuration: what coweld-fw reads at start-up (--config FILE, YAML,
// format coweld-fw/1). Everything the controller knows about its cell that a job does not
// carry: its period, its robots' kinematic models, how each robot's drives are reached (one
// CAN bus per robot, CiA 402 node ids, encoder scaling), where each wrist F/T sensor streams
// from, the safety margins, the host's public key, the LCM URL and the RT settings.
//
// A job is checked against it at load: same robot names and models in the same order, the
// same period, and a program that builds (CellController::admit,
// firmware/control/cell_controller.hpp). The job's joint limits are NOT yet checked against
// the models here: at load the supervisor takes the job's own (a known gap, the reliability
// work's to close).
//
// Start-up only (not RT): read_fw_config throws std::runtime_error with "file:line:col: key:
// what" for every bad value (common/files/yaml_reader.hpp).
//
// Example (data/controllers/paper-sim.yaml is the shipped one):
//   format: coweld-fw/1
//   name: paper-sim
//   cell_id: paper-sim             # the cell on the link (1..32 of a-z 0-9 -); default: name.
//                                  #   The controller acts only on messages for it.
//   period: 0.005                  # s; 0.002, 0.004 and 0.005 are supported
//   overrun_limit: 3               # overruns in a row -> E-stop
//   lcm_url: memq://               # udpm://239.255.76.67:7667?ttl=0 on a real network
//   host_public_key: 64 hex chars  # Ed25519; or host_public_key_file: path (relative to this file;
//                                  #   one line of hex as coweld key gen writes it, read by
//                                  #   common/link/signing.hpp read_key_file, as the host reads it)
//   controller_secret_key_file: controller.key   # the controller's own Ed25519 secret key: it
//                                  #   signs every answer (acks, status, telemetry) and the
//                                  #   host pins its public half (--controller-key). Relative
//                                  #   to this file; made by coweld key gen --controller,
//                                  #   installed 0600 by tools/flash --controller-key; refused
//                                  #   when group or others may read it. No inline form.
//   job_capacity_mb: 32            # each of the two job buffers (active and staging)
//   telemetry_decimation: 10       # publish one telemetry sample every N cycles
//   rt: {priority: 80, cpu: 1, lock_memory: true}
//   bus_load_limit: 0.8            # refuse a bus above this worst-case load
//   safety: {speed_factor: 1.0, following_window: 0.01, following_window_at_speed: 0.04,
//            position_margin: 0.0, ft_timeout_cycles: 3, drive_timeout_cycles: 3}
//            # the following window (rad) grows linearly with the commanded joint speed,
//            #   from following_window at standstill to following_window_at_speed at the
//            #   joint's speed limit (LinuxCNC's MIN_FERROR / FERROR); each a number for every
//            #   joint or a list of 6; the drives' own window (0x6065) is twice the larger
//   robots:
//     - name: robot1
//       model: er16-1600           # robot file, as in a cell file
//       can: {kind: socketcan, interface: can0, bitrate: 1000000}
//            # kind: inproc (simulated board only) | socketcan | udp (cannelloni:
//            #   local_port, remote: "127.0.0.1:20000")
//       nodes: [1, 2, 3, 4, 5, 6]
//       counts_per_rad: [83443.0, ...]   # one per joint; the sign sets the direction
//       zero_counts: [0, 0, 0, 0, 0, 0]  # optional
//       heartbeat_timeout: 0.2           # optional, s
//       zero_calibrated: true            # the zeros were measured (default: true on the sim
//                                        #   board's inproc bus, false elsewhere: no enable)
//       drives:                          # optional: what bring-up writes and expects
//         identity: {device_type: 0x00020192, vendor: 0x0000009A, product: 0x00030924}
//         objects:                       # the drive's own objects, after (and over) the
//           - [0x2100, 1, u16, 500]      #   generated list (firmware/fieldbus/canopen_master.hpp)
//         check_units: true              # 0x6092 feed per revolution == |counts_per_rad| 2 pi
//         parking: [0, -1.57, 1.57, 0, 0, 0]   # optional, rad: bring-up refused farther than
//         parking_tolerance: 0.05              #   this from it
//         master_node: 127               # the controller's heartbeat id on this bus
//         master_heartbeat_period: 0.05  # s
//         eds: servo.eds                 # optional: the drives' EDS (CiA 306; relative to this
//                                        #   file). Every object the controller writes must be
//                                        #   there, writable, of the type written; every object
//                                        #   it reads, readable. Its VendorNumber/ProductNumber
//                                        #   are the expected identity unless `identity` says.
//       ft: {address: 192.168.1.10, port: 49152, counts_per_force: 10000,
//            counts_per_torque: 100000, rate: 1000}    # transfer robots; counts per N and
//            # per N m: the sensor's calibration page (calcpf, calcpt), default the EtherDAQ
//            # sample code's 10000 and 100000 (common/fieldbus/etherdaq_protocol.hpp); prove
//            # them with coweld-fw --ft-check --load-kg M (firmware/app/ft_check.hpp)
//   sim:                           # the simulated board only
//     cell: paper.yaml             # the cell as built: plant, calibration errors, disturbance
//   io:                            # the linux board: a CiA 401 I/O module (firmware/fieldbus/cia401_io.hpp)
//     can: {kind: socketcan, interface: can3, bitrate: 1000000}   # its own bus, no robot's
//     node: 32
//     output_bytes: 2              # RPDO1 length as the module maps it (8 outputs a byte)
//     input_bytes: 2               # TPDO1 bytes holding inputs
//     heartbeat_timeout_cycles: 50 # optional; default 0.2 s
//     input_timeout_cycles: 25     # optional; default 0.1 s without a TPDO1 -> E-stop
//     configure_node: true         # optional: write 0x1017, 0x1800:05, 0x6206/0x6207 by SDO
//     heartbeat_producer_ms: 50    # optional; default a quarter of the heartbeat timeout
//     tpdo_event_timer_ms: 20      # optional; default half the input timeout
//     outputs:                     # bit 0..63, or {bit: N, invert: true}
//       gripper.robot1: 0          # every transfer robot (one with 'ft') needs one
//       clamp: 2                   # optional
//       arc: 3                     # required
//     inputs:
//       part_present: 0            # required
//       estop_chain_ok: 1          # required; 1 = chain closed
//       collision.robot1: {bit: 4, invert: true}   # optional, per robot

#include "common/fieldbus/can_bus_load.hpp"
#include "common/link/cell_id.hpp"
#include "common/link/signing.hpp"
#include "common/fieldbus/drive_setup.hpp"
#include "common/fieldbus/etherdaq_protocol.hpp"
#include "firmware/fieldbus/canopen_master.hpp"
#include "common/model/robot_model.hpp"
#include "firmware/fieldbus/cia401_io.hpp"
#include "firmware/safety/safety_supervisor.hpp"

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace coweld::fw {

enum class CanKind : std::uint8_t { kInproc, kSocketcan, kUdp };
const char* to_string(CanKind k) noexcept;

struct FwCanConfig {
  CanKind kind = CanKind::kInproc;
  std::string interface;   // socketcan: can0
  double bitrate = 1e6;    // bit/s, for the bus-load check
  std::uint16_t local_port = 0;  // udp
  std::string remote;            // udp: "address:port"
};

struct FwFtConfig {
  std::string address = "127.0.0.1";
  std::uint16_t port = 49152;  // 0 on the simulated board: the simulated sensor's port
  // Absent keys: the EtherDAQ sample code's defaults, the only documented values.
  double counts_per_force = etherdaq::kDefaultCountsPerForce;    // counts per N
  double counts_per_torque = etherdaq::kDefaultCountsPerTorque;  // counts per N m
  double rate = 1000.0;  // Hz
};

/// What the controller writes into and expects from a robot's drives at bring-up, beyond the
/// generated list (firmware/fieldbus/canopen_master.hpp default_objects).
struct FwDrivesConfig {
  cia402::DriveIdentity identity{};
  std::vector<cia402::ObjWrite> objects;  // the configuration's own, in order
  bool check_units = true;
  std::optional<Joints> parking;
  double parking_tolerance = 0.05;  // rad
  std::uint8_t master_node = 127;
  double master_heartbeat_period = 0.05;  // s
  std::optional<std::filesystem::path> eds;  // the drives' EDS (resolved path): everything the
                                             // controller writes and reads must be in it
};

struct FwRobotConfig {
  std::string name;
  std::string model_name;  // as written (e.g. er16-1600)
  RobotModel model;        // loaded from the robot file
  FwCanConfig can;
  std::array<std::uint8_t, kAxes> nodes{};
  Joints counts_per_rad = Joints::Zero();
  std::array<std::int32_t, kAxes> zero_counts{};
  double heartbeat_timeout = 0.2;
  bool zero_calibrated = false;
  FwDrivesConfig drives;
  std::optional<FwFtConfig> ft;
};

struct FwSafetyConfig {
  double speed_factor = 1.0;       // joint speed limit = max_velocity * factor
  Joints following_window = Joints::Constant(0.01);           // rad at standstill (MIN_FERROR)
  Joints following_window_at_speed = Joints::Constant(0.04);  // rad at the speed limit (FERROR)
  double position_margin = 0.0;    // rad beyond the joint range
  std::uint32_t ft_timeout_cycles = 3;
  std::uint32_t drive_timeout_cycles = 3;
};

struct FwRtConfig {
  int priority = 80;  // SCHED_FIFO 1..99
  int cpu = -1;       // -1: no pinning
  bool lock_memory = true;
};

/// The linux board's discrete I/O: a CiA 401 module on its own SocketCAN bus. Signals are in
/// `module` by robot index (the robots' order in this file).
struct FwIoConfig {
  FwCanConfig can;
  Cia401IoConfig module;
};

struct FwConfig {
  std::filesystem::path file;  // where it was read from (for messages)
  std::string name;
  /// The cell on the link (common/link/cell_id.hpp): the controller acts only on messages for
  /// it. Key `cell_id`; without it, `name` (which must then be a valid cell id).
  link::CellId cell_id;
  double period = 0.005;
  std::uint32_t overrun_limit = 3;
  std::string lcm_url = "memq://";
  std::optional<std::array<std::uint8_t, 32>> host_public_key;
  std::optional<SecretKey> controller_secret_key;  // controller_secret_key_file (never on the host)
  std::size_t job_capacity = 32u << 20;  // bytes per job buffer
  std::uint32_t telemetry_decimation = 10;
  FwRtConfig rt;
  double bus_load_limit = 0.8;
  FwSafetyConfig safety;
  std::vector<FwRobotConfig> robots;
  std::optional<std::filesystem::path> sim_cell;  // resolved path
  std::optional<FwIoConfig> io;                    // the linux board's I/O module
};

/// Reads and checks a controller configuration (throws std::runtime_error naming file, line,
/// key). Checks: known format, period in (0, 0.1], robots 1..8 with unique names, six unique
/// nodes 1..127 per robot, counts_per_rad finite and non-zero, bus load of each robot's bus
/// within bus_load_limit at the period (common/fieldbus/can_bus_load.hpp), key 32 bytes; the io section:
/// a socketcan bus no robot uses, node 1..127, every bit 0..63 inside its image and used once
/// per direction, known robot names, a gripper output for every robot with an F/T sensor
/// (the transfer robots), the arc output, the part-present and E-stop chain inputs, the
/// module's heartbeat and TPDO timers shorter than the timeouts that watch them.
FwConfig read_fw_config(const std::filesystem::path& file);

/// The CANopen master's configuration of one robot's bus: nodes, scaling, joint limits from
/// the model, and each axis's object list (default_objects + the drives section's objects).
/// Throws std::runtime_error naming the robot and axis when a value does not fit its object.
CanopenMasterConfig canopen_config(const FwRobotConfig& robot, double period, const FwSafetyConfig& safety);

/// The supervisor's following window of these safety settings.
FollowingWindow following_window(const FwSafetyConfig& safety);

// --- added by the deployment work (coweld busload shares the load model) ---------------------

/// Drives are expected to send a heartbeat at least this many times per heartbeat_timeout
/// (0.05 s at the default 0.2 s, as board/sim's drive does); the load check counts them so.
inline constexpr double kHeartbeatsPerTimeout = 4.0;

/// The worst-case load model of one robot's bus (common/fieldbus/can_bus_load.hpp): its six axes with
/// one RPDO and one TPDO each, one SYNC, and the heartbeats when they are monitored. `bus`
/// names it: the interface (socketcan), "udp:PORT" or "inproc:ROBOT".
CanBusLoadConfig bus_load_config(const FwRobotConfig& robot);

/// read_fw_config with every check except the bus load (coweld busload reports the loads at
/// any period instead of refusing the file).
FwConfig read_fw_config_without_load_check(const std::filesystem::path& file);

/// What the host reads of a controller configuration (coweld busload, coweld plan
/// --controller): every check but the bus load, and neither host_public_key_file nor
/// controller_secret_key_file is opened (they are provisioned on the controller;
/// host_public_key and controller_secret_key stay empty then). Same file, same rules,
/// same messages as the controller's own reading.
FwConfig read_fw_config_for_host(const std::filesystem::path& file);

}  // namespace coweld::fw
