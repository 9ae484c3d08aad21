#pragma once
// The cell's discrete I/O on a CANopen CiA 401 (generic I/O profile) module: the linux
// board's BoardIo. Grippers, fixture clamp and arc enable are digital outputs, part present,
// the E-stop chain and the robots' collision sensors digital inputs, all on one node of a
// dedicated CAN bus (the robots' CANopen masters read every frame of their own bus and would
// take the module's frames for their drives': sharing a robot's bus is not supported).
//
// Process data (CiA 401 default mapping of the digital objects, little-endian, bit b of the
// 64-bit image = bit b%8 of byte b/8):
//   RPDO1 (0x200 + node, output_bytes long): 0x6200 write outputs 8-bit, bytes 1..n
//   TPDO1 (0x180 + node, >= input_bytes long): 0x6000 read inputs 8-bit, bytes 1..n
// Each signal is one bit with an optional invert (the wire level is the logical value XOR
// invert). The E-stop chain input is 1 while the chain is closed, so a broken wire reads as
// E-stop.
//
// Per cycle (board::BoardIo::cycle(), the first thing of every controller cycle, RT thread):
// read every pending frame (TPDO1, heartbeat, SDO reply, EMCY), step the bring-up, then send
// RPDO1 with the outputs as set during the previous cycle (one cycle of output latency: a
// set_arc() in cycle k is on the wire at the start of cycle k+1). Everything after
// configure() is noexcept, allocation-free, fixed-size.
//
// Bring-up after start() and again after every boot-up message of the node: expedited SDO
// downloads in pre-operational (when `configure_node`): 0x1017 producer heartbeat time, TPDO1
// event timer 0x1800:05 (so that unchanged inputs still arrive), and per output byte 0x6206
// error mode / 0x6207 error value: on a communication error the module itself drives the arc
// output to "off" and holds the grippers and the clamp (a gripper must never drop the part).
// An unanswered write is repeated every sdo_timeout_cycles for as long as it takes (a module
// that powers up after the controller is not a fault, it trips the E-stop until it is up); an
// abort is a latched configuration fault (E-stop until the program restarts: the module does
// not hold the configuration the safety argument needs). Then NMT "start remote node",
// repeated every nmt_retry_cycles while the node's heartbeat does not report operational.
// A heartbeat silent for more than heartbeat_timeout_cycles restarts the bring-up from the
// SDO writes (the module may have lost power and come back with its defaults unheard).
//
// Fail-safe: estop_input() is true while the chain input reads open, the inputs are stale (no
// TPDO1 for more than input_timeout_cycles), the heartbeat is lost (none for more than
// heartbeat_timeout_cycles) or reports a state other than operational, or the configuration
// failed. Timing is counted in cycles (calls of cycle()): a frame received in cycle k keeps
// the link fresh through cycle k + timeout; cycle k + timeout + 1 trips.

#include "board/port.hpp"
#include "board/can_bus.hpp"
#include "common/fieldbus/cia402.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

namespace coweld::fw {

inline constexpr std::size_t kIoMaxRobots = 8;
inline constexpr int kIoMaxBits = 64;

/// One signal's place in the process image: bit 0..63, or -1 when not wired.
struct IoBit {
  std::int8_t bit = -1;
  bool invert = false;
  constexpr bool wired() const noexcept { return bit >= 0; }
};

struct Cia401IoConfig {
  std::uint8_t node = 0;           // 1..127
  std::uint8_t output_bytes = 8;   // RPDO1 length, as the module maps it (1..8)
  std::uint8_t input_bytes = 8;    // TPDO1 bytes holding inputs (1..8); shorter frames are refused
  // outputs
  std::array<IoBit, kIoMaxRobots> gripper{};  // by robot index; closed = 1
  IoBit clamp;                                // clamped = 1
  IoBit arc;                                  // arc on = 1
  // inputs
  IoBit part_present;                         // workpiece in the fixture = 1
  IoBit estop_chain_ok;                       // chain closed = 1
  std::array<IoBit, kIoMaxRobots> collision{};  // tripped = 1
  // link monitoring (cycles)
  std::uint32_t heartbeat_timeout_cycles = 50;
  std::uint32_t input_timeout_cycles = 25;
  std::uint32_t nmt_retry_cycles = 25;
  std::uint32_t sdo_timeout_cycles = 25;     // an unanswered SDO write is repeated after this
  // node configuration by SDO at each bring-up
  bool configure_node = true;
  std::uint16_t heartbeat_producer_ms = 50;  // 0x1017
  std::uint16_t tpdo_event_timer_ms = 20;    // 0x1800:05
  /// 0x1400:05, the module's deadline for RPDO1: no RPDO1 for this long is a communication
  /// error, on which (0x1029:01 = 0, pre-operational) the outputs take the 0x6206/0x6207
  /// reaction. Without it a module whose master died keeps the last outputs: the arc on.
  std::uint16_t rpdo_deadline_ms = 20;
};

enum class Cia401Status : std::uint8_t { kOk, kInvalidConfig, kNotConfigured };
const char* to_string(Cia401Status s) noexcept;

enum class Cia401Phase : std::uint8_t {
  kUnconfigured,
  kIdle,         // configured, start() not called
  kConfiguring,  // SDO writes
  kStarting,     // NMT start sent, waiting for an operational heartbeat
  kOperational,  // heartbeat says operational
  kFailed,       // a configuration write was refused or never answered (latched)
};
const char* to_string(Cia401Phase p) noexcept;

/// Why estop_input() is true (the first reason that holds, in this order).
enum class Cia401Trip : std::uint8_t {
  kNone,
  kConfigFailed,
  kHeartbeatLost,    // none yet, or none for more than heartbeat_timeout_cycles
  kNotOperational,   // the heartbeat reports another state
  kInputsStale,      // no TPDO1 for more than input_timeout_cycles (or none yet)
  kChainOpen,        // the E-stop chain input reads open
};
const char* to_string(Cia401Trip t) noexcept;

class Cia401Io final : public board::BoardIo {
 public:
  static constexpr std::size_t kMaxFramesPerCycle = 64;  // received frames handled per cycle
  static constexpr std::size_t kMaxSdoWrites = 4 + 2 * 8;

  Cia401Io() noexcept = default;

  /// Start-up. kInvalidConfig for: node outside 1..127, byte counts outside 1..8, a bit
  /// outside the image (>= 8 * bytes) or used twice in one direction, the arc output, the
  /// part-present or the chain input not wired, a zero timeout or RPDO deadline, and an
  /// inverted arc output or chain input (both must be active-high: a module powering up with
  /// its outputs at 0 must not light the arc, a broken wire must read as an open chain).
  Cia401Status configure(const Cia401IoConfig& config, CanBus& bus) noexcept;
  /// Begin the bring-up (SDO configuration, NMT start) at the next cycle.
  void start() noexcept;

  // ---- board::BoardIo ----
  void cycle() noexcept override;
  void set_gripper(int robot, bool closed) noexcept override;
  void set_fixture_clamp(bool clamped) noexcept override { put(config_.clamp, clamped); }
  void set_arc(bool on) noexcept override { put(config_.arc, on); }
  /// True when the part-present input reads 1 on fresh inputs of an operational node that is
  /// not tripped (the pose is the host's business: only presence is sensed).
  bool workpiece_at_start(const Pose& t_wo) noexcept override;
  bool estop_input() const noexcept override { return trip_ != Cia401Trip::kNone; }
  /// Collision bits of the last TPDO1 (robot r = bit r), 0 before the first.
  std::uint32_t collision_inputs() const noexcept override { return collisions_; }

  // ---- state ----
  Cia401Phase phase() const noexcept { return phase_; }
  Cia401Trip trip() const noexcept { return trip_; }
  cia402::NmtState node_state() const noexcept { return nmt_; }
  /// The output image as sent next (wire levels, after invert).
  std::uint64_t output_image() const noexcept { return outputs_; }
  /// The input image of the last TPDO1 (wire levels).
  std::uint64_t input_image() const noexcept { return inputs_; }
  bool part_present() const noexcept { return part_present_; }
  std::uint64_t cycles() const noexcept { return cycle_; }
  /// Cycles since the last TPDO1 / heartbeat was received (0: in this cycle); UINT64_MAX when none yet.
  std::uint64_t inputs_age() const noexcept { return tpdo_seen_ ? cycle_ - tpdo_at_ : UINT64_MAX; }
  std::uint64_t heartbeat_age() const noexcept { return heartbeat_seen_ ? cycle_ - heartbeat_at_ : UINT64_MAX; }
  std::uint64_t nmt_starts() const noexcept { return nmt_starts_; }
  std::uint64_t sdo_writes() const noexcept { return sdo_writes_; }  // sent, repeats included
  std::uint64_t boot_ups() const noexcept { return boot_ups_; }
  std::uint64_t tx_failed() const noexcept { return tx_failed_; }
  std::uint64_t bus_errors() const noexcept { return bus_errors_; }
  /// The last EMCY of the node (code, error register); code 0 when none.
  cia402::Emcy last_emcy() const noexcept { return emcy_; }
  /// The failed configuration write (phase kFailed): object, sub-index, abort code (0 = timeout).
  std::uint16_t failed_index() const noexcept { return failed_index_; }
  std::uint8_t failed_subindex() const noexcept { return failed_sub_; }
  std::uint32_t failed_abort_code() const noexcept { return failed_abort_; }

 private:
  struct SdoWrite {
    std::uint16_t index = 0;
    std::uint8_t sub = 0;
    std::uint8_t size = 1;  // 1 or 2 bytes
    std::uint16_t value = 0;
  };

  void put(const IoBit& b, bool on) noexcept;
  bool get(const IoBit& b) const noexcept;
  void dispatch(const CanFrame& f) noexcept;
  void on_sdo_reply(const CanFrame& f) noexcept;
  void begin_bring_up() noexcept;
  void step_bring_up() noexcept;
  void send_sdo() noexcept;
  void update_trip() noexcept;
  void send(const CanFrame& f) noexcept;

  Cia401IoConfig config_{};
  CanBus* bus_ = nullptr;
  Cia401Phase phase_ = Cia401Phase::kUnconfigured;
  Cia401Trip trip_ = Cia401Trip::kHeartbeatLost;
  std::array<SdoWrite, kMaxSdoWrites> sdo_{};
  std::size_t sdo_count_ = 0;
  std::size_t sdo_next_ = 0;     // the write in progress
  std::uint64_t sdo_sent_at_ = 0;
  bool sdo_waiting_ = false;
  bool start_pending_ = false;
  std::uint64_t nmt_sent_at_ = 0;
  bool nmt_sent_ = false;
  std::uint64_t cycle_ = 0;
  std::uint64_t outputs_ = 0;
  std::uint64_t inputs_ = 0;
  bool tpdo_seen_ = false;
  std::uint64_t tpdo_at_ = 0;
  bool heartbeat_seen_ = false;
  std::uint64_t heartbeat_at_ = 0;
  cia402::NmtState nmt_ = cia402::NmtState::kUnknown;
  bool part_present_ = false;
  std::uint32_t collisions_ = 0;
  cia402::Emcy emcy_{};
  std::uint16_t failed_index_ = 0;
  std::uint8_t failed_sub_ = 0;
  std::uint32_t failed_abort_ = 0;
  std::uint64_t nmt_starts_ = 0;
  std::uint64_t sdo_writes_ = 0;
  std::uint64_t phase_since_ = 0;  // cycle the current bring-up step began
  std::uint64_t boot_ups_ = 0;
  std::uint64_t tx_failed_ = 0;
  std::uint64_t bus_errors_ = 0;
};

// CiA 401 objects written at bring-up.
inline constexpr std::uint16_t kObjProducerHeartbeat = 0x1017;
inline constexpr std::uint16_t kObjTpdo1Communication = 0x1800;  // sub 5: event timer, ms
inline constexpr std::uint8_t kSubEventTimer = 5;
inline constexpr std::uint16_t kObjErrorMode8 = 0x6206;   // sub n: output byte n, 1 = go to error value
inline constexpr std::uint16_t kObjErrorValue8 = 0x6207;  // sub n: output byte n, the error value
inline constexpr std::uint16_t kObjRpdo1Communication = 0x1400;  // sub 5: deadline (event timer), ms
inline constexpr std::uint16_t kObjErrorBehaviour = 0x1029;       // sub 1: communication error
inline constexpr std::uint8_t kErrorBehaviourPreOperational = 0;
inline constexpr std::uint16_t kObjReadInput8 = 0x6000;
inline constexpr std::uint16_t kObjWriteOutput8 = 0x6200;

}  // namespace coweld::fw
