#include "firmware/fieldbus/cia401_io.hpp"

#include "common/fieldbus/canopen_sdo.hpp"

namespace coweld::fw {

using cia402::NmtState;

const char* to_string(Cia401Status s) noexcept {
  switch (s) {
    case Cia401Status::kOk: return "ok";
    case Cia401Status::kInvalidConfig: return "invalid configuration";
    case Cia401Status::kNotConfigured: return "not configured";
  }
  return "?";
}

const char* to_string(Cia401Phase p) noexcept {
  switch (p) {
    case Cia401Phase::kUnconfigured: return "unconfigured";
    case Cia401Phase::kIdle: return "idle";
    case Cia401Phase::kConfiguring: return "configuring";
    case Cia401Phase::kStarting: return "starting";
    case Cia401Phase::kOperational: return "operational";
    case Cia401Phase::kFailed: return "configuration failed";
  }
  return "?";
}

const char* to_string(Cia401Trip t) noexcept {
  switch (t) {
    case Cia401Trip::kNone: return "none";
    case Cia401Trip::kConfigFailed: return "I/O module configuration failed";
    case Cia401Trip::kHeartbeatLost: return "I/O module heartbeat lost";
    case Cia401Trip::kNotOperational: return "I/O module not operational";
    case Cia401Trip::kInputsStale: return "I/O module inputs stale";
    case Cia401Trip::kChainOpen: return "E-stop chain open";
  }
  return "?";
}

namespace {

constexpr std::uint64_t bit_mask(const IoBit& b) noexcept {
  return b.wired() ? (std::uint64_t{1} << b.bit) : 0;
}

// Each wired bit inside the image and used once; `used` collects them.
bool place(const IoBit& b, std::uint8_t bytes, std::uint64_t& used) noexcept {
  if (!b.wired()) return true;
  if (b.bit >= 8 * bytes) return false;
  const std::uint64_t m = bit_mask(b);
  if ((used & m) != 0) return false;
  used |= m;
  return true;
}

}  // namespace

Cia401Status Cia401Io::configure(const Cia401IoConfig& c, CanBus& bus) noexcept {
  phase_ = Cia401Phase::kUnconfigured;
  bus_ = nullptr;
  if (!cia402::valid_node(c.node)) return Cia401Status::kInvalidConfig;
  if (c.output_bytes < 1 || c.output_bytes > 8 || c.input_bytes < 1 || c.input_bytes > 8) {
    return Cia401Status::kInvalidConfig;
  }
  if (!c.arc.wired() || !c.part_present.wired() || !c.estop_chain_ok.wired()) return Cia401Status::kInvalidConfig;
  if (c.arc.invert || c.estop_chain_ok.invert || c.rpdo_deadline_ms == 0) return Cia401Status::kInvalidConfig;
  if (c.heartbeat_timeout_cycles == 0 || c.input_timeout_cycles == 0 || c.nmt_retry_cycles == 0 ||
      c.sdo_timeout_cycles == 0) {
    return Cia401Status::kInvalidConfig;
  }
  std::uint64_t out_used = 0;
  std::uint64_t in_used = 0;
  bool ok = place(c.clamp, c.output_bytes, out_used) && place(c.arc, c.output_bytes, out_used) &&
            place(c.part_present, c.input_bytes, in_used) && place(c.estop_chain_ok, c.input_bytes, in_used);
  for (std::size_t r = 0; r < kIoMaxRobots; ++r) {
    ok = ok && place(c.gripper[r], c.output_bytes, out_used) && place(c.collision[r], c.input_bytes, in_used);
  }
  if (!ok) return Cia401Status::kInvalidConfig;

  config_ = c;
  bus_ = &bus;
  // Logical "off" everywhere: an inverted output idles at wire level 1.
  outputs_ = 0;
  if (config_.clamp.invert) outputs_ |= bit_mask(config_.clamp);
  if (config_.arc.invert) outputs_ |= bit_mask(config_.arc);
  for (const IoBit& g : config_.gripper) {
    if (g.invert) outputs_ |= bit_mask(g);
  }

  sdo_count_ = 0;
  if (config_.configure_node) {
    sdo_[sdo_count_++] = {kObjProducerHeartbeat, 0, 2, config_.heartbeat_producer_ms};
    sdo_[sdo_count_++] = {kObjTpdo1Communication, kSubEventTimer, 2, config_.tpdo_event_timer_ms};
    // The module must notice a lost master by itself: an RPDO1 deadline, and a communication
    // error takes it to pre-operational, where the error reaction below applies.
    sdo_[sdo_count_++] = {kObjRpdo1Communication, kSubEventTimer, 2, config_.rpdo_deadline_ms};
    sdo_[sdo_count_++] = {kObjErrorBehaviour, 1, 1, kErrorBehaviourPreOperational};
    // Error mode: 1 = the output takes its error value on a communication error, 0 = it holds.
    // Grippers and clamp hold (dropping the part is never the safe reaction), the arc goes to
    // its "off" level, unwired outputs to 0 (the profile's default).
    std::uint64_t hold = bit_mask(config_.clamp);
    for (const IoBit& g : config_.gripper) hold |= bit_mask(g);
    const std::uint64_t error_value = config_.arc.invert ? bit_mask(config_.arc) : 0;
    for (std::uint8_t i = 0; i < config_.output_bytes; ++i) {
      const auto mode = static_cast<std::uint8_t>(~(hold >> (8 * i)));
      sdo_[sdo_count_++] = {kObjErrorMode8, static_cast<std::uint8_t>(i + 1), 1, mode};
    }
    for (std::uint8_t i = 0; i < config_.output_bytes; ++i) {
      const auto value = static_cast<std::uint8_t>(error_value >> (8 * i));
      sdo_[sdo_count_++] = {kObjErrorValue8, static_cast<std::uint8_t>(i + 1), 1, value};
    }
  }
  phase_ = Cia401Phase::kIdle;
  trip_ = Cia401Trip::kHeartbeatLost;
  return Cia401Status::kOk;
}

void Cia401Io::start() noexcept {
  if (phase_ != Cia401Phase::kUnconfigured) start_pending_ = true;
}

void Cia401Io::set_gripper(int robot, bool closed) noexcept {
  if (robot < 0 || robot >= static_cast<int>(kIoMaxRobots)) return;
  put(config_.gripper[static_cast<std::size_t>(robot)], closed);
}

void Cia401Io::put(const IoBit& b, bool on) noexcept {
  if (!b.wired()) return;
  const std::uint64_t m = bit_mask(b);
  if (on != b.invert) {
    outputs_ |= m;
  } else {
    outputs_ &= ~m;
  }
}

bool Cia401Io::get(const IoBit& b) const noexcept {
  if (!b.wired()) return false;
  return ((inputs_ & bit_mask(b)) != 0) != b.invert;
}

bool Cia401Io::workpiece_at_start(const Pose&) noexcept {
  return trip_ == Cia401Trip::kNone && part_present_;
}

void Cia401Io::send(const CanFrame& f) noexcept {
  if (bus_->send(f) != CanStatus::kOk) ++tx_failed_;
}

void Cia401Io::begin_bring_up() noexcept {
  phase_since_ = cycle_;
  sdo_next_ = 0;
  sdo_waiting_ = false;
  nmt_sent_ = false;
  phase_ = sdo_count_ > 0 ? Cia401Phase::kConfiguring : Cia401Phase::kStarting;
}

void Cia401Io::send_sdo() noexcept {
  const SdoWrite& w = sdo_[sdo_next_];
  send(cia402::make_sdo_download(config_.node, w.index, w.sub, w.value, w.size));
  sdo_waiting_ = true;
  sdo_sent_at_ = cycle_;
  ++sdo_writes_;
}

void Cia401Io::on_sdo_reply(const CanFrame& f) noexcept {
  if (phase_ != Cia401Phase::kConfiguring || !sdo_waiting_) return;
  const auto reply = cia402::parse_sdo_server_reply(f);
  if (!reply || (reply->kind != cia402::SdoReplyKind::kDownloadAck && reply->kind != cia402::SdoReplyKind::kAbort))
    return;
  const SdoWrite& w = sdo_[sdo_next_];
  if (reply->index != w.index || reply->subindex != w.sub) return;  // a late answer to an earlier write
  sdo_waiting_ = false;
  if (reply->kind == cia402::SdoReplyKind::kAbort) {
    failed_index_ = w.index;
    failed_sub_ = w.sub;
    failed_abort_ = reply->abort_code;
    phase_ = Cia401Phase::kFailed;
    return;
  }
  if (++sdo_next_ == sdo_count_) {
    phase_ = Cia401Phase::kStarting;
    phase_since_ = cycle_;
    nmt_sent_ = false;
  }
}

void Cia401Io::dispatch(const CanFrame& f) noexcept {
  if (f.error) {
    ++bus_errors_;
    return;
  }
  const cia402::CobId cob = cia402::classify_cob(f.id);
  if (cob.node != config_.node) return;
  switch (cob.kind) {
    case cia402::CobKind::kTpdo1:
      if (f.dlc >= config_.input_bytes) {
        inputs_ = 0;
        for (std::uint8_t i = 0; i < config_.input_bytes; ++i) inputs_ |= std::uint64_t{f.data[i]} << (8 * i);
        tpdo_seen_ = true;
        tpdo_at_ = cycle_;
        part_present_ = get(config_.part_present);
        collisions_ = 0;
        for (std::size_t r = 0; r < kIoMaxRobots; ++r) {
          if (get(config_.collision[r])) collisions_ |= 1u << r;
        }
      }
      break;
    case cia402::CobKind::kHeartbeat: {
      const auto state = cia402::parse_heartbeat(f);
      if (!state) break;
      heartbeat_seen_ = true;
      heartbeat_at_ = cycle_;
      nmt_ = *state;
      if (*state == NmtState::kBootUp) {
        // The node (re)started with its defaults: its old inputs are void, configure it again.
        ++boot_ups_;
        tpdo_seen_ = false;
        if (phase_ != Cia401Phase::kIdle && phase_ != Cia401Phase::kFailed) begin_bring_up();
      }
      break;
    }
    case cia402::CobKind::kSdoTx: on_sdo_reply(f); break;
    case cia402::CobKind::kEmcy:
      if (const auto e = cia402::parse_emcy(f)) emcy_ = *e;
      break;
    default: break;
  }
}

void Cia401Io::step_bring_up() noexcept {
  const bool heartbeat_ok = heartbeat_seen_ && cycle_ - heartbeat_at_ <= config_.heartbeat_timeout_cycles;
  switch (phase_) {
    case Cia401Phase::kConfiguring:
      if (!sdo_waiting_ || cycle_ - sdo_sent_at_ >= config_.sdo_timeout_cycles) send_sdo();
      break;
    case Cia401Phase::kStarting:
    case Cia401Phase::kOperational: {
      // Silent for longer than the timeout since this step began: the node may have come back
      // with its defaults (heartbeat off) without our hearing the boot-up.
      const std::uint64_t heard = heartbeat_seen_ && heartbeat_at_ > phase_since_ ? heartbeat_at_ : phase_since_;
      if (sdo_count_ > 0 && cycle_ - heard > config_.heartbeat_timeout_cycles) {
        begin_bring_up();
        send_sdo();
        break;
      }
      const bool operational = heartbeat_ok && nmt_ == NmtState::kOperational;
      phase_ = operational ? Cia401Phase::kOperational : Cia401Phase::kStarting;
      if (!operational && (!nmt_sent_ || cycle_ - nmt_sent_at_ >= config_.nmt_retry_cycles)) {
        send(cia402::make_nmt(cia402::NmtCommand::kStart, config_.node));
        nmt_sent_ = true;
        nmt_sent_at_ = cycle_;
        ++nmt_starts_;
      }
      break;
    }
    default: break;
  }
}

void Cia401Io::update_trip() noexcept {
  const bool heartbeat_ok = heartbeat_seen_ && cycle_ - heartbeat_at_ <= config_.heartbeat_timeout_cycles;
  const bool inputs_ok = tpdo_seen_ && cycle_ - tpdo_at_ <= config_.input_timeout_cycles;
  if (phase_ == Cia401Phase::kFailed) {
    trip_ = Cia401Trip::kConfigFailed;
  } else if (!heartbeat_ok) {
    trip_ = Cia401Trip::kHeartbeatLost;
  } else if (nmt_ != NmtState::kOperational || phase_ != Cia401Phase::kOperational) {
    // Also while our own bring-up has not finished: a module that was running before the
    // controller started has not been given its error reaction yet.
    trip_ = Cia401Trip::kNotOperational;
  } else if (!inputs_ok) {
    trip_ = Cia401Trip::kInputsStale;
  } else if (!get(config_.estop_chain_ok)) {
    trip_ = Cia401Trip::kChainOpen;
  } else {
    trip_ = Cia401Trip::kNone;
  }
}

void Cia401Io::cycle() noexcept {
  if (bus_ == nullptr) return;  // not configured: estop_input() stays true
  ++cycle_;
  CanFrame f;
  for (std::size_t i = 0; i < kMaxFramesPerCycle && bus_->receive(f) == CanStatus::kOk; ++i) dispatch(f);
  if (start_pending_) {
    start_pending_ = false;
    if (phase_ != Cia401Phase::kFailed) begin_bring_up();
  }
  step_bring_up();
  update_trip();
  if (phase_ != Cia401Phase::kIdle) {
    CanFrame out;
    out.id = cia402::cob_rpdo1(config_.node);
    out.dlc = config_.output_bytes;
    // Tripped: the arc is off on the wire at once, not a cycle later (the controller's own
    // reaction reaches set_arc() only in the next cycle).
    const std::uint64_t image = trip_ != Cia401Trip::kNone ? outputs_ & ~bit_mask(config_.arc) : outputs_;
    for (std::uint8_t i = 0; i < config_.output_bytes; ++i) out.data[i] = static_cast<std::uint8_t>(image >> (8 * i));
    send(out);
  }
}

}  // namespace coweld::fw
