#pragma once
// A simulated CANopen CiA 401 digital I/O module on the device end of a CAN bus: the other side
// of firmware/fieldbus/cia401_io. It has
//  - an NMT slave: boot-up message at power-on and after reset node / reset communication,
//    pre-operational -> operational on "start remote node", stopped, pre-operational;
//  - a heartbeat producer at 0x1017 (ms, written by SDO; 0 = off, the usual default);
//  - an SDO server for expedited downloads of 0x1017, 0x1800:05 (TPDO1 event timer, ms),
//    0x1400:05 (RPDO1 deadline, ms: the communication-error reaction below), 0x1029:01,
//    0x6206:1..8 (error mode per output byte) and 0x6207:1..8 (error value); anything else
//    is aborted (no object), as is any object a test refuses;
//  - RPDO1 (operational): the output bytes (0x6200), exactly output_bytes long (others are
//    ignored with an EMCY 0x8210, as a module with a fixed mapping does);
//  - TPDO1 (operational): the input bytes (0x6000) on every change and on the event timer;
//  - communication-error reaction: when no RPDO1 arrives for rpdo_timeout (0 = off, the
//    module's own watchdog) or the node leaves operational by a lost master, every output
//    whose error-mode bit is 1 takes its error value (CiA 401 0x6206 / 0x6207), the others
//    hold; the defaults are mode 0xFF and value 0 (everything off).
// Fault injection: silence (neither sends nor hears), heartbeat off, TPDO off, a spontaneous
// reboot (boot-up, defaults again), refused SDO objects, inputs set by the test.
// step() is allocation-free.

#include "board/can_bus.hpp"
#include "common/fieldbus/cia402.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

namespace coweld::sim {

struct SimCia401Config {
  std::uint8_t node = 32;
  std::uint8_t output_bytes = 2;
  std::uint8_t input_bytes = 2;
  std::uint16_t heartbeat_ms = 0;    // 0x1017 at power-on
  std::uint16_t event_timer_ms = 0;  // 0x1800:05 at power-on
  double rpdo_timeout = 0.0;         // s without RPDO1 before the error reaction; 0 = off
};

class SimCia401Node {
 public:
  static constexpr std::size_t kMaxRefused = 4;

  SimCia401Node(const SimCia401Config& config, CanBus& bus) noexcept;

  /// Handle every pending frame, then the timers, at time `now` (s). The first call powers on.
  void step(double now) noexcept;

  // ---- test hooks ----
  void set_input(int bit, bool level) noexcept;
  void set_inputs(std::uint64_t image) noexcept { inputs_ = image; }
  /// Neither send nor receive (a cut cable, a dead module). Frames sent meanwhile are lost.
  void set_silent(bool silent) noexcept { silent_ = silent; }
  void stop_heartbeat(bool stopped) noexcept { heartbeat_stopped_ = stopped; }
  void stop_tpdo(bool stopped) noexcept { tpdo_stopped_ = stopped; }
  /// Power-cycle now: outputs off, object dictionary defaults, boot-up message.
  void reboot(double now) noexcept { power_on(now); }
  /// SDO writes to `index` are aborted (a module without that object).
  void refuse_object(std::uint16_t index) noexcept;
  /// The communication-error reaction right now (as if the module's watchdog had fired).
  void comm_error() noexcept;

  // ---- observation ----
  cia402::NmtState nmt() const noexcept { return nmt_; }
  std::uint64_t outputs() const noexcept { return outputs_; }
  bool output(int bit) const noexcept { return ((outputs_ >> bit) & 1u) != 0; }
  std::uint64_t inputs() const noexcept { return inputs_; }
  std::uint16_t heartbeat_ms() const noexcept { return heartbeat_ms_; }
  std::uint16_t event_timer_ms() const noexcept { return event_timer_ms_; }
  std::uint16_t rpdo_deadline_ms() const noexcept { return rpdo_deadline_ms_; }
  std::uint8_t error_mode(int byte) const noexcept { return error_mode_[static_cast<std::size_t>(byte)]; }
  std::uint8_t error_value(int byte) const noexcept { return error_value_[static_cast<std::size_t>(byte)]; }
  bool in_error() const noexcept { return in_error_; }
  std::uint64_t rpdos() const noexcept { return rpdos_; }
  std::uint64_t tpdos() const noexcept { return tpdos_; }
  std::uint64_t nmt_starts() const noexcept { return nmt_starts_; }
  std::uint64_t sdo_writes() const noexcept { return sdo_writes_; }

 private:
  void power_on(double now) noexcept;
  void on_frame(const CanFrame& f, double now) noexcept;
  void on_sdo(const CanFrame& f) noexcept;
  void send(const CanFrame& f) noexcept;
  void send_tpdo(double now) noexcept;

  SimCia401Config config_{};
  CanBus* bus_;
  bool powered_ = false;
  cia402::NmtState nmt_ = cia402::NmtState::kBootUp;
  std::uint64_t outputs_ = 0;
  std::uint64_t inputs_ = 0;
  std::uint64_t last_sent_inputs_ = 0;
  bool tpdo_sent_ = false;
  std::uint16_t heartbeat_ms_ = 0;
  std::uint16_t event_timer_ms_ = 0;
  std::array<std::uint8_t, 8> error_mode_{};
  std::array<std::uint8_t, 8> error_value_{};
  std::array<std::uint16_t, kMaxRefused> refused_{};
  std::size_t refused_count_ = 0;
  std::uint16_t rpdo_deadline_ms_ = 0;  // 0x1400:05 as written (0: the power-on rpdo_timeout)
  bool in_error_ = false;
  bool silent_ = false;
  bool heartbeat_stopped_ = false;
  bool tpdo_stopped_ = false;
  double next_heartbeat_ = 0;
  double last_tpdo_ = 0;
  double last_rpdo_ = 0;
  std::uint64_t rpdos_ = 0;
  std::uint64_t tpdos_ = 0;
  std::uint64_t nmt_starts_ = 0;
  std::uint64_t sdo_writes_ = 0;
};

}  // namespace coweld::sim
