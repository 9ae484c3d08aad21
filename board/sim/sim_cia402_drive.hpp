#pragma once
// Simulated CiA 402 servo drives on the device end of a CAN bus (in-process or UDP): the other
// side of firmware/fieldbus/canopen_master. Each drive is a strict CiA 301 / 402 device that
// powers on in a generic FACTORY state and must be configured by its master (the list
// common/fieldbus/drive_setup.hpp's default_drive_setup() produces) before it can weld.
//
// Object dictionary (board/sim/sim_object_dictionary.hpp), factory values:
//   0x1000 0x00020192 (servo, CiA 402)  0x1001 ro error register   0x1003 error history (sub0
//   rw: only 0, clears; subs 1-4 newest first, additional info (error register) << 16 | code)
//   0x1006 0 us   0x1008 "coweld sim servo"   0x1016:1 0 (no consumer)   0x1017 config
//   heartbeat_period (default 0: silent)   0x1018 config identity (serial 0 = node id)
//   0x1400/0x1800 sub1 0x200/0x180 + node (valid), sub2 255   0x1600/0x1A00 one entry,
//   0x60400010 / 0x60410010 (predefined connection set)   0x2000 wo u32 vendor: "emit EMCY"
//   (bits 0-15 code, 16-23 error register)   0x603F 0   0x6007 1 (fault)   0x6040 0
//   0x605A 2 (ramp 0x6085, then Switch on disabled)   0x605B 0   0x605C 1   0x6060 0
//   0x6065 config following_window (default 5000 counts; 0xFFFFFFFF = check off)   0x6066 0 ms
//   0x607A 0   0x607D 0 / 0 (min >= max: no limits)   0x6084 = 0x6085 = 2 * counts_per_rev
//   counts/s^2 (about 12.6 rad/s^2 at the joint)   0x608F counts_per_rev inc / 1 rev (ro)
//   0x6091 1 / 1   0x6092 counts_per_rev / 1 (position unit = encoder count; the factor group is
//   reported and stored, never applied)   0x60C2 0 / 0 (index -6..0)   0x6502 0xA1 (PP, homing,
//   CSP; in PP and homing an enabled drive holds its position).
// SDO server (expedited 1/2/4 bytes, segmented upload of 0x1008; a segmented download is
// refused 0x05040001), in pre-operational and operational only. PDO rules of CiA 301:
// mapping writable only with the COB-ID invalid, in pre-operational, entries only while sub0
// is 0 (else 0x08000022); a non-zero sub0 checks the entries (mappable: 0x6040, 0x607A in
// RPDO1; 0x6041, 0x6064 in TPDO1; 0x06040041) and <= 64 bits (0x06040042). Transmission
// types: RPDO 0-240 apply at the next SYNC, 254/255 at once; TPDO 0 at SYNC when changed,
// 1-240 every n-th SYNC, 254/255 on change (checked each step) and on entering Operational;
// others 0x06090030. A short RPDO is ignored (EMCY 0x8210 once per run of them), a long one
// uses its first bytes (EMCY 0x8220 once per mapping).
// NMT: boot-up at power-on, reset node (whole dictionary to factory, power state to Switch on
// disabled, the position stays) and reset communication (0x1000-0x1FFF only). Heartbeat
// producer 0x1017; consumer 0x1016:1 (monitoring from the first heartbeat; on a timeout EMCY
// 0x8130, error register bit 4, and in Operation enabled the 0x6007 reaction).
// CiA 402: the power state machine driven by 0x6040 (RPDO or SDO); quick stop 0x605A 0 / 1 / 2 /
// 5 / 6, disable operation 0x605C and shutdown 0x605B 0 / 1 with ramps that decelerate from
// the last commanded velocity (target_k - target_k-1) / T_ip at 0x6084 / 0x6085 (0 = at once),
// stepping every T_ip (0x60C2) on the drive's own clock; CSP needs 0x60C2 != 0 to enable (else
// EMCY 0x6320, stays Switched on); following error bit 13 (|target - actual| > 0x6065 for >=
// 0x6066 ms); software limits 0x607D clamp targets (bit 11). Faults: 0x603F and 0x1003.
// Motion: the actual position jumps to the target (lag time constant 0) or closes the gap by
// 1 - exp(-dt/tau); a position source hook (e.g. the cell plant) can supply it.
// Fault injection: frame drops (seeded), an EMCY on demand (optionally entering Fault),
// heartbeat silence, a frozen axis, power cycles, and a misbehaving kind (SimDriveFaultKind).
// step() is allocation-free; configuration (add, set_position_source) is start-up work.

#include "board/can_bus.hpp"
#include "board/sim/sim_object_dictionary.hpp"
#include "common/fieldbus/cia402.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <random>
#include <string_view>

namespace coweld::sim {

inline constexpr std::uint32_t kSimDriveDeviceType = 0x00020192;  // 0x1000: servo drive, CiA 402
inline constexpr std::uint32_t kSimDriveVendor = 0x000C0E1D;
inline constexpr std::uint32_t kSimDriveProduct = 0x00000402;
inline constexpr std::uint32_t kSimDriveRevision = 0x00010000;
inline constexpr const char* kSimDriveName = "coweld sim servo";  // 0x1008
inline constexpr std::uint16_t kObjSimEmitEmcy = 0x2000;          // vendor, write-only
inline constexpr std::uint16_t kEmcyParameterError = 0x6320;      // CSP enable without 0x60C2
inline constexpr std::uint16_t kEmcyPdoLength = 0x8210;           // RPDO shorter than its mapping
inline constexpr std::uint16_t kEmcyPdoLengthExceeded = 0x8220;   // RPDO longer than its mapping
inline constexpr std::uint32_t kAbortCannotStore = 0x08000020;    // SimDriveFaultKind::kAbortWrites

/// A drive that misbehaves in one way, for the master's checks.
enum class SimDriveFaultKind : std::uint8_t {
  kNone,
  kWrongIdentity,  // 0x1018:2 reports product + 1
  kAbortWrites,    // every SDO download aborted with 0x08000020
  kNoBootup,       // never sends its boot-up message, otherwise works
  kNoCsp,          // 0x6502 without bit 7: 0x6060 = 8 refused
};
const char* to_string(SimDriveFaultKind k) noexcept;  // "none", "wrong-identity", ...
/// From "none", "wrong-identity", "abort-writes", "no-bootup", "no-csp"; false otherwise.
bool parse_sim_drive_fault(std::string_view name, SimDriveFaultKind& out) noexcept;

struct SimDriveConfig {
  std::uint8_t node = 1;
  std::int32_t initial_counts = 0;
  double lag_time_constant = 0.0;         // s; 0 = actual = target at each SYNC
  double heartbeat_period = 0.0;          // s: factory 0x1017 (whole ms); 0 = none until written
  std::uint32_t following_window = 5000;  // counts: factory 0x6065
  double drop_fraction = 0.0;             // of received and of sent frames, 0..1
  std::uint32_t seed = 1;
  std::uint32_t vendor = kSimDriveVendor;  // 0x1018:1
  std::uint32_t product = kSimDriveProduct;
  std::uint32_t revision = kSimDriveRevision;
  std::uint32_t serial = 0;                 // 0 = the node id
  std::uint32_t counts_per_rev = 1u << 20;  // encoder counts per joint revolution (0x608F, 0x6092)
  SimDriveFaultKind fault = SimDriveFaultKind::kNone;
};

class SimCia402Drive {
 public:
  using PositionSource = std::function<std::int32_t(std::size_t axis, std::int32_t target, double now)>;

  SimCia402Drive() noexcept : SimCia402Drive(SimDriveConfig{}) {}
  explicit SimCia402Drive(const SimDriveConfig& config) noexcept;

  // ---- fault injection (take effect at the next step) ----
  void set_drop_fraction(double p) noexcept { config_.drop_fraction = p; }
  /// Send EMCY (code, error register); with enter_fault the drive goes Fault reaction active
  /// -> Fault (0x603F = code) and stays there until a fault reset.
  void inject_emcy(std::uint16_t code, std::uint8_t error_register, bool enter_fault = true) noexcept;
  void stop_heartbeat(bool stopped) noexcept { heartbeat_stopped_ = stopped; }
  /// The actual position stops following the target (a blocked axis).
  void freeze(bool frozen) noexcept { frozen_ = frozen; }
  /// The position the drive reports (0x6064, TPDO1) is `counts` off the axis's real one (an
  /// encoder that slipped or lost its homing); the axis itself moves as before.
  void offset_encoder(std::int32_t counts) noexcept { encoder_offset_ = counts; }
  /// Power off and on: as reset node, but Not ready to switch on first; an enabled drive drops
  /// torque (the position stays: absolute encoder). The boot-up message goes at the next step.
  void power_cycle(double now) noexcept;

  // ---- observation ----
  std::uint8_t node() const noexcept { return config_.node; }
  const SimDriveConfig& config() const noexcept { return config_; }
  cia402::PowerState state() const noexcept { return state_; }
  cia402::NmtState nmt() const noexcept { return nmt_; }
  cia402::Mode mode() const noexcept { return mode_; }  // the accepted 0x6060 (= 0x6061)
  std::uint16_t statusword() const noexcept;
  std::int32_t actual() const noexcept { return actual_; }
  std::int32_t target() const noexcept { return target_; }  // applied at the last SYNC / ramp step
  /// Target and actual the moment Operation enabled was last entered.
  std::int32_t target_at_enable() const noexcept { return target_at_enable_; }
  std::int32_t actual_at_enable() const noexcept { return actual_at_enable_; }
  int enable_count() const noexcept { return enable_count_; }
  std::uint64_t dropped_rx() const noexcept { return dropped_rx_; }
  std::uint64_t dropped_tx() const noexcept { return dropped_tx_; }
  std::uint64_t syncs() const noexcept { return syncs_; }
  const SimObjectDictionary& dictionary() const noexcept { return od_; }
  std::uint16_t error_code() const noexcept { return static_cast<std::uint16_t>(od_.get(0x603F, 0)); }
  std::uint8_t error_register() const noexcept;
  /// The heartbeat consumer (0x1016:1) timed out; latched until the next heartbeat or a reset.
  bool consumer_timed_out() const noexcept { return consumer_timed_out_; }
  bool ramping() const noexcept { return ramping_; }
  /// The last ramp (quick stop, disable operation, shutdown): its initial velocity
  /// (counts/s, signed) and the distance it took to stop (counts).
  double last_ramp_velocity() const noexcept { return last_ramp_velocity_; }
  std::int32_t last_ramp_distance() const noexcept { return last_ramp_distance_; }

 private:
  friend class SimCia402Drives;

  // The step's context (set by SimCia402Drives before every call into the drive).
  void bind(CanBus* bus, const PositionSource* source, std::size_t index, double now) noexcept {
    bus_ = bus;
    source_ = source;
    index_ = index;
    now_ = now;
  }
  void build_dictionary() noexcept;
  void power_on() noexcept;
  void reset_application() noexcept;
  void reset_communication() noexcept;
  void tick() noexcept;
  void on_frame(const CanFrame& f) noexcept;
  void on_nmt(const CanFrame& f) noexcept;
  void on_sdo(const CanFrame& f) noexcept;
  void on_rpdo(const CanFrame& f) noexcept;
  void on_sync() noexcept;
  std::uint32_t sdo_download(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                             std::uint8_t size) noexcept;
  std::uint32_t write_pdo_comm(std::uint16_t index, std::uint8_t sub, std::uint32_t value, bool rpdo) noexcept;
  std::uint32_t write_pdo_map(std::uint16_t index, std::uint8_t sub, std::uint32_t value, bool rpdo) noexcept;
  void sdo_upload(std::uint16_t index, std::uint8_t sub) noexcept;
  void sdo_segment(bool toggle) noexcept;
  void apply_rpdo(const std::uint8_t* data) noexcept;
  void apply_controlword(std::uint16_t cw) noexcept;
  void quick_stop() noexcept;
  void start_ramp(std::uint32_t deceleration, cia402::PowerState then) noexcept;
  void step_ramp(double t) noexcept;
  void end_ramp() noexcept;
  void follow(double t) noexcept;
  void enter(cia402::PowerState s) noexcept;
  void raise_fault(std::uint16_t code, std::uint8_t error_register) noexcept;
  void emit_emcy(std::uint16_t code, std::uint8_t error_register) noexcept;
  void publish() noexcept;
  std::uint8_t tpdo_build(std::uint8_t* out) noexcept;
  void tpdo_send(const std::uint8_t* data, std::uint8_t n) noexcept;
  void consumer_check() noexcept;
  std::int32_t clamp_target(std::int32_t t) noexcept;
  double interpolation_period() const noexcept;  // s, 0x60C2
  bool torque_on() const noexcept;
  bool drop() noexcept;
  void send(const CanFrame& f) noexcept;

  SimDriveConfig config_{};
  SimObjectDictionary od_{};
  CanBus* bus_ = nullptr;
  const PositionSource* source_ = nullptr;
  std::size_t index_ = 0;
  double now_ = 0;

  cia402::NmtState nmt_ = cia402::NmtState::kBootUp;
  cia402::PowerState state_ = cia402::PowerState::kNotReadyToSwitchOn;
  cia402::Mode mode_ = cia402::Mode::kNone;
  bool powered_ = false;
  std::uint16_t last_cw_ = 0;
  bool enable_refused_ = false;  // EMCY 0x6320 sent for this run of enable commands
  std::int32_t target_ = 0;
  std::int32_t prev_target_ = 0;  // the target of the SYNC before: the commanded velocity
  std::int32_t actual_ = 0;
  std::int32_t target_at_enable_ = 0;
  std::int32_t actual_at_enable_ = 0;
  int enable_count_ = 0;
  double last_follow_ = -1;
  bool following_error_ = false;
  double following_since_ = -1;  // s, when |target - actual| first exceeded 0x6065; -1 = within
  bool limit_active_ = false;
  bool heartbeat_stopped_ = false;
  bool frozen_ = false;
  std::int32_t encoder_offset_ = 0;
  std::uint8_t fault_register_ = 0;  // error register of the present fault (0x1001)
  bool emcy_due_ = false;
  cia402::Emcy emcy_{};
  double next_heartbeat_ = 0;

  // Heartbeat consumer (0x1016:1).
  bool consumer_seen_ = false;
  double consumer_last_ = 0;
  bool consumer_timed_out_ = false;

  // SDO segmented upload.
  bool upload_active_ = false;
  std::uint16_t upload_index_ = 0;
  std::uint8_t upload_sub_ = 0;
  std::size_t upload_offset_ = 0;
  bool upload_toggle_ = false;

  // PDOs.
  bool rpdo_pending_ = false;  // a synchronous RPDO waiting for SYNC
  std::array<std::uint8_t, 8> rpdo_data_{};
  bool rpdo_short_reported_ = false;
  bool rpdo_long_reported_ = false;
  std::array<std::uint8_t, 8> tpdo_last_{};
  std::uint8_t tpdo_last_size_ = 0;
  bool tpdo_sent_ = false;   // tpdo_last_ holds what was sent
  bool tpdo_force_ = false;  // event-driven TPDO due on entering Operational
  std::uint32_t tpdo_syncs_ = 0;

  // Ramps (quick stop, disable operation, shutdown).
  bool ramping_ = false;
  bool holding_ = false;  // Quick stop active after a 5 / 6 ramp
  cia402::PowerState ramp_then_ = cia402::PowerState::kSwitchOnDisabled;
  double ramp_position_ = 0;
  double ramp_velocity_ = 0;
  double ramp_deceleration_ = 0;
  double ramp_period_ = 0;
  double ramp_next_ = 0;
  std::int32_t ramp_start_ = 0;
  double last_ramp_velocity_ = 0;
  std::int32_t last_ramp_distance_ = 0;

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

  /// Start-up. False when full, the node is not 1..127 or is already present.
  bool add(const SimDriveConfig& config) noexcept;
  /// Start-up: let a plant provide actual positions (called whenever an enabled drive's
  /// target moves: at each SYNC in CSP and at each ramp step, with its index, the target and
  /// the time); empty = built-in lag model.
  void set_position_source(PositionSource source) { source_ = std::move(source); }

  /// Power on drives that are off (boot-up), send pending injections, handle every pending
  /// frame, then each drive's own clock (ramps, heartbeats, consumer, event TPDOs), at `now` (s).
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
