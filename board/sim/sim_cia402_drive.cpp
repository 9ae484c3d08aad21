#include "board/sim/sim_cia402_drive.hpp"

#include "common/fieldbus/canopen_sdo.hpp"
#include "common/fieldbus/drive_setup.hpp"

#include <cmath>
#include <cstdlib>
#include <cstring>

namespace coweld::sim {

using cia402::Command;
using cia402::Mode;
using cia402::NmtState;
using cia402::ObjType;
using cia402::PowerState;

namespace {

constexpr std::uint32_t kCobMask = 0x7FF;
constexpr std::uint32_t kCobReservedBits = 0x3FFFF800;  // bits 11-29: 29-bit identifiers, not supported
constexpr std::uint8_t kErrGeneric = 0x01;
constexpr std::uint8_t kErrCommunication = 0x10;
constexpr double kTimeEps = 1e-7;  // s: the drive's own clock due "now" despite rounding of sums
constexpr std::uint32_t kModesSupported = 1u << 0 | 1u << 5 | cia402::kSupportsCsp;  // PP, homing, CSP

constexpr std::uint32_t kMapControlword = cia402::pdo_map_entry(cia402::kObjControlword, 0, 16);
constexpr std::uint32_t kMapTarget = cia402::pdo_map_entry(cia402::kObjTargetPosition, 0, 32);
constexpr std::uint32_t kMapStatusword = cia402::pdo_map_entry(cia402::kObjStatusword, 0, 16);
constexpr std::uint32_t kMapActual = cia402::pdo_map_entry(cia402::kObjPositionActual, 0, 32);

bool mappable(std::uint32_t entry, bool rpdo) noexcept {
  return rpdo ? entry == kMapControlword || entry == kMapTarget : entry == kMapStatusword || entry == kMapActual;
}

std::uint16_t ms_of(double s) noexcept {
  const double ms = std::round(s * 1e3);
  if (!(ms > 0)) return 0;
  return ms > 65535.0 ? 65535 : static_cast<std::uint16_t>(ms);
}

std::int32_t saturate(double v) noexcept {
  if (v >= 2147483647.0) return 2147483647;
  if (v <= -2147483648.0) return -2147483647 - 1;
  return static_cast<std::int32_t>(std::llround(v));
}

constexpr SimDriveFaultKind kFaultKinds[] = {SimDriveFaultKind::kNone, SimDriveFaultKind::kWrongIdentity,
                                             SimDriveFaultKind::kAbortWrites, SimDriveFaultKind::kNoBootup,
                                             SimDriveFaultKind::kNoCsp};

}  // namespace

const char* to_string(SimDriveFaultKind k) noexcept {
  switch (k) {
    case SimDriveFaultKind::kNone: return "none";
    case SimDriveFaultKind::kWrongIdentity: return "wrong-identity";
    case SimDriveFaultKind::kAbortWrites: return "abort-writes";
    case SimDriveFaultKind::kNoBootup: return "no-bootup";
    case SimDriveFaultKind::kNoCsp: return "no-csp";
  }
  return "?";
}

bool parse_sim_drive_fault(std::string_view name, SimDriveFaultKind& out) noexcept {
  for (const SimDriveFaultKind k : kFaultKinds) {
    if (name == to_string(k)) {
      out = k;
      return true;
    }
  }
  return false;
}

// ---- construction and resets ------------------------------------------------------------------

SimCia402Drive::SimCia402Drive(const SimDriveConfig& config) noexcept
    : config_(config),
      target_(config.initial_counts),
      prev_target_(config.initial_counts),
      actual_(config.initial_counts),
      rng_(config.seed) {
  build_dictionary();
}

void SimCia402Drive::build_dictionary() noexcept {
  using A = ObjAccess;
  using T = ObjType;
  SimObjectDictionary& d = od_;
  const std::uint8_t n = config_.node;
  const std::uint32_t cpr = config_.counts_per_rev;
  const std::uint64_t decel64 = 2ull * cpr;
  const auto decel = static_cast<std::uint32_t>(decel64 > 0xFFFFFFFFull ? 0xFFFFFFFFull : decel64);
  const std::uint32_t product = config_.product + (config_.fault == SimDriveFaultKind::kWrongIdentity ? 1u : 0u);
  const std::uint32_t modes =
      config_.fault == SimDriveFaultKind::kNoCsp ? kModesSupported & ~cia402::kSupportsCsp : kModesSupported;
  constexpr std::int64_t kU32Max = 0xFFFFFFFF;

  // CiA 301 communication profile.
  d.add(0x1000, 0, T::kU32, A::kRo, kSimDriveDeviceType);
  d.add(0x1001, 0, T::kU8, A::kRo, 0);
  d.add_ranged(0x1003, 0, T::kU8, A::kRw, 0, 0, 0);  // only 0 may be written: clears the history
  for (std::uint8_t s = 1; s <= 4; ++s) d.add(0x1003, s, T::kU32, A::kRo, 0);
  d.add(0x1006, 0, T::kU32, A::kRw, 0);
  d.add_string(0x1008, kSimDriveName);
  d.add(0x1016, 0, T::kU8, A::kConst, 1);
  d.add(0x1016, 1, T::kU32, A::kRw, 0);
  d.add(0x1017, 0, T::kU16, A::kRw, ms_of(config_.heartbeat_period));
  d.add(0x1018, 0, T::kU8, A::kConst, 4);
  d.add(0x1018, 1, T::kU32, A::kRo, config_.vendor);
  d.add(0x1018, 2, T::kU32, A::kRo, product);
  d.add(0x1018, 3, T::kU32, A::kRo, config_.revision);
  d.add(0x1018, 4, T::kU32, A::kRo, config_.serial != 0 ? config_.serial : n);
  d.add(0x1400, 0, T::kU8, A::kConst, 2);
  d.add(0x1400, 1, T::kU32, A::kRw, cia402::cob_rpdo1(n));
  d.add(0x1400, 2, T::kU8, A::kRw, 255);
  d.add_ranged(0x1600, 0, T::kU8, A::kRw, 1, 0, 4);
  d.add(0x1600, 1, T::kU32, A::kRw, kMapControlword);
  for (std::uint8_t s = 2; s <= 4; ++s) d.add(0x1600, s, T::kU32, A::kRw, 0);
  d.add(0x1800, 0, T::kU8, A::kConst, 2);
  d.add(0x1800, 1, T::kU32, A::kRw, cia402::cob_tpdo1(n));
  d.add(0x1800, 2, T::kU8, A::kRw, 255);
  d.add_ranged(0x1A00, 0, T::kU8, A::kRw, 1, 0, 4);
  d.add(0x1A00, 1, T::kU32, A::kRw, kMapStatusword);
  for (std::uint8_t s = 2; s <= 4; ++s) d.add(0x1A00, s, T::kU32, A::kRw, 0);
  // Vendor.
  d.add(kObjSimEmitEmcy, 0, T::kU32, A::kWo, 0);
  // CiA 402 drive profile.
  d.add(0x603F, 0, T::kU16, A::kRo, 0);
  d.add_ranged(0x6007, 0, T::kI16, A::kRw, 1, 0, 3);
  d.add(0x6040, 0, T::kU16, A::kRw, 0);
  d.add(0x6041, 0, T::kU16, A::kRo, 0);
  d.add_ranged(0x605A, 0, T::kI16, A::kRw, 2, 0, 6);  // 3 and 4 refused by the drive
  d.add_ranged(0x605B, 0, T::kI16, A::kRw, 0, 0, 1);
  d.add_ranged(0x605C, 0, T::kI16, A::kRw, 1, 0, 1);
  d.add(0x6060, 0, T::kI8, A::kRw, 0);
  d.add(0x6061, 0, T::kI8, A::kRo, 0);
  d.add(0x6064, 0, T::kI32, A::kRo, 0);
  d.add(0x6065, 0, T::kU32, A::kRw, config_.following_window);
  d.add(0x6066, 0, T::kU16, A::kRw, 0);
  d.add(0x607A, 0, T::kI32, A::kRw, 0);
  d.add(0x607D, 0, T::kU8, A::kConst, 2);
  d.add(0x607D, 1, T::kI32, A::kRw, 0);
  d.add(0x607D, 2, T::kI32, A::kRw, 0);
  d.add(0x6084, 0, T::kU32, A::kRw, decel);
  d.add(0x6085, 0, T::kU32, A::kRw, decel);
  d.add(0x608F, 0, T::kU8, A::kConst, 2);
  d.add(0x608F, 1, T::kU32, A::kRo, cpr);
  d.add(0x608F, 2, T::kU32, A::kRo, 1);
  d.add(0x6091, 0, T::kU8, A::kConst, 2);
  d.add_ranged(0x6091, 1, T::kU32, A::kRw, 1, 1, kU32Max);
  d.add_ranged(0x6091, 2, T::kU32, A::kRw, 1, 1, kU32Max);
  d.add(0x6092, 0, T::kU8, A::kConst, 2);
  d.add_ranged(0x6092, 1, T::kU32, A::kRw, cpr, 1, kU32Max);
  d.add_ranged(0x6092, 2, T::kU32, A::kRw, 1, 1, kU32Max);
  d.add(0x60C2, 0, T::kU8, A::kConst, 2);
  d.add(0x60C2, 1, T::kU8, A::kRw, 0);
  d.add_ranged(0x60C2, 2, T::kI8, A::kRw, 0, -6, 0);
  d.add(0x6502, 0, T::kU32, A::kRo, modes);
}

void SimCia402Drive::reset_application() noexcept {
  od_.restore_factory(0x2000, 0xFFFF);
  mode_ = Mode::kNone;
  fault_register_ = 0;
  ramping_ = false;
  holding_ = false;
  enter(PowerState::kSwitchOnDisabled);  // torque off; the position stays (absolute encoder)
  target_ = actual_;
  prev_target_ = actual_;
  limit_active_ = false;
  last_cw_ = 0;
  enable_refused_ = false;
  publish();
}

void SimCia402Drive::reset_communication() noexcept {
  od_.restore_factory(0x1000, 0x1FFF);
  consumer_seen_ = false;
  consumer_timed_out_ = false;
  upload_active_ = false;
  rpdo_pending_ = false;
  rpdo_short_reported_ = false;
  rpdo_long_reported_ = false;
  tpdo_sent_ = false;
  tpdo_force_ = false;
  tpdo_syncs_ = 0;
  nmt_ = NmtState::kPreOperational;
  if (config_.fault != SimDriveFaultKind::kNoBootup) send(cia402::make_heartbeat(config_.node, NmtState::kBootUp));
  next_heartbeat_ = now_ + od_.get(0x1017, 0) * 1e-3;
  publish();
}

void SimCia402Drive::power_on() noexcept {
  powered_ = true;
  reset_application();
  enter(PowerState::kNotReadyToSwitchOn);  // self test: Switch on disabled at the first tick
  reset_communication();
}

void SimCia402Drive::power_cycle(double now) noexcept {
  now_ = now;
  reset_application();
  enter(PowerState::kNotReadyToSwitchOn);
  od_.restore_factory(0x1000, 0x1FFF);
  consumer_timed_out_ = false;
  publish();
  nmt_ = NmtState::kBootUp;  // initialising until the next step boots it
  powered_ = false;
}

// ---- observation ------------------------------------------------------------------------------

std::uint8_t SimCia402Drive::error_register() const noexcept {
  std::uint8_t r = fault_register_;
  if (consumer_timed_out_) r |= kErrCommunication;
  if (r != 0) r |= kErrGeneric;
  return r;
}

std::uint16_t SimCia402Drive::statusword() const noexcept {
  std::uint16_t sw = cia402::statusword_bits(state_) | cia402::kSwRemote;
  if (state_ == PowerState::kOperationEnabled && mode_ == Mode::kCyclicSyncPosition) {
    if (!ramping_) sw |= cia402::kSwCspFollowsCommand;
    if (following_error_) sw |= cia402::kSwCspFollowingError;
  }
  if (limit_active_ && state_ == PowerState::kOperationEnabled) sw |= 1u << 11;  // internal limit active
  if (state_ == PowerState::kQuickStopActive && holding_) sw |= cia402::kSwTargetReached;
  if (consumer_timed_out_) sw |= cia402::kSwWarning;
  return sw;
}

void SimCia402Drive::publish() noexcept {
  od_.set(0x6041, 0, statusword());
  // Wraps like the encoder's 32-bit count would.
  od_.set(0x6064, 0, static_cast<std::uint32_t>(actual_) + static_cast<std::uint32_t>(encoder_offset_));
  od_.set(0x1001, 0, error_register());
}

bool SimCia402Drive::torque_on() const noexcept {
  return state_ == PowerState::kOperationEnabled || state_ == PowerState::kQuickStopActive;
}

double SimCia402Drive::interpolation_period() const noexcept {
  const std::int64_t index = od_.number(0x60C2, 2);
  double scale = 1.0;
  for (std::int64_t i = index < 0 ? -index : index; i > 0; --i) scale *= 10.0;
  const double value = od_.get(0x60C2, 1);
  return index < 0 ? value / scale : value * scale;
}

// ---- fault injection and emergencies ----------------------------------------------------------

void SimCia402Drive::inject_emcy(std::uint16_t code, std::uint8_t error_register, bool enter_fault) noexcept {
  emcy_ = {code, error_register};
  emcy_due_ = true;
  if (enter_fault) raise_fault(code, error_register);
}

void SimCia402Drive::raise_fault(std::uint16_t code, std::uint8_t error_register) noexcept {
  od_.set(0x603F, 0, code);
  fault_register_ = static_cast<std::uint8_t>(error_register | kErrGeneric);
  ramping_ = false;
  holding_ = false;
  enter(PowerState::kFaultReactionActive);
}

void SimCia402Drive::emit_emcy(std::uint16_t code, std::uint8_t error_register) noexcept {
  if (code != cia402::kEmcyNoError) {  // 0x1003: newest first, additional info (register) << 16 | code
    for (std::uint8_t s = 4; s > 1; --s) od_.set(0x1003, s, od_.get(0x1003, static_cast<std::uint8_t>(s - 1)));
    od_.set(0x1003, 1, static_cast<std::uint32_t>(error_register) << 16 | code);
    const std::uint32_t count = od_.get(0x1003, 0);
    od_.set(0x1003, 0, count < 4 ? count + 1 : 4);
  }
  if (nmt_ == NmtState::kPreOperational || nmt_ == NmtState::kOperational)
    send(cia402::make_emcy(config_.node, {code, error_register}));
}

bool SimCia402Drive::drop() noexcept {
  if (config_.drop_fraction <= 0) return false;
  return std::uniform_real_distribution<double>(0.0, 1.0)(rng_) < config_.drop_fraction;
}

void SimCia402Drive::send(const CanFrame& f) noexcept {
  if (bus_ == nullptr) return;
  if (drop()) {
    ++dropped_tx_;
    return;
  }
  bus_->send(f);  // a full ring loses the frame, as a real bus under overload would
}

// ---- the drive's clock ------------------------------------------------------------------------

void SimCia402Drive::tick() noexcept {
  if (!powered_) return;
  if (state_ == PowerState::kNotReadyToSwitchOn) enter(PowerState::kSwitchOnDisabled);  // self test done
  if (state_ == PowerState::kFaultReactionActive) enter(PowerState::kFault);            // brake applied
  for (int n = 0; ramping_ && ramp_next_ <= now_ + kTimeEps && n < 1000000; ++n) {
    const double t = ramp_next_;
    ramp_next_ += ramp_period_;
    step_ramp(t);
  }
  consumer_check();
  const std::uint32_t hb_ms = od_.get(0x1017, 0);
  if (hb_ms > 0 && now_ + kTimeEps >= next_heartbeat_) {
    const double period = hb_ms * 1e-3;
    if (!heartbeat_stopped_) send(cia402::make_heartbeat(config_.node, nmt_));
    next_heartbeat_ += period;
    if (next_heartbeat_ <= now_) next_heartbeat_ = now_ + period;
  }
  // Event-driven TPDO1: on a change of its data (and once on entering Operational).
  const std::uint32_t type = od_.get(0x1800, 2);
  if (nmt_ == NmtState::kOperational && !(od_.get(0x1800, 1) & cia402::kCobIdInvalid) && type >= 254) {
    std::array<std::uint8_t, 8> data{};
    const std::uint8_t n = tpdo_build(data.data());
    const bool changed =
        !tpdo_sent_ || n != tpdo_last_size_ || std::memcmp(data.data(), tpdo_last_.data(), n) != 0;
    if (n > 0 && (tpdo_force_ || changed)) tpdo_send(data.data(), n);
    tpdo_force_ = false;
  }
}

void SimCia402Drive::consumer_check() noexcept {
  const std::uint32_t c = od_.get(0x1016, 1);
  const std::uint32_t ms = c & 0xFFFF;
  if (((c >> 16) & 0xFF) == 0 || ms == 0 || !consumer_seen_ || consumer_timed_out_) return;
  if (now_ - consumer_last_ <= ms * 1e-3) return;
  consumer_timed_out_ = true;
  emit_emcy(cia402::kEmcyHeartbeat, error_register());
  if (state_ != PowerState::kOperationEnabled) return;
  switch (od_.number(0x6007, 0)) {  // abort connection option code
    case 1: raise_fault(cia402::kEmcyHeartbeat, kErrCommunication); break;
    case 2: enter(PowerState::kSwitchOnDisabled); break;
    case 3: quick_stop(); break;
    default: break;
  }
}

// ---- frames -----------------------------------------------------------------------------------

void SimCia402Drive::on_frame(const CanFrame& f) noexcept {
  if (f.error || !powered_) return;
  enum class Kind : std::uint8_t { kNmt, kSync, kSdo, kRpdo, kHeartbeat };
  Kind kind;
  const std::uint32_t rpdo_cob = od_.get(0x1400, 1);
  const std::uint32_t consumer = od_.get(0x1016, 1);
  const auto consumer_node = static_cast<std::uint8_t>((consumer >> 16) & 0xFF);
  if (f.id == cia402::kCobNmt) kind = Kind::kNmt;
  else if (f.id == cia402::kCobSync) kind = Kind::kSync;
  else if (f.id == cia402::cob_sdo_rx(config_.node)) kind = Kind::kSdo;
  else if (!(rpdo_cob & cia402::kCobIdInvalid) && f.id == (rpdo_cob & kCobMask)) kind = Kind::kRpdo;
  else if (cia402::valid_node(consumer_node) && f.id == cia402::cob_heartbeat(consumer_node))
    kind = Kind::kHeartbeat;
  else return;
  if (drop()) {
    ++dropped_rx_;
    return;
  }
  const bool sdo_state = nmt_ == NmtState::kPreOperational || nmt_ == NmtState::kOperational;
  switch (kind) {
    case Kind::kNmt: on_nmt(f); break;
    case Kind::kSync:
      if (nmt_ == NmtState::kOperational) on_sync();
      break;
    case Kind::kSdo:
      if (sdo_state) on_sdo(f);
      break;
    case Kind::kRpdo:
      if (nmt_ == NmtState::kOperational) on_rpdo(f);
      break;
    case Kind::kHeartbeat:
      if (f.dlc >= 1) {
        consumer_seen_ = true;
        consumer_last_ = now_;
        consumer_timed_out_ = false;
      }
      break;
  }
}

void SimCia402Drive::on_nmt(const CanFrame& f) noexcept {
  if (f.dlc != 2 || (f.data[1] != 0 && f.data[1] != config_.node)) return;
  switch (static_cast<cia402::NmtCommand>(f.data[0])) {
    case cia402::NmtCommand::kStart:
      if (nmt_ == NmtState::kPreOperational || nmt_ == NmtState::kStopped) {
        nmt_ = NmtState::kOperational;
        tpdo_force_ = true;
        tpdo_syncs_ = 0;
      }
      break;
    case cia402::NmtCommand::kStop:
      nmt_ = NmtState::kStopped;
      upload_active_ = false;
      rpdo_pending_ = false;
      break;
    case cia402::NmtCommand::kEnterPreOperational:
      nmt_ = NmtState::kPreOperational;
      rpdo_pending_ = false;
      break;
    case cia402::NmtCommand::kResetNode:
      reset_application();
      reset_communication();
      break;
    case cia402::NmtCommand::kResetCommunication: reset_communication(); break;
    default: break;
  }
}

// ---- SDO server -------------------------------------------------------------------------------

void SimCia402Drive::on_sdo(const CanFrame& f) noexcept {
  const auto req = cia402::parse_sdo_client_request(f);
  if (!req) return;
  const std::uint8_t n = config_.node;
  switch (req->kind) {
    case cia402::SdoRequestKind::kAbort: upload_active_ = false; return;
    case cia402::SdoRequestKind::kDownloadExpedited: {
      upload_active_ = false;
      const std::uint32_t code = sdo_download(req->index, req->subindex, req->value, req->size);
      send(code != 0 ? cia402::make_sdo_abort(n, req->index, req->subindex, code)
                     : cia402::make_sdo_download_ack(n, req->index, req->subindex));
      return;
    }
    case cia402::SdoRequestKind::kUploadInitiate:
      upload_active_ = false;
      sdo_upload(req->index, req->subindex);
      return;
    case cia402::SdoRequestKind::kUploadSegment: sdo_segment(req->toggle); return;
    case cia402::SdoRequestKind::kDownloadSegmented:  // no object here is longer than 4 bytes and writable
    case cia402::SdoRequestKind::kOther:
      upload_active_ = false;
      send(cia402::make_sdo_abort(n, req->index, req->subindex, cia402::kAbortCommand));
      return;
  }
}

std::uint32_t SimCia402Drive::sdo_download(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                                           std::uint8_t size) noexcept {
  if (config_.fault == SimDriveFaultKind::kAbortWrites) return kAbortCannotStore;
  if (const std::uint32_t code = od_.check_write(index, sub, value, size); code != 0) return code;
  const OdEntry* e = od_.find(index, sub);
  value = cia402::obj_bits(e->type, value);
  const std::int64_t number = od_number(e->type, value);
  switch (index) {
    case 0x1003: od_.restore_factory(0x1003, 0x1003); return 0;  // the range lets only 0 through
    case 0x1016:
      od_.set(index, sub, value);
      consumer_seen_ = false;  // monitoring starts again at the first heartbeat
      consumer_timed_out_ = false;
      return 0;
    case 0x1017:
      od_.set(index, sub, value);
      next_heartbeat_ = now_ + value * 1e-3;
      return 0;
    case 0x1400: return write_pdo_comm(index, sub, value, true);
    case 0x1800: return write_pdo_comm(index, sub, value, false);
    case 0x1600: return write_pdo_map(index, sub, value, true);
    case 0x1A00: return write_pdo_map(index, sub, value, false);
    case kObjSimEmitEmcy:
      emit_emcy(static_cast<std::uint16_t>(value & 0xFFFF), static_cast<std::uint8_t>(value >> 16));
      return 0;
    case 0x6040: apply_controlword(static_cast<std::uint16_t>(value)); return 0;
    case 0x605A:
      if (number == 3 || number == 4) return cia402::kAbortValueRange;  // current-limit ramps: not here
      break;
    case 0x6060: {
      const std::uint32_t modes = od_.get(0x6502, 0);
      const bool ok = number == 0 || (number >= 1 && number <= 32 && ((modes >> (number - 1)) & 1u));
      if (!ok) return cia402::kAbortValueRange;
      od_.set(0x6060, 0, value);
      od_.set(0x6061, 0, value);
      mode_ = static_cast<Mode>(number);
      return 0;
    }
    default: break;
  }
  od_.set(index, sub, value);
  return 0;
}

std::uint32_t SimCia402Drive::write_pdo_comm(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                                             bool rpdo) noexcept {
  if (sub == 1) {
    const std::uint32_t now_cob = od_.get(index, 1);
    const bool valid = !(value & cia402::kCobIdInvalid);
    if (value & kCobReservedBits) return cia402::kAbortValueRange;
    if (valid && (value & kCobMask) == 0) return cia402::kAbortValueRange;
    if (valid && !(now_cob & cia402::kCobIdInvalid) && (value & kCobMask) != (now_cob & kCobMask))
      return cia402::kAbortValueRange;  // change the identifier of a valid PDO: invalidate it first
    od_.set(index, 1, value);
    if (rpdo) rpdo_pending_ = false;
    else tpdo_sent_ = false;
    return 0;
  }
  if (sub == 2) {
    if (value > 240 && value < 254) return cia402::kAbortValueRange;  // reserved, RTR-only: not here
    od_.set(index, 2, value);
    if (!rpdo) tpdo_syncs_ = 0;
    return 0;
  }
  return cia402::kAbortNoSubindex;
}

std::uint32_t SimCia402Drive::write_pdo_map(std::uint16_t index, std::uint8_t sub, std::uint32_t value,
                                            bool rpdo) noexcept {
  const std::uint16_t comm = rpdo ? cia402::kObjRpdo1Comm : cia402::kObjTpdo1Comm;
  if (!(od_.get(comm, 1) & cia402::kCobIdInvalid) || nmt_ != NmtState::kPreOperational)
    return cia402::kAbortDeviceState;
  if (sub != 0) {
    if (od_.get(index, 0) != 0) return cia402::kAbortDeviceState;  // disable the mapping (sub0 = 0) first
    od_.set(index, sub, value);
    return 0;
  }
  std::uint32_t bits = 0;
  for (std::uint32_t i = 1; i <= value; ++i) {
    const std::uint32_t entry = od_.get(index, static_cast<std::uint8_t>(i));
    if (!mappable(entry, rpdo)) return cia402::kAbortNotMappable;
    bits += entry & 0xFF;
  }
  if (bits > 64) return cia402::kAbortPdoLength;
  od_.set(index, 0, value);
  if (rpdo) {
    rpdo_short_reported_ = false;
    rpdo_long_reported_ = false;
  } else {
    tpdo_sent_ = false;
  }
  return 0;
}

void SimCia402Drive::sdo_upload(std::uint16_t index, std::uint8_t sub) noexcept {
  const std::uint8_t n = config_.node;
  if (od_.is_string(index, sub)) {  // always segmented, with the size indicated
    upload_active_ = true;
    upload_index_ = index;
    upload_sub_ = sub;
    upload_offset_ = 0;
    upload_toggle_ = false;
    send(cia402::make_sdo_upload_segmented(n, index, sub, static_cast<std::uint32_t>(od_.string_size())));
    return;
  }
  if (const std::uint32_t code = od_.check_read(index, sub); code != 0) {
    send(cia402::make_sdo_abort(n, index, sub, code));
    return;
  }
  publish();
  const OdEntry* e = od_.find(index, sub);
  send(cia402::make_sdo_upload_expedited(n, index, sub, e->value, cia402::size_of(e->type)));
}

void SimCia402Drive::sdo_segment(bool toggle) noexcept {
  const std::uint8_t n = config_.node;
  if (!upload_active_) {
    send(cia402::make_sdo_abort(n, 0, 0, cia402::kAbortCommand));
    return;
  }
  if (toggle != upload_toggle_) {
    upload_active_ = false;
    send(cia402::make_sdo_abort(n, upload_index_, upload_sub_, cia402::kAbortToggle));
    return;
  }
  const std::size_t total = od_.string_size();
  const std::size_t left = total - upload_offset_;
  const std::size_t k = left < 7 ? left : 7;
  const bool last = upload_offset_ + k >= total;
  send(cia402::make_sdo_upload_segment(
      n, toggle, reinterpret_cast<const std::uint8_t*>(od_.string()) + upload_offset_, k, last));
  upload_offset_ += k;
  upload_toggle_ = !upload_toggle_;
  if (last) upload_active_ = false;
}

// ---- PDOs and SYNC ----------------------------------------------------------------------------

void SimCia402Drive::on_rpdo(const CanFrame& f) noexcept {
  const std::uint32_t entries = od_.get(0x1600, 0);
  if (entries == 0) return;
  std::uint32_t size = 0;
  for (std::uint32_t i = 1; i <= entries; ++i) size += (od_.get(0x1600, static_cast<std::uint8_t>(i)) & 0xFF) / 8;
  if (f.dlc < size) {
    if (!rpdo_short_reported_) {
      rpdo_short_reported_ = true;
      emit_emcy(kEmcyPdoLength, error_register() | kErrGeneric | kErrCommunication);
    }
    return;
  }
  rpdo_short_reported_ = false;
  if (f.dlc > size && !rpdo_long_reported_) {
    rpdo_long_reported_ = true;
    emit_emcy(kEmcyPdoLengthExceeded, error_register() | kErrGeneric | kErrCommunication);
  }
  if (od_.get(0x1400, 2) <= 240) {  // synchronous: valid at the next SYNC
    rpdo_data_ = f.data;
    rpdo_pending_ = true;
  } else {
    apply_rpdo(f.data.data());
  }
}

void SimCia402Drive::apply_rpdo(const std::uint8_t* data) noexcept {
  const std::uint32_t entries = od_.get(0x1600, 0);
  std::size_t offset = 0;
  bool has_cw = false;
  std::uint16_t cw = 0;
  for (std::uint32_t i = 1; i <= entries; ++i) {
    const std::uint32_t entry = od_.get(0x1600, static_cast<std::uint8_t>(i));
    const auto index = static_cast<std::uint16_t>(entry >> 16);
    const auto sub = static_cast<std::uint8_t>(entry >> 8);
    const std::size_t bytes = (entry & 0xFF) / 8;
    std::uint32_t v = 0;
    for (std::size_t b = 0; b < bytes && offset + b < 8; ++b)
      v |= static_cast<std::uint32_t>(data[offset + b]) << (8 * b);
    offset += bytes;
    if (index == cia402::kObjControlword) {
      has_cw = true;
      cw = static_cast<std::uint16_t>(v);
    } else {
      od_.set(index, sub, v);
    }
  }
  if (has_cw) apply_controlword(cw);  // after the target: "enable operation" takes the new one
}

std::uint8_t SimCia402Drive::tpdo_build(std::uint8_t* out) noexcept {
  publish();
  const std::uint32_t entries = od_.get(0x1A00, 0);
  std::size_t offset = 0;
  for (std::uint32_t i = 1; i <= entries; ++i) {
    const std::uint32_t entry = od_.get(0x1A00, static_cast<std::uint8_t>(i));
    const std::size_t bytes = (entry & 0xFF) / 8;
    const std::uint32_t v =
        od_.get(static_cast<std::uint16_t>(entry >> 16), static_cast<std::uint8_t>(entry >> 8));
    for (std::size_t b = 0; b < bytes && offset < 8; ++b) out[offset++] = static_cast<std::uint8_t>(v >> (8 * b));
  }
  return static_cast<std::uint8_t>(offset);
}

void SimCia402Drive::tpdo_send(const std::uint8_t* data, std::uint8_t n) noexcept {
  CanFrame f;
  f.id = static_cast<std::uint16_t>(od_.get(0x1800, 1) & kCobMask);
  f.dlc = n;
  for (std::uint8_t i = 0; i < n; ++i) f.data[i] = data[i];
  send(f);
  std::memcpy(tpdo_last_.data(), data, n);
  tpdo_last_size_ = n;
  tpdo_sent_ = true;
}

void SimCia402Drive::on_sync() noexcept {
  ++syncs_;
  if (rpdo_pending_) {
    rpdo_pending_ = false;
    apply_rpdo(rpdo_data_.data());
  }
  const bool csp = mode_ == Mode::kCyclicSyncPosition;
  if (state_ == PowerState::kOperationEnabled && csp && !ramping_) {
    prev_target_ = target_;
    target_ = clamp_target(static_cast<std::int32_t>(od_.number(cia402::kObjTargetPosition, 0)));
    follow(now_);
    const std::uint32_t window = od_.get(0x6065, 0);
    const long long gap = std::llabs(static_cast<long long>(target_) - actual_);
    if (window != 0xFFFFFFFFu && gap > static_cast<long long>(window)) {
      if (following_since_ < 0) following_since_ = now_;
      following_error_ = (now_ - following_since_) * 1e3 + 1e-9 >= od_.get(0x6066, 0);
    } else {
      following_since_ = -1;
      following_error_ = false;
    }
  } else if (torque_on() && csp) {
    follow(now_);  // holding, or on a ramp
  } else {
    last_follow_ = now_;
  }
  // Synchronous TPDO1, sampled now.
  const std::uint32_t type = od_.get(0x1800, 2);
  if (!(od_.get(0x1800, 1) & cia402::kCobIdInvalid) && type <= 240) {
    std::array<std::uint8_t, 8> data{};
    const std::uint8_t n = tpdo_build(data.data());
    bool due;
    if (type == 0) {
      due = !tpdo_sent_ || n != tpdo_last_size_ || std::memcmp(data.data(), tpdo_last_.data(), n) != 0;
    } else {
      due = ++tpdo_syncs_ >= type;
      if (due) tpdo_syncs_ = 0;
    }
    if (due && n > 0) tpdo_send(data.data(), n);
  }
}

// ---- CiA 402 ----------------------------------------------------------------------------------

std::int32_t SimCia402Drive::clamp_target(std::int32_t t) noexcept {
  const std::int64_t lo = od_.number(cia402::kObjSoftwareLimits, 1);
  const std::int64_t hi = od_.number(cia402::kObjSoftwareLimits, 2);
  limit_active_ = false;
  if (lo >= hi) return t;  // 0 / 0 (factory): no limits
  if (t < lo) {
    limit_active_ = true;
    return static_cast<std::int32_t>(lo);
  }
  if (t > hi) {
    limit_active_ = true;
    return static_cast<std::int32_t>(hi);
  }
  return t;
}

void SimCia402Drive::follow(double t) noexcept {
  const double dt = last_follow_ < 0 ? 0.0 : t - last_follow_;
  last_follow_ = t;
  if (frozen_) return;
  if (source_ != nullptr && *source_) {
    actual_ = (*source_)(index_, target_, t);
  } else if (config_.lag_time_constant <= 0) {
    actual_ = target_;
  } else {
    const double alpha = 1.0 - std::exp(-dt / config_.lag_time_constant);
    const double gap = static_cast<double>(target_) - actual_;
    actual_ = saturate(actual_ + std::round(alpha * gap));
  }
}

void SimCia402Drive::enter(PowerState s) noexcept {
  if (s == PowerState::kOperationEnabled && state_ != PowerState::kOperationEnabled) {
    target_ = clamp_target(static_cast<std::int32_t>(od_.number(cia402::kObjTargetPosition, 0)));
    prev_target_ = target_;
    target_at_enable_ = target_;
    actual_at_enable_ = actual_;
    ++enable_count_;
    last_follow_ = now_;
    holding_ = false;
  }
  if (s != PowerState::kOperationEnabled) {
    following_error_ = false;
    following_since_ = -1;
  }
  if (s != PowerState::kOperationEnabled && s != PowerState::kQuickStopActive) {
    ramping_ = false;
    holding_ = false;
  }
  state_ = s;
}

void SimCia402Drive::apply_controlword(std::uint16_t cw) noexcept {
  const bool reset_edge = (cw & cia402::kCwFaultReset) && !(last_cw_ & cia402::kCwFaultReset);
  last_cw_ = cw;
  od_.set(cia402::kObjControlword, 0, cw);
  const Command c = cia402::decode_controlword(cw);
  if (c != Command::kEnableOperation) enable_refused_ = false;
  const auto try_enable = [this] {
    if (mode_ == Mode::kCyclicSyncPosition && !(interpolation_period() > 0)) {
      if (!enable_refused_) emit_emcy(kEmcyParameterError, error_register() | kErrGeneric);
      enable_refused_ = true;  // stays where it is until the command changes
      return;
    }
    enter(PowerState::kOperationEnabled);
  };
  switch (state_) {
    case PowerState::kSwitchOnDisabled:
      if (c == Command::kShutdown) enter(PowerState::kReadyToSwitchOn);
      break;
    case PowerState::kReadyToSwitchOn:
      if (c == Command::kSwitchOn || c == Command::kEnableOperation) enter(PowerState::kSwitchedOn);
      else if (c == Command::kDisableVoltage || c == Command::kQuickStop) enter(PowerState::kSwitchOnDisabled);
      break;
    case PowerState::kSwitchedOn:
      if (c == Command::kEnableOperation) try_enable();
      else if (c == Command::kShutdown) enter(PowerState::kReadyToSwitchOn);
      else if (c == Command::kDisableVoltage || c == Command::kQuickStop) enter(PowerState::kSwitchOnDisabled);
      break;
    case PowerState::kOperationEnabled:
      if (c == Command::kDisableVoltage) {
        enter(PowerState::kSwitchOnDisabled);
      } else if (c == Command::kQuickStop) {
        quick_stop();
      } else if (ramping_) {  // stopping already: a later command only changes where it ends
        if (c == Command::kShutdown) ramp_then_ = PowerState::kReadyToSwitchOn;
        else if (c == Command::kSwitchOn) ramp_then_ = PowerState::kSwitchedOn;
      } else if (c == Command::kSwitchOn) {  // disable operation, 0x605C
        const bool ramp = od_.number(cia402::kObjDisableOperationOption, 0) == 1;
        start_ramp(ramp ? od_.get(cia402::kObjProfileDeceleration, 0) : 0, PowerState::kSwitchedOn);
      } else if (c == Command::kShutdown) {  // 0x605B
        const bool ramp = od_.number(cia402::kObjShutdownOption, 0) == 1;
        start_ramp(ramp ? od_.get(cia402::kObjProfileDeceleration, 0) : 0, PowerState::kReadyToSwitchOn);
      }
      break;
    case PowerState::kQuickStopActive:
      if (c == Command::kDisableVoltage) enter(PowerState::kSwitchOnDisabled);
      else if (c == Command::kEnableOperation && holding_) try_enable();  // transition 16 (options 5, 6)
      break;
    case PowerState::kFault:
      if (reset_edge) {
        od_.set(cia402::kObjErrorCode, 0, 0);
        fault_register_ = 0;
        enter(PowerState::kSwitchOnDisabled);
        emit_emcy(cia402::kEmcyNoError, error_register());  // "error reset"
      }
      break;
    default: break;  // not ready, fault reaction: the drive moves on by itself
  }
}

void SimCia402Drive::quick_stop() noexcept {
  const std::int64_t option = od_.number(cia402::kObjQuickStopOption, 0);
  const bool profile = option == 1 || option == 5;
  const bool hold = option == 5 || option == 6;
  const std::uint32_t decel =  // option 0: disable the drive function at once (a stop of distance 0)
      option == 0 ? 0 : od_.get(profile ? cia402::kObjProfileDeceleration : cia402::kObjQuickStopDeceleration, 0);
  if (state_ != PowerState::kQuickStopActive) {
    const bool was_ramping = ramping_;
    state_ = PowerState::kQuickStopActive;  // not enter(): a ramp under way goes on from its speed
    following_error_ = false;
    following_since_ = -1;
    ramping_ = was_ramping;
  }
  start_ramp(decel, hold ? PowerState::kQuickStopActive : PowerState::kSwitchOnDisabled);
}

void SimCia402Drive::start_ramp(std::uint32_t deceleration, PowerState then) noexcept {
  const double period = interpolation_period();
  double v = 0;
  if (ramping_) {
    v = ramp_velocity_;
  } else {
    ramp_position_ = target_;
    if (mode_ == Mode::kCyclicSyncPosition && period > 0)
      v = (static_cast<double>(target_) - prev_target_) / period;
  }
  ramp_start_ = target_;
  last_ramp_velocity_ = v;
  ramp_velocity_ = v;
  ramp_deceleration_ = deceleration;
  ramp_period_ = period;
  ramp_next_ = now_ + period;
  ramp_then_ = then;
  holding_ = false;
  ramping_ = v != 0 && deceleration > 0 && period > 0;
  if (!ramping_) end_ramp();
}

void SimCia402Drive::step_ramp(double t) noexcept {
  const double speed = std::abs(ramp_velocity_) - ramp_deceleration_ * ramp_period_;
  ramp_velocity_ = speed > 0 ? std::copysign(speed, ramp_velocity_) : 0.0;
  ramp_position_ += ramp_velocity_ * ramp_period_;
  prev_target_ = target_;
  target_ = clamp_target(saturate(ramp_position_));
  follow(t);
  if (ramp_velocity_ == 0) end_ramp();
}

void SimCia402Drive::end_ramp() noexcept {
  ramping_ = false;
  prev_target_ = target_;
  const long long d = std::llabs(static_cast<long long>(target_) - ramp_start_);
  last_ramp_distance_ = d > 2147483647 ? 2147483647 : static_cast<std::int32_t>(d);
  if (ramp_then_ == PowerState::kQuickStopActive) holding_ = true;  // options 5, 6: hold under torque
  else enter(ramp_then_);
}

// ---- the drives of a bus ----------------------------------------------------------------------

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
    d.bind(bus_, &source_, i, now);
    if (!d.powered_) d.power_on();
    if (d.emcy_due_) {  // before the TPDOs: a real drive reports the fault as it happens
      d.emcy_due_ = false;
      d.emit_emcy(d.emcy_.code, d.emcy_.error_register);
    }
  }
  CanFrame f;
  for (int n = 0; n < 1024 && bus_->receive(f) == CanStatus::kOk; ++n)
    for (std::size_t i = 0; i < count_; ++i) drives_[i].on_frame(f);
  for (std::size_t i = 0; i < count_; ++i) drives_[i].tick();
}

}  // namespace coweld::sim
