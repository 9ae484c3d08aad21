#include "board/sim/sim_cia402_drive.hpp"

#include <cmath>
#include <cstdlib>

namespace coweld::sim {

using cia402::Command;
using cia402::NmtState;
using cia402::PowerState;

SimCia402Drive::SimCia402Drive(const SimDriveConfig& config) noexcept
    : config_(config),
      rpdo_target_(config.initial_counts),
      target_(config.initial_counts),
      actual_(config.initial_counts),
      rng_(config.seed) {}

void SimCia402Drive::inject_emcy(std::uint16_t code, std::uint8_t error_register, bool enter_fault) noexcept {
  emcy_ = {code, error_register};
  emcy_due_ = true;
  if (enter_fault) {
    fault_latched_ = true;
    enter(PowerState::kFaultReactionActive);
  }
}

std::uint16_t SimCia402Drive::statusword() const noexcept {
  std::uint16_t sw = cia402::statusword_bits(state_) | cia402::kSwRemote;
  if (state_ == PowerState::kOperationEnabled && mode_ == cia402::Mode::kCyclicSyncPosition) {
    sw |= cia402::kSwCspFollowsCommand;
    if (following_error_) sw |= cia402::kSwCspFollowingError;
  }
  return sw;
}

bool SimCia402Drive::drop() noexcept {
  if (config_.drop_fraction <= 0) return false;
  return std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < config_.drop_fraction;
}

void SimCia402Drive::send(const CanFrame& f, CanBus& bus) noexcept {
  if (drop()) {
    ++dropped_tx_;
    return;
  }
  bus.send(f);  // a full ring loses the frame, as a real bus under overload would
}

void SimCia402Drive::enter(PowerState s) noexcept {
  if (s == PowerState::kOperationEnabled && state_ != PowerState::kOperationEnabled) {
    target_ = rpdo_target_;
    target_at_enable_ = rpdo_target_;
    actual_at_enable_ = actual_;
    ++enable_count_;
  }
  if (s != PowerState::kOperationEnabled) following_error_ = false;
  state_ = s;
}

void SimCia402Drive::power_on(double now, CanBus& bus) noexcept {
  powered_ = true;
  mode_ = cia402::Mode::kNone;
  state_ = PowerState::kNotReadyToSwitchOn;
  send(cia402::make_heartbeat(config_.node, NmtState::kBootUp), bus);
  nmt_ = NmtState::kPreOperational;
  next_heartbeat_ = now + config_.heartbeat_period;
  last_sync_ = -1;
}

void SimCia402Drive::tick(double now, CanBus& bus) noexcept {
  if (state_ == PowerState::kNotReadyToSwitchOn) enter(PowerState::kSwitchOnDisabled);  // self test done
  if (state_ == PowerState::kFaultReactionActive) enter(PowerState::kFault);  // brake applied
  if (config_.heartbeat_period > 0 && now >= next_heartbeat_) {
    if (!heartbeat_stopped_) send(cia402::make_heartbeat(config_.node, nmt_), bus);
    next_heartbeat_ += config_.heartbeat_period;
    if (next_heartbeat_ <= now) next_heartbeat_ = now + config_.heartbeat_period;
  }
}

void SimCia402Drive::on_frame(const CanFrame& f, double now, CanBus& bus, std::size_t index,
                              const PositionSource& source) noexcept {
  if (f.error) return;
  const cia402::CobId cob = cia402::classify_cob(f.id);
  const bool mine = cob.node == config_.node;
  const bool relevant = cob.kind == cia402::CobKind::kNmt || cob.kind == cia402::CobKind::kSync ||
                        (mine && (cob.kind == cia402::CobKind::kRpdo1 || cob.kind == cia402::CobKind::kSdoRx));
  if (!relevant) return;
  if (drop()) {
    ++dropped_rx_;
    return;
  }
  switch (cob.kind) {
    case cia402::CobKind::kNmt: on_nmt(f, now, bus); break;
    case cia402::CobKind::kSdoRx:
      if (nmt_ == NmtState::kPreOperational || nmt_ == NmtState::kOperational) on_sdo(f, bus);
      break;
    case cia402::CobKind::kRpdo1:
      if (nmt_ == NmtState::kOperational) on_rpdo(f);
      break;
    case cia402::CobKind::kSync:
      if (nmt_ == NmtState::kOperational) on_sync(now, bus, index, source);
      break;
    default: break;
  }
}

void SimCia402Drive::on_nmt(const CanFrame& f, double now, CanBus& bus) noexcept {
  if (f.dlc != 2 || (f.data[1] != 0 && f.data[1] != config_.node)) return;
  switch (static_cast<cia402::NmtCommand>(f.data[0])) {
    case cia402::NmtCommand::kStart: nmt_ = NmtState::kOperational; break;
    case cia402::NmtCommand::kStop: nmt_ = NmtState::kStopped; break;
    case cia402::NmtCommand::kEnterPreOperational: nmt_ = NmtState::kPreOperational; break;
    case cia402::NmtCommand::kResetNode: power_on(now, bus); break;  // the motor stays where it is
    case cia402::NmtCommand::kResetCommunication:
      send(cia402::make_heartbeat(config_.node, NmtState::kBootUp), bus);
      nmt_ = NmtState::kPreOperational;
      break;
  }
}

void SimCia402Drive::on_sdo(const CanFrame& f, CanBus& bus) noexcept {
  if (f.dlc != 8) return;
  const std::uint16_t index = cia402::load_le16(&f.data[1]);
  const std::uint8_t sub = f.data[3];
  const bool expedited_download = (f.data[0] & 0xE3) == 0x23;  // ccs 1, e = 1, s = 1
  if (!expedited_download) {
    send(cia402::make_sdo_abort(config_.node, index, sub, 0x05040001), bus);  // bad command
    return;
  }
  if (index != cia402::kObjModesOfOperation || sub != 0) {
    send(cia402::make_sdo_abort(config_.node, index, sub, cia402::kSdoAbortNoObject), bus);
    return;
  }
  const auto value = static_cast<std::int8_t>(f.data[4]);
  switch (value) {
    case 1: case 3: case 4: case 6: case 7: case 8: case 9: case 10:
      mode_ = static_cast<cia402::Mode>(value);
      send(cia402::make_sdo_download_ack(config_.node, index, sub), bus);
      return;
    default:
      send(cia402::make_sdo_abort(config_.node, index, sub, cia402::kSdoAbortValueRange), bus);
      return;
  }
}

void SimCia402Drive::on_rpdo(const CanFrame& f) noexcept {
  const auto pdo = cia402::parse_rpdo1(f);
  if (!pdo) return;
  rpdo_target_ = pdo->target;
  apply_controlword(pdo->controlword);
}

void SimCia402Drive::apply_controlword(std::uint16_t cw) noexcept {
  const bool reset_edge = (cw & cia402::kCwFaultReset) && !(last_cw_ & cia402::kCwFaultReset);
  last_cw_ = cw;
  const Command c = cia402::decode_controlword(cw);
  switch (state_) {
    case PowerState::kSwitchOnDisabled:
      if (c == Command::kShutdown) enter(PowerState::kReadyToSwitchOn);
      break;
    case PowerState::kReadyToSwitchOn:
      if (c == Command::kSwitchOn || c == Command::kEnableOperation) enter(PowerState::kSwitchedOn);
      else if (c == Command::kDisableVoltage || c == Command::kQuickStop) enter(PowerState::kSwitchOnDisabled);
      break;
    case PowerState::kSwitchedOn:
      if (c == Command::kEnableOperation) enter(PowerState::kOperationEnabled);
      else if (c == Command::kShutdown) enter(PowerState::kReadyToSwitchOn);
      else if (c == Command::kDisableVoltage || c == Command::kQuickStop) enter(PowerState::kSwitchOnDisabled);
      break;
    case PowerState::kOperationEnabled:
      if (c == Command::kSwitchOn) enter(PowerState::kSwitchedOn);  // disable operation
      else if (c == Command::kShutdown) enter(PowerState::kReadyToSwitchOn);
      else if (c == Command::kDisableVoltage) enter(PowerState::kSwitchOnDisabled);
      else if (c == Command::kQuickStop) enter(PowerState::kQuickStopActive);
      break;
    case PowerState::kQuickStopActive:
      if (c == Command::kDisableVoltage) enter(PowerState::kSwitchOnDisabled);
      else if (c == Command::kEnableOperation) enter(PowerState::kOperationEnabled);
      break;
    case PowerState::kFault:
      if (reset_edge) {
        fault_latched_ = false;
        enter(PowerState::kSwitchOnDisabled);
      }
      break;
    default: break;  // not ready, fault reaction: the drive moves on by itself
  }
}

void SimCia402Drive::on_sync(double now, CanBus& bus, std::size_t index, const PositionSource& source) noexcept {
  ++syncs_;
  const double dt = last_sync_ < 0 ? 0.0 : now - last_sync_;
  last_sync_ = now;
  const bool csp = state_ == PowerState::kOperationEnabled && mode_ == cia402::Mode::kCyclicSyncPosition;
  if (csp) {
    target_ = rpdo_target_;
    if (!frozen_) {
      if (source) {
        actual_ = source(index, target_, now);
      } else if (config_.lag_time_constant <= 0) {
        actual_ = target_;
      } else {
        const double alpha = 1.0 - std::exp(-dt / config_.lag_time_constant);
        const double gap = static_cast<double>(target_) - actual_;
        actual_ = static_cast<std::int32_t>(actual_ + std::llround(alpha * gap));
      }
    }
    following_error_ = std::llabs(static_cast<long long>(target_) - actual_) > config_.following_window;
  }
  send(cia402::make_tpdo1(config_.node, {statusword(), actual_}), bus);
}

bool SimCia402Drives::add(const SimDriveConfig& config) noexcept {
  if (count_ == kMaxDrives || !cia402::valid_node(config.node)) return false;
  for (std::size_t i = 0; i < count_; ++i)
    if (drives_[i].node() == config.node) return false;
  drives_[count_++] = SimCia402Drive(config);
  return true;
}

void SimCia402Drives::step(double now) noexcept {
  for (std::size_t i = 0; i < count_; ++i) {
    SimCia402Drive& d = drives_[i];
    if (!d.powered_) d.power_on(now, *bus_);
    if (d.emcy_due_) {  // before the TPDOs: a real drive reports the fault as it happens
      d.emcy_due_ = false;
      d.send(cia402::make_emcy(d.node(), d.emcy_), *bus_);
    }
  }
  CanFrame f;
  for (int n = 0; n < 1024 && bus_->receive(f) == CanStatus::kOk; ++n)
    for (std::size_t i = 0; i < count_; ++i) drives_[i].on_frame(f, now, *bus_, i, source_);
  for (std::size_t i = 0; i < count_; ++i) drives_[i].tick(now, *bus_);
}

}  // namespace coweld::sim
