#pragma once
// Simulated CiA 402 servo drives on the device end of a CAN bus (in-process or UDP): the
// other side of firmware/fieldbus/canopen_master. Each drive has
//  - an NMT slave (boot-up message, pre-operational / operational / stopped, reset node and
//    reset communication), a heartbeat producer;
//  - an SDO server for expedited writes of the mode of operation (0x6060), aborting others;
//  - the CiA 402 power state machine driven by the controlword of RPDO1, reported in the
//    statusword of TPDO1 (bit 12 "follows command" and bit 13 following error in CSP);
//  - synchronous PDOs: at SYNC the drive takes the last RPDO1 target (CSP, Operation
//    enabled), moves, and answers TPDO1 with its statusword and actual position. Motion: the
//    actual position jumps to the target (lag time constant 0) or closes the gap by
//    1 - exp(-dt/tau) each SYNC; a position source hook (e.g. the cell plant) can supply it.
// Fault injection: drop a fraction of received and sent frames (seeded), an EMCY on demand
// (optionally entering Fault), heartbeat silence, and a frozen actual position (the drive
// stops following, so |target - actual| exceeds the following window and bit 13 is set).
// step() is allocation-free; configuration (add, set_position_source) is start-up work.

#include "board/can_bus.hpp"
#include "common/fieldbus/cia402.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <random>

namespace coweld::sim {

struct SimDriveConfig {
  std::uint8_t node = 1;
  std::int32_t initial_counts = 0;
  double lag_time_constant = 0.0;       // s; 0 = actual = target at each SYNC
  double heartbeat_period = 0.05;       // s; 0 = no heartbeat
  std::int32_t following_window = 5000; // counts
  double drop_fraction = 0.0;           // of received and of sent frames, 0..1
  std::uint32_t seed = 1;
};

class SimCia402Drive {
 public:
  SimCia402Drive() = default;
  explicit SimCia402Drive(const SimDriveConfig& config) noexcept;

  // ---- fault injection (take effect at the next step) ----
  void set_drop_fraction(double p) noexcept { config_.drop_fraction = p; }
  /// Send EMCY (code, error register); with enter_fault the drive goes Fault reaction active
  /// -> Fault and stays there until a fault reset.
  void inject_emcy(std::uint16_t code, std::uint8_t error_register, bool enter_fault = true) noexcept;
  void stop_heartbeat(bool stopped) noexcept { heartbeat_stopped_ = stopped; }
  /// The actual position stops following the target (a blocked axis).
  void freeze(bool frozen) noexcept { frozen_ = frozen; }

  // ---- observation ----
  std::uint8_t node() const noexcept { return config_.node; }
  cia402::PowerState state() const noexcept { return state_; }
  cia402::NmtState nmt() const noexcept { return nmt_; }
  cia402::Mode mode() const noexcept { return mode_; }
  std::uint16_t statusword() const noexcept;
  std::int32_t actual() const noexcept { return actual_; }
  std::int32_t target() const noexcept { return target_; }  // applied at the last SYNC
  /// Target and actual the moment Operation enabled was last entered.
  std::int32_t target_at_enable() const noexcept { return target_at_enable_; }
  std::int32_t actual_at_enable() const noexcept { return actual_at_enable_; }
  int enable_count() const noexcept { return enable_count_; }
  std::uint64_t dropped_rx() const noexcept { return dropped_rx_; }
  std::uint64_t dropped_tx() const noexcept { return dropped_tx_; }
  std::uint64_t syncs() const noexcept { return syncs_; }

 private:
  friend class SimCia402Drives;
  using PositionSource = std::function<std::int32_t(std::size_t axis, std::int32_t target, double now)>;

  void power_on(double now, CanBus& bus) noexcept;
  void tick(double now, CanBus& bus) noexcept;
  void on_frame(const CanFrame& f, double now, CanBus& bus, std::size_t index,
                const PositionSource& source) noexcept;
  void on_nmt(const CanFrame& f, double now, CanBus& bus) noexcept;
  void on_sdo(const CanFrame& f, CanBus& bus) noexcept;
  void on_rpdo(const CanFrame& f) noexcept;
  void on_sync(double now, CanBus& bus, std::size_t index, const PositionSource& source) noexcept;
  void apply_controlword(std::uint16_t cw) noexcept;
  void enter(cia402::PowerState s) noexcept;
  bool drop() noexcept;
  void send(const CanFrame& f, CanBus& bus) noexcept;

  SimDriveConfig config_{};
  cia402::NmtState nmt_ = cia402::NmtState::kBootUp;
  cia402::PowerState state_ = cia402::PowerState::kNotReadyToSwitchOn;
  cia402::Mode mode_ = cia402::Mode::kNone;
  std::uint16_t last_cw_ = 0;
  std::int32_t rpdo_target_ = 0;  // last received, applied at SYNC
  std::int32_t target_ = 0;
  std::int32_t actual_ = 0;
  std::int32_t target_at_enable_ = 0;
  std::int32_t actual_at_enable_ = 0;
  int enable_count_ = 0;
  bool following_error_ = false;
  bool heartbeat_stopped_ = false;
  bool frozen_ = false;
  bool fault_latched_ = false;    // an injected fault, cleared by a fault reset
  bool emcy_due_ = false;
  cia402::Emcy emcy_{};
  bool powered_ = false;
  double next_heartbeat_ = 0;
  double last_sync_ = -1;
  std::mt19937 rng_{1};
  std::uint64_t dropped_rx_ = 0;
  std::uint64_t dropped_tx_ = 0;
  std::uint64_t syncs_ = 0;
};

/// The drives of one bus, sharing its device end.
class SimCia402Drives {
 public:
  static constexpr std::size_t kMaxDrives = 8;
  using PositionSource = SimCia402Drive::PositionSource;

  explicit SimCia402Drives(CanBus& bus) noexcept : bus_(&bus) {}

  /// Start-up. False when full or the node is already present.
  bool add(const SimDriveConfig& config) noexcept;
  /// Start-up: let a plant provide actual positions (called at each SYNC of an enabled drive
  /// with its index, the target applied and the time); empty = built-in lag model.
  void set_position_source(PositionSource source) { source_ = std::move(source); }

  /// Handle every pending frame, then heartbeats and pending injections, at time `now` (s).
  void step(double now) noexcept;

  std::size_t size() const noexcept { return count_; }
  SimCia402Drive& drive(std::size_t i) noexcept { return drives_[i]; }
  const SimCia402Drive& drive(std::size_t i) const noexcept { return drives_[i]; }

 private:
  CanBus* bus_;
  std::array<SimCia402Drive, kMaxDrives> drives_{};
  std::size_t count_ = 0;
  PositionSource source_;
};

}  // namespace coweld::sim
