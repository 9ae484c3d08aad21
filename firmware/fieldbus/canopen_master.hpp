#pragma once
// CANopen master for one bus (one robot): up to kCanopenMaxAxes CiA 402 drives in cyclic
// synchronous position mode (bus load: common/fieldbus/can_bus_load.hpp).
//
// Per cycle (RT thread, all noexcept, no allocation after configure()):
//   begin_cycle(now)   read every pending frame (TPDO1, EMCY, heartbeat, SDO reply, error
//                      frames), check heartbeats / missed TPDOs / following error / drive
//                      faults, step the bring-up and each drive's power state machine;
//   set_targets(q)     joint targets (rad), accepted for axes in Operation enabled;
//   end_cycle()        send NMT / SDO requests due, RPDO1 of every axis, then SYNC.
// The drives apply RPDO1 and sample TPDO1 at SYNC, so the actual positions read in cycle k+1
// answer the targets of cycle k.
//
// Bring-up after start(): write mode of operation 8 (CSP) by expedited SDO to each node
// (repeated on timeout), NMT start each node (repeated until its first TPDO1), then
// Operational. enable() walks every drive Switch on disabled -> Ready to switch on ->
// Switched on -> Operation enabled, one step per cycle as the statusword confirms; before the
// last step the target is set to the actual position, so enabling never jumps. Until an axis
// is enabled its target follows its actual position.
//
// Faults are latched (the first one names its cause: kind, node, code) and put every enabled
// drive into quick stop; fault_reset() clears the latch and resets faulted drives (rising
// edge of controlword bit 7), after which enable() is needed again.

#include "board/can_bus.hpp"
#include "common/fieldbus/cia402.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>

namespace coweld::fw {

inline constexpr std::size_t kCanopenMaxAxes = 8;

struct CanopenAxisConfig {
  std::uint8_t node = 0;            // 1..127
  double counts_per_rad = 0;        // encoder counts per joint radian; the sign sets direction
  std::int32_t zero_counts = 0;     // counts at q = 0
  double heartbeat_timeout = 0.2;   // s without a heartbeat before a fault; 0 = not monitored
};

struct CanopenMasterConfig {
  std::array<CanopenAxisConfig, kCanopenMaxAxes> axes{};
  std::size_t axis_count = 0;
  int max_missed_tpdo = 3;          // consecutive cycles without TPDO1 tolerated (lost frames)
  double max_target_step = 0.1;     // rad per cycle a new target may differ from the last; 0 = off
  double sdo_timeout = 0.05;        // s before an unanswered SDO write is repeated
  int sdo_attempts = 4;             // writes before kSdoTimeout
  double nmt_retry = 0.05;          // s between NMT start repeats to a silent node
  double start_timeout = 1.0;       // s from start() until every node sends TPDO1
  double transition_timeout = 0.5;  // s a requested power-state step may take
};

enum class CanopenStatus : std::uint8_t {
  kOk,
  kInvalidConfig,
  kNotConfigured,
  kWrongSize,      // set_targets: span size != axis count
  kNotFinite,      // set_targets: NaN / inf
  kStepTooLarge,   // set_targets: |q - last target| > max_target_step (fault latched)
  kBusFull,        // end_cycle: a frame could not be queued (counted)
  kBusError,       // end_cycle: the bus reported an error
};
const char* to_string(CanopenStatus s) noexcept;

enum class CanopenFaultKind : std::uint8_t {
  kNone,
  kHeartbeatTimeout,   // node silent longer than its heartbeat timeout
  kPdoTimeout,         // TPDO1 missing more than max_missed_tpdo cycles in a row
  kEmergency,          // EMCY received: code = error code, error_register
  kFollowingError,     // statusword bit 13 in CSP
  kDriveFault,         // statusword reports Fault / Fault reaction active; code = statusword
  kUnexpectedBoot,     // boot-up message after bring-up (the drive reset)
  kSdoAbort,           // mode write refused; code = abort code
  kSdoTimeout,         // mode write unanswered
  kStartTimeout,       // node did not become operational
  kTransitionTimeout,  // power-state step not confirmed; code = PowerState reached
  kTargetStep,         // set_targets step too large; code = |step| in counts (saturated)
  kBusOff,             // controller error frame: bus off
};
const char* to_string(CanopenFaultKind k) noexcept;

struct CanopenFault {
  CanopenFaultKind kind = CanopenFaultKind::kNone;
  std::uint8_t node = 0;  // 0 = the bus itself
  std::uint32_t code = 0;
  std::uint8_t error_register = 0;
  double time = 0;  // s, begin_cycle time of detection
};

enum class CanopenPhase : std::uint8_t { kUnconfigured, kIdle, kConfiguring, kStarting, kOperational, kStopped };
const char* to_string(CanopenPhase p) noexcept;

/// What the master asks of every drive.
enum class DriveRequest : std::uint8_t { kDisabled, kEnabled, kQuickStop };

struct CanopenAxisState {
  std::uint8_t node = 0;
  cia402::NmtState nmt = cia402::NmtState::kUnknown;
  cia402::PowerState power = cia402::PowerState::kUnknown;
  std::uint16_t statusword = 0;
  std::uint16_t controlword = 0;     // last sent
  std::int32_t actual_counts = 0;
  std::int32_t target_counts = 0;    // last sent
  double actual = 0;                 // rad
  double target = 0;                 // rad
  bool mode_set = false;             // 0x6060 = 8 acknowledged
  bool tpdo_seen = false;            // a TPDO1 since start()
  bool fresh = false;                // a TPDO1 in this cycle
  std::uint32_t missed = 0;          // consecutive cycles without TPDO1
  std::uint64_t lost_tpdo = 0;       // total cycles without TPDO1 while operational
  double last_heartbeat = 0;         // s
};

class CanopenMaster {
 public:
  /// Start-up (not RT). kInvalidConfig for: no axes or more than kCanopenMaxAxes, a node
  /// outside 1..127 or repeated, counts_per_rad zero or not finite, negative timeouts.
  CanopenStatus configure(const CanopenMasterConfig& config, CanBus& bus) noexcept;

  // ---- commands (take effect in the next cycle) ----
  /// Begin bring-up (mode write, NMT start). Also after stop().
  void start(double now) noexcept;
  /// NMT stop to all nodes; PDOs and SYNC cease.
  void stop() noexcept;
  /// NMT reset node to all nodes, then bring-up again.
  void reset(double now) noexcept;
  /// Walk every drive up to Operation enabled (each step within transition_timeout).
  void enable() noexcept;
  void disable() noexcept { request_ = DriveRequest::kDisabled; }
  void quick_stop() noexcept { request_ = DriveRequest::kQuickStop; }
  /// Clear the latched fault and reset faulted drives; they come back Switch on disabled.
  void fault_reset() noexcept;

  // ---- cycle ----
  void begin_cycle(double now) noexcept;
  CanopenStatus set_targets(std::span<const double> q) noexcept;
  CanopenStatus end_cycle() noexcept;

  // ---- state ----
  CanopenPhase phase() const noexcept { return phase_; }
  DriveRequest request() const noexcept { return request_; }
  std::size_t axis_count() const noexcept { return count_; }
  const CanopenAxisState& axis(std::size_t i) const noexcept { return axes_[i]; }
  /// Every axis in Operation enabled (and targets accepted).
  bool all_enabled() const noexcept;
  bool faulted() const noexcept { return fault_.kind != CanopenFaultKind::kNone; }
  const CanopenFault& fault() const noexcept { return fault_; }
  std::uint64_t fault_count() const noexcept { return fault_count_; }
  std::uint64_t tx_full() const noexcept { return tx_full_; }
  std::uint64_t bus_errors() const noexcept { return bus_errors_; }
  /// Actual positions, rad (q.size() >= axis_count()).
  void actual_positions(std::span<double> q) const noexcept;

  std::int32_t to_counts(std::size_t axis, double q) const noexcept;
  double to_rad(std::size_t axis, std::int32_t counts) const noexcept;

 private:
  struct Link {  // per-axis bookkeeping the caller does not need
    int sdo_attempts = 0;
    double sdo_sent_at = 0;
    bool sdo_due = false;
    double nmt_sent_at = 0;
    bool nmt_due = false;
    bool reset_pending = false;  // fault reset requested for this drive
    bool reset_edge = false;     // bit 7 in the next controlword
    double power_since = 0;      // when `power` last changed
  };

  void dispatch(const CanFrame& f) noexcept;
  void raise(CanopenFaultKind kind, std::uint8_t node, std::uint32_t code = 0, std::uint8_t reg = 0) noexcept;
  void check_axes() noexcept;
  void step_bring_up() noexcept;
  void step_power(std::size_t i) noexcept;
  int index_of(std::uint8_t node) const noexcept;
  CanStatus put(const CanFrame& f) noexcept;

  CanopenMasterConfig config_{};
  CanBus* bus_ = nullptr;
  std::size_t count_ = 0;
  std::array<CanopenAxisState, kCanopenMaxAxes> axes_{};
  std::array<Link, kCanopenMaxAxes> links_{};
  std::array<std::int8_t, 128> node_index_{};  // node -> axis index, -1 = not ours
  CanopenPhase phase_ = CanopenPhase::kUnconfigured;
  DriveRequest request_ = DriveRequest::kDisabled;
  CanopenFault fault_{};
  std::uint64_t fault_count_ = 0;
  double now_ = 0;
  double started_at_ = 0;
  bool sync_sent_ = false;  // the last end_cycle sent SYNC: TPDO1s are due now
  bool nmt_broadcast_due_ = false;
  cia402::NmtCommand nmt_broadcast_ = cia402::NmtCommand::kStop;
  bool tx_error_ = false;
  std::uint64_t tx_full_ = 0;
  std::uint64_t bus_errors_ = 0;
};

}  // namespace coweld::fw
