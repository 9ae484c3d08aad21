#include "board/sim/sim_cia401_node.hpp"

#include "common/fieldbus/canopen_sdo.hpp"

namespace coweld::sim {

using cia402::NmtState;

namespace {
constexpr std::uint16_t kObjHeartbeat = 0x1017;
constexpr std::uint16_t kObjTpdo1 = 0x1800;
constexpr std::uint16_t kObjErrorMode = 0x6206;
constexpr std::uint16_t kObjErrorValue = 0x6207;
constexpr std::uint16_t kObjRpdo1 = 0x1400;
constexpr std::uint16_t kObjErrorBehaviour = 0x1029;
constexpr std::uint16_t kEmcyPdoLength = 0x8210;
constexpr double kEps = 1e-9;  // step times are sums of a period: compare with slack
}  // namespace

SimCia401Node::SimCia401Node(const SimCia401Config& config, CanBus& bus) noexcept : config_(config), bus_(&bus) {}

void SimCia401Node::set_input(int bit, bool level) noexcept {
  if (bit < 0 || bit >= 64) return;
  const std::uint64_t m = std::uint64_t{1} << bit;
  inputs_ = level ? (inputs_ | m) : (inputs_ & ~m);
}

void SimCia401Node::refuse_object(std::uint16_t index) noexcept {
  if (refused_count_ < kMaxRefused) refused_[refused_count_++] = index;
}

void SimCia401Node::comm_error() noexcept {
  in_error_ = true;
  for (std::size_t i = 0; i < 8; ++i) {
    const std::uint64_t mode = std::uint64_t{error_mode_[i]} << (8 * i);
    const std::uint64_t value = std::uint64_t{error_value_[i]} << (8 * i);
    outputs_ = (outputs_ & ~mode) | (value & mode);
  }
}

void SimCia401Node::send(const CanFrame& f) noexcept {
  if (!silent_) bus_->send(f);
}

void SimCia401Node::power_on(double now) noexcept {
  powered_ = true;
  outputs_ = 0;
  in_error_ = false;
  heartbeat_ms_ = config_.heartbeat_ms;
  event_timer_ms_ = config_.event_timer_ms;
  rpdo_deadline_ms_ = 0;
  error_mode_.fill(0xFF);
  error_value_.fill(0x00);
  send(cia402::make_heartbeat(config_.node, NmtState::kBootUp));
  nmt_ = NmtState::kPreOperational;
  next_heartbeat_ = now + heartbeat_ms_ * 1e-3;
}

void SimCia401Node::send_tpdo(double now) noexcept {
  CanFrame f;
  f.id = cia402::cob_tpdo1(config_.node);
  f.dlc = config_.input_bytes;
  for (std::uint8_t i = 0; i < config_.input_bytes; ++i) f.data[i] = static_cast<std::uint8_t>(inputs_ >> (8 * i));
  send(f);
  last_sent_inputs_ = inputs_;
  tpdo_sent_ = true;
  last_tpdo_ = now;
  ++tpdos_;
}

void SimCia401Node::on_sdo(const CanFrame& f) noexcept {
  const auto req = cia402::parse_sdo_client_request(f);
  if (!req) return;
  const std::uint16_t index = req->index;
  const std::uint8_t sub = req->subindex;
  const bool one = req->kind == cia402::SdoRequestKind::kDownloadExpedited && req->size == 1;
  const bool two = req->kind == cia402::SdoRequestKind::kDownloadExpedited && req->size == 2;
  if (!one && !two) {
    send(cia402::make_sdo_abort(config_.node, index, sub, cia402::kAbortCommand));
    return;
  }
  for (std::size_t i = 0; i < refused_count_; ++i) {
    if (refused_[i] == index) {
      send(cia402::make_sdo_abort(config_.node, index, sub, cia402::kAbortNoObject));
      return;
    }
  }
  const auto v16 = static_cast<std::uint16_t>(req->value);
  const auto v8 = static_cast<std::uint8_t>(req->value);
  bool ok = false;
  if (index == kObjHeartbeat && sub == 0 && two) {
    heartbeat_ms_ = v16;
    ok = true;
  } else if (index == kObjTpdo1 && sub == 5 && two) {
    event_timer_ms_ = v16;
    ok = true;
  } else if (index == kObjRpdo1 && sub == 5 && two) {
    rpdo_deadline_ms_ = v16;
    ok = true;
  } else if (index == kObjErrorBehaviour && sub == 1 && one) {
    ok = v8 <= 2;
  } else if ((index == kObjErrorMode || index == kObjErrorValue) && sub >= 1 && sub <= config_.output_bytes && one) {
    (index == kObjErrorMode ? error_mode_ : error_value_)[sub - 1u] = v8;
    ok = true;
  }
  ++sdo_writes_;
  send(ok ? cia402::make_sdo_download_ack(config_.node, index, sub)
          : cia402::make_sdo_abort(config_.node, index, sub, cia402::kAbortNoObject));
}

void SimCia401Node::on_frame(const CanFrame& f, double now) noexcept {
  if (f.error) return;
  const cia402::CobId cob = cia402::classify_cob(f.id);
  if (cob.kind == cia402::CobKind::kNmt) {
    if (f.dlc != 2 || (f.data[1] != 0 && f.data[1] != config_.node)) return;
    switch (static_cast<cia402::NmtCommand>(f.data[0])) {
      case cia402::NmtCommand::kStart:
        ++nmt_starts_;
        if (nmt_ != NmtState::kOperational) {
          nmt_ = NmtState::kOperational;
          tpdo_sent_ = false;  // entering operational sends the inputs at once
          last_rpdo_ = now;
        }
        break;
      case cia402::NmtCommand::kStop: nmt_ = NmtState::kStopped; break;
      case cia402::NmtCommand::kEnterPreOperational: nmt_ = NmtState::kPreOperational; break;
      case cia402::NmtCommand::kResetNode: power_on(now); break;
      case cia402::NmtCommand::kResetCommunication:
        send(cia402::make_heartbeat(config_.node, NmtState::kBootUp));
        nmt_ = NmtState::kPreOperational;
        break;
    }
    return;
  }
  if (cob.node != config_.node) return;
  if (cob.kind == cia402::CobKind::kSdoRx && nmt_ != NmtState::kStopped) {
    on_sdo(f);
  } else if (cob.kind == cia402::CobKind::kRpdo1 && nmt_ == NmtState::kOperational) {
    if (f.dlc != config_.output_bytes) {
      send(cia402::make_emcy(config_.node, cia402::Emcy{kEmcyPdoLength, 0x11}));
      return;
    }
    outputs_ = 0;
    for (std::uint8_t i = 0; i < f.dlc; ++i) outputs_ |= std::uint64_t{f.data[i]} << (8 * i);
    in_error_ = false;
    last_rpdo_ = now;
    ++rpdos_;
  }
}

void SimCia401Node::step(double now) noexcept {
  if (!powered_) power_on(now);
  CanFrame f;
  while (bus_->receive(f) == CanStatus::kOk) {
    if (!silent_) on_frame(f, now);
  }
  if (heartbeat_ms_ > 0 && now + kEps >= next_heartbeat_) {
    if (!heartbeat_stopped_) send(cia402::make_heartbeat(config_.node, nmt_));
    next_heartbeat_ += heartbeat_ms_ * 1e-3;
    if (next_heartbeat_ <= now) next_heartbeat_ = now + heartbeat_ms_ * 1e-3;
  }
  if (nmt_ == NmtState::kOperational) {
    const bool changed = !tpdo_sent_ || inputs_ != last_sent_inputs_;
    const bool timer = event_timer_ms_ > 0 && now + kEps >= last_tpdo_ + event_timer_ms_ * 1e-3;
    if (!tpdo_stopped_ && (changed || timer)) send_tpdo(now);
    // The deadline written by SDO (0x1400:05) or, before that, the power-on value.
    const double deadline = rpdo_deadline_ms_ > 0 ? rpdo_deadline_ms_ * 1e-3 : config_.rpdo_timeout;
    if (deadline > 0 && !in_error_ && now - last_rpdo_ > deadline + kEps) comm_error();
  }
}

}  // namespace coweld::sim
