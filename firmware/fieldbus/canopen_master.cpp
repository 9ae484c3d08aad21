#include "firmware/fieldbus/canopen_master.hpp"

#include <cmath>
#include <limits>

namespace coweld::fw {

using cia402::NmtState;
using cia402::PowerState;

namespace {
constexpr int kMaxFramesPerCycle = 512;  // bound on the receive loop (2x a full ring)
}  // namespace

const char* to_string(CanopenStatus s) noexcept {
  switch (s) {
    case CanopenStatus::kOk: return "ok";
    case CanopenStatus::kInvalidConfig: return "invalid configuration";
    case CanopenStatus::kNotConfigured: return "not configured";
    case CanopenStatus::kWrongSize: return "wrong number of targets";
    case CanopenStatus::kNotFinite: return "target not finite";
    case CanopenStatus::kStepTooLarge: return "target step too large";
    case CanopenStatus::kBusFull: return "CAN transmit queue full";
    case CanopenStatus::kBusError: return "CAN bus error";
  }
  return "unknown";
}

const char* to_string(CanopenFaultKind k) noexcept {
  switch (k) {
    case CanopenFaultKind::kNone: return "none";
    case CanopenFaultKind::kHeartbeatTimeout: return "heartbeat timeout";
    case CanopenFaultKind::kPdoTimeout: return "TPDO timeout (lost frames)";
    case CanopenFaultKind::kEmergency: return "emergency message";
    case CanopenFaultKind::kFollowingError: return "following error";
    case CanopenFaultKind::kDriveFault: return "drive fault";
    case CanopenFaultKind::kUnexpectedBoot: return "unexpected boot-up";
    case CanopenFaultKind::kSdoAbort: return "SDO abort";
    case CanopenFaultKind::kSdoTimeout: return "SDO timeout";
    case CanopenFaultKind::kStartTimeout: return "start timeout";
    case CanopenFaultKind::kTransitionTimeout: return "power-state transition timeout";
    case CanopenFaultKind::kTargetStep: return "target step too large";
    case CanopenFaultKind::kBusOff: return "bus off";
  }
  return "unknown";
}

const char* to_string(CanopenPhase p) noexcept {
  switch (p) {
    case CanopenPhase::kUnconfigured: return "unconfigured";
    case CanopenPhase::kIdle: return "idle";
    case CanopenPhase::kConfiguring: return "configuring";
    case CanopenPhase::kStarting: return "starting";
    case CanopenPhase::kOperational: return "operational";
    case CanopenPhase::kStopped: return "stopped";
  }
  return "unknown";
}

CanopenStatus CanopenMaster::configure(const CanopenMasterConfig& config, CanBus& bus) noexcept {
  phase_ = CanopenPhase::kUnconfigured;
  if (config.axis_count == 0 || config.axis_count > kCanopenMaxAxes) return CanopenStatus::kInvalidConfig;
  if (config.max_missed_tpdo < 0 || config.sdo_attempts < 1 || !(config.max_target_step >= 0) ||
      !(config.sdo_timeout > 0) || !(config.nmt_retry > 0) || !(config.start_timeout > 0) ||
      !(config.transition_timeout > 0))
    return CanopenStatus::kInvalidConfig;
  std::array<std::int8_t, 128> index{};
  index.fill(-1);
  for (std::size_t i = 0; i < config.axis_count; ++i) {
    const CanopenAxisConfig& a = config.axes[i];
    if (!cia402::valid_node(a.node) || index[a.node] >= 0) return CanopenStatus::kInvalidConfig;
    if (!std::isfinite(a.counts_per_rad) || a.counts_per_rad == 0) return CanopenStatus::kInvalidConfig;
    if (!(a.heartbeat_timeout >= 0)) return CanopenStatus::kInvalidConfig;
    index[a.node] = static_cast<std::int8_t>(i);
  }
  config_ = config;
  bus_ = &bus;
  count_ = config.axis_count;
  node_index_ = index;
  axes_ = {};
  links_ = {};
  for (std::size_t i = 0; i < count_; ++i) axes_[i].node = config.axes[i].node;
  fault_ = {};
  fault_count_ = 0;
  request_ = DriveRequest::kDisabled;
  phase_ = CanopenPhase::kIdle;
  return CanopenStatus::kOk;
}

std::int32_t CanopenMaster::to_counts(std::size_t i, double q) const noexcept {
  const double c = std::round(q * config_.axes[i].counts_per_rad) + config_.axes[i].zero_counts;
  constexpr double lo = std::numeric_limits<std::int32_t>::min();
  constexpr double hi = std::numeric_limits<std::int32_t>::max();
  return static_cast<std::int32_t>(c < lo ? lo : (c > hi ? hi : c));
}

double CanopenMaster::to_rad(std::size_t i, std::int32_t counts) const noexcept {
  return (static_cast<double>(counts) - config_.axes[i].zero_counts) / config_.axes[i].counts_per_rad;
}

int CanopenMaster::index_of(std::uint8_t node) const noexcept {
  return node < node_index_.size() ? node_index_[node] : -1;
}

void CanopenMaster::start(double now) noexcept {
  if (phase_ == CanopenPhase::kUnconfigured) return;
  phase_ = CanopenPhase::kConfiguring;
  started_at_ = now;
  request_ = DriveRequest::kDisabled;
  sync_sent_ = false;
  for (std::size_t i = 0; i < count_; ++i) {
    CanopenAxisState& a = axes_[i];
    a.mode_set = false;
    a.tpdo_seen = false;
    a.missed = 0;
    a.last_heartbeat = now;  // the timeout runs from start()
    links_[i] = Link{};
    links_[i].power_since = now;
  }
}

void CanopenMaster::stop() noexcept {
  if (phase_ == CanopenPhase::kUnconfigured) return;
  nmt_broadcast_ = cia402::NmtCommand::kStop;
  nmt_broadcast_due_ = true;
  phase_ = CanopenPhase::kStopped;
  request_ = DriveRequest::kDisabled;
  sync_sent_ = false;
}

void CanopenMaster::reset(double now) noexcept {
  if (phase_ == CanopenPhase::kUnconfigured) return;
  start(now);
  nmt_broadcast_ = cia402::NmtCommand::kResetNode;
  nmt_broadcast_due_ = true;
}

void CanopenMaster::enable() noexcept {
  if (request_ != DriveRequest::kEnabled)
    for (std::size_t i = 0; i < count_; ++i) links_[i].power_since = now_;
  request_ = DriveRequest::kEnabled;
}

void CanopenMaster::fault_reset() noexcept {
  fault_ = {};
  request_ = DriveRequest::kDisabled;
  for (std::size_t i = 0; i < count_; ++i) {
    axes_[i].missed = 0;
    links_[i].reset_pending = true;
    links_[i].power_since = now_;
  }
}

void CanopenMaster::raise(CanopenFaultKind kind, std::uint8_t node, std::uint32_t code, std::uint8_t reg) noexcept {
  ++fault_count_;
  // The first fault is the cause and later ones consequences, except that a drive's EMCY,
  // which may arrive just after its Fault statusword, says more about the same fault.
  const bool upgrade = fault_.kind == CanopenFaultKind::kDriveFault && kind == CanopenFaultKind::kEmergency &&
                       fault_.node == node;
  if (faulted() && !upgrade) return;
  fault_ = CanopenFault{kind, node, code, reg, now_};
  if (request_ == DriveRequest::kEnabled) request_ = DriveRequest::kQuickStop;
}

void CanopenMaster::dispatch(const CanFrame& f) noexcept {
  if (f.error) {
    ++bus_errors_;
    if (f.id & kCanErrBusOff) raise(CanopenFaultKind::kBusOff, 0);
    return;
  }
  const cia402::CobId cob = cia402::classify_cob(f.id);
  const int i = index_of(cob.node);
  if (i < 0) return;  // another node's or a master-to-drive frame
  CanopenAxisState& a = axes_[static_cast<std::size_t>(i)];
  switch (cob.kind) {
    case cia402::CobKind::kTpdo1: {
      const auto pdo = cia402::parse_tpdo1(f);
      if (!pdo) return;
      a.statusword = pdo->statusword;
      a.actual_counts = pdo->actual;
      a.actual = to_rad(static_cast<std::size_t>(i), pdo->actual);
      a.tpdo_seen = true;
      a.fresh = true;
      return;
    }
    case cia402::CobKind::kHeartbeat: {
      const auto state = cia402::parse_heartbeat(f);
      if (!state) return;
      a.last_heartbeat = now_;
      a.nmt = *state;
      if (*state == NmtState::kBootUp &&
          (phase_ == CanopenPhase::kStarting || phase_ == CanopenPhase::kOperational))
        raise(CanopenFaultKind::kUnexpectedBoot, a.node);
      return;
    }
    case cia402::CobKind::kEmcy: {
      const auto emcy = cia402::parse_emcy(f);
      if (emcy && emcy->code != cia402::kEmcyNoError)
        raise(CanopenFaultKind::kEmergency, a.node, emcy->code, emcy->error_register);
      return;
    }
    case cia402::CobKind::kSdoTx: {
      const auto reply = cia402::parse_sdo_reply(f);
      if (!reply || reply->index != cia402::kObjModesOfOperation || reply->subindex != 0) return;
      if (reply->ok) {
        a.mode_set = true;
        links_[static_cast<std::size_t>(i)].sdo_due = false;
      } else {
        raise(CanopenFaultKind::kSdoAbort, a.node, reply->abort_code);
      }
      return;
    }
    default: return;
  }
}

void CanopenMaster::begin_cycle(double now) noexcept {
  if (phase_ == CanopenPhase::kUnconfigured) return;
  now_ = now;
  for (std::size_t i = 0; i < count_; ++i) axes_[i].fresh = false;
  CanFrame f;
  for (int n = 0; n < kMaxFramesPerCycle && bus_->receive(f) == CanStatus::kOk; ++n) dispatch(f);
  if (phase_ == CanopenPhase::kIdle || phase_ == CanopenPhase::kStopped) return;
  check_axes();
  step_bring_up();
  for (std::size_t i = 0; i < count_; ++i) step_power(i);
}

void CanopenMaster::check_axes() noexcept {
  const bool pdo_due = phase_ == CanopenPhase::kOperational && sync_sent_;
  for (std::size_t i = 0; i < count_; ++i) {
    CanopenAxisState& a = axes_[i];
    const double hb_timeout = config_.axes[i].heartbeat_timeout;
    if (hb_timeout > 0 && now_ - a.last_heartbeat > hb_timeout)
      raise(CanopenFaultKind::kHeartbeatTimeout, a.node);
    if (pdo_due) {
      if (a.fresh) {
        a.missed = 0;
      } else {
        ++a.missed;
        ++a.lost_tpdo;
        if (a.missed > static_cast<std::uint32_t>(config_.max_missed_tpdo))
          raise(CanopenFaultKind::kPdoTimeout, a.node, a.missed);
      }
    }
    if (!a.fresh) continue;
    const PowerState p = cia402::decode_statusword(a.statusword);
    if (p != a.power) {
      a.power = p;
      links_[i].power_since = now_;
    }
    if (p == PowerState::kOperationEnabled && a.mode_set && (a.statusword & cia402::kSwCspFollowingError))
      raise(CanopenFaultKind::kFollowingError, a.node, a.statusword);
    if ((p == PowerState::kFault || p == PowerState::kFaultReactionActive) && !links_[i].reset_pending)
      raise(CanopenFaultKind::kDriveFault, a.node, a.statusword);
  }
}

void CanopenMaster::step_bring_up() noexcept {
  if (phase_ == CanopenPhase::kConfiguring) {
    bool all_set = true;
    for (std::size_t i = 0; i < count_; ++i) {
      if (axes_[i].mode_set) continue;
      all_set = false;
      Link& l = links_[i];
      if (l.sdo_attempts == 0 || now_ - l.sdo_sent_at >= config_.sdo_timeout) {
        if (l.sdo_attempts >= config_.sdo_attempts) {
          raise(CanopenFaultKind::kSdoTimeout, axes_[i].node);
        } else {
          l.sdo_due = true;
        }
      }
    }
    if (!all_set) return;
    phase_ = CanopenPhase::kStarting;
    for (std::size_t i = 0; i < count_; ++i) links_[i].nmt_due = true;
    return;
  }
  if (phase_ == CanopenPhase::kStarting) {
    bool all_seen = true;
    for (std::size_t i = 0; i < count_; ++i) {
      if (axes_[i].tpdo_seen) continue;
      all_seen = false;
      if (now_ - started_at_ > config_.start_timeout) raise(CanopenFaultKind::kStartTimeout, axes_[i].node);
      if (now_ - links_[i].nmt_sent_at >= config_.nmt_retry) links_[i].nmt_due = true;
    }
    if (all_seen) phase_ = CanopenPhase::kOperational;
  }
}

void CanopenMaster::step_power(std::size_t i) noexcept {
  CanopenAxisState& a = axes_[i];
  Link& l = links_[i];
  const PowerState p = a.tpdo_seen ? a.power : PowerState::kUnknown;
  std::uint16_t cw = cia402::kCmdDisableVoltage;
  bool hold_actual = true;  // target follows actual unless the axis is enabled

  if (l.reset_pending) {
    if (p == PowerState::kFault) {
      // Rising edge of bit 7: alternate 0 / 1 until the drive leaves Fault (robust to a lost RPDO).
      l.reset_edge = !l.reset_edge;
      cw = l.reset_edge ? cia402::kCmdFaultReset : cia402::kCmdDisableVoltage;
    } else if (p != PowerState::kFaultReactionActive) {
      l.reset_pending = false;
      l.reset_edge = false;
    }
  }
  if (!l.reset_pending) {
    switch (request_) {
      case DriveRequest::kDisabled: cw = cia402::kCmdDisableVoltage; break;
      case DriveRequest::kQuickStop: cw = cia402::kCmdQuickStop; break;
      case DriveRequest::kEnabled:
        switch (p) {
          case PowerState::kSwitchOnDisabled: cw = cia402::kCmdShutdown; break;
          case PowerState::kReadyToSwitchOn: cw = cia402::kCmdSwitchOn; break;
          case PowerState::kSwitchedOn: cw = cia402::kCmdEnableOperation; break;  // target = actual below
          case PowerState::kOperationEnabled:
            cw = cia402::kCmdEnableOperation;
            hold_actual = false;
            break;
          case PowerState::kQuickStopActive: cw = cia402::kCmdDisableVoltage; break;  // then start over
          default: cw = cia402::kCmdDisableVoltage; break;  // not ready, fault, unknown: wait
        }
        if (phase_ == CanopenPhase::kOperational && p != PowerState::kOperationEnabled &&
            now_ - l.power_since > config_.transition_timeout)
          raise(CanopenFaultKind::kTransitionTimeout, a.node, static_cast<std::uint32_t>(p));
        break;
    }
  }
  a.controlword = cw;
  if (hold_actual) {
    a.target_counts = a.actual_counts;
    a.target = a.actual;
  }
}

CanopenStatus CanopenMaster::set_targets(std::span<const double> q) noexcept {
  if (phase_ == CanopenPhase::kUnconfigured) return CanopenStatus::kNotConfigured;
  if (q.size() != count_) return CanopenStatus::kWrongSize;
  for (const double v : q)
    if (!std::isfinite(v)) return CanopenStatus::kNotFinite;
  CanopenStatus status = CanopenStatus::kOk;
  for (std::size_t i = 0; i < count_; ++i) {
    CanopenAxisState& a = axes_[i];
    if (request_ != DriveRequest::kEnabled || a.power != PowerState::kOperationEnabled ||
        links_[i].reset_pending)
      continue;  // not enabled: the target follows the actual position
    if (config_.max_target_step > 0 && std::abs(q[i] - a.target) > config_.max_target_step) {
      const double step = std::abs(static_cast<double>(to_counts(i, q[i])) - a.target_counts);
      raise(CanopenFaultKind::kTargetStep, a.node,
            step > 4294967295.0 ? 0xFFFFFFFFu : static_cast<std::uint32_t>(step));
      status = CanopenStatus::kStepTooLarge;
      continue;  // keep the last target
    }
    a.target_counts = to_counts(i, q[i]);
    a.target = q[i];
  }
  return status;
}

CanStatus CanopenMaster::put(const CanFrame& f) noexcept {
  const CanStatus s = bus_->send(f);
  if (s == CanStatus::kFull) ++tx_full_;
  if (s != CanStatus::kOk && s != CanStatus::kFull) tx_error_ = true;
  return s;
}

CanopenStatus CanopenMaster::end_cycle() noexcept {
  if (phase_ == CanopenPhase::kUnconfigured) return CanopenStatus::kNotConfigured;
  const std::uint64_t full_before = tx_full_;
  tx_error_ = false;
  if (nmt_broadcast_due_) {
    nmt_broadcast_due_ = false;
    put(cia402::make_nmt(nmt_broadcast_, 0));
  }
  sync_sent_ = false;
  if (phase_ == CanopenPhase::kConfiguring || phase_ == CanopenPhase::kStarting ||
      phase_ == CanopenPhase::kOperational) {
    for (std::size_t i = 0; i < count_; ++i) {
      Link& l = links_[i];
      const std::uint8_t node = axes_[i].node;
      if (l.sdo_due) {
        l.sdo_due = false;
        ++l.sdo_attempts;
        l.sdo_sent_at = now_;
        put(cia402::make_sdo_download_u8(node, cia402::kObjModesOfOperation, 0,
                                         static_cast<std::uint8_t>(cia402::Mode::kCyclicSyncPosition)));
      }
      if (l.nmt_due) {
        l.nmt_due = false;
        l.nmt_sent_at = now_;
        put(cia402::make_nmt(cia402::NmtCommand::kStart, node));
      }
    }
  }
  if (phase_ == CanopenPhase::kStarting || phase_ == CanopenPhase::kOperational) {
    for (std::size_t i = 0; i < count_; ++i)
      put(cia402::make_rpdo1(axes_[i].node, {axes_[i].controlword, axes_[i].target_counts}));
    sync_sent_ = put(cia402::make_sync()) == CanStatus::kOk;
  }
  if (tx_error_) return CanopenStatus::kBusError;
  return tx_full_ != full_before ? CanopenStatus::kBusFull : CanopenStatus::kOk;
}

bool CanopenMaster::all_enabled() const noexcept {
  if (count_ == 0 || request_ != DriveRequest::kEnabled) return false;
  for (std::size_t i = 0; i < count_; ++i)
    if (axes_[i].power != PowerState::kOperationEnabled || links_[i].reset_pending) return false;
  return true;
}

void CanopenMaster::actual_positions(std::span<double> q) const noexcept {
  for (std::size_t i = 0; i < count_ && i < q.size(); ++i) q[i] = axes_[i].actual;
}

}  // namespace coweld::fw
