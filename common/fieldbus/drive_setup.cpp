#include "common/fieldbus/drive_setup.hpp"

#include "common/fieldbus/cia402.hpp"

#include <cmath>

namespace coweld::cia402 {

const char* to_string(ObjType t) noexcept {
  switch (t) {
    case ObjType::kU8: return "u8";
    case ObjType::kI8: return "i8";
    case ObjType::kU16: return "u16";
    case ObjType::kI16: return "i16";
    case ObjType::kU32: return "u32";
    case ObjType::kI32: return "i32";
  }
  return "?";
}

std::uint16_t cia306_type(ObjType t) noexcept {
  switch (t) {
    case ObjType::kI8: return 0x0002;
    case ObjType::kI16: return 0x0003;
    case ObjType::kI32: return 0x0004;
    case ObjType::kU8: return 0x0005;
    case ObjType::kU16: return 0x0006;
    case ObjType::kU32: return 0x0007;
  }
  return 0;
}

bool DriveObjectList::add(std::uint16_t index, std::uint8_t sub, ObjType type, std::uint32_t value) noexcept {
  if (count == items.size()) return false;
  items[count++] = ObjWrite{index, sub, type, value};
  return true;
}

int DriveObjectList::find_last(std::uint16_t index, std::uint8_t sub) const noexcept {
  for (std::size_t i = count; i-- > 0;)
    if (items[i].index == index && items[i].sub == sub) return static_cast<int>(i);
  return -1;
}

bool DriveObjectList::set(std::uint16_t index, std::uint8_t sub, ObjType type, std::uint32_t value) noexcept {
  const int i = find_last(index, sub);
  if (i < 0) return add(index, sub, type, value);
  items[static_cast<std::size_t>(i)].type = type;
  items[static_cast<std::size_t>(i)].value = value;
  return true;
}

bool DriveObjectList::is_final(std::size_t i) const noexcept {
  return i < count && find_last(items[i].index, items[i].sub) == static_cast<int>(i);
}

bool interpolation_period(double period, std::uint8_t& value, std::int8_t& index) noexcept {
  if (!(period > 0) || period > 255.0) return false;
  for (int e = 0; e >= -6; --e) {
    const double v = period / std::pow(10.0, e);
    const double r = std::round(v);
    if (r > 255.0) return false;  // finer exponents only grow the value
    if (r >= 1.0 && std::abs(v - r) * std::pow(10.0, e) < 1e-7) {
      value = static_cast<std::uint8_t>(r);
      index = static_cast<std::int8_t>(e);
      return true;
    }
  }
  return false;
}

namespace {

bool ms_u16(double s, std::uint16_t& out) noexcept {
  const double ms = std::round(s * 1e3);
  if (!(ms >= 0) || ms > 65535.0) return false;
  out = static_cast<std::uint16_t>(ms);
  return true;
}

/// CiA 301 PDO remapping: COB-ID invalid, count 0, entries, count, COB-ID valid.
bool add_pdo(DriveObjectList& l, std::uint16_t comm, std::uint16_t map, std::uint16_t cob,
             std::uint32_t entry1, std::uint32_t entry2) noexcept {
  bool ok = l.add(comm, 1, ObjType::kU32, kCobIdInvalid | cob);
  ok = ok && l.add(comm, 2, ObjType::kU8, 1);  // synchronous, every SYNC
  ok = ok && l.add(map, 0, ObjType::kU8, 0);
  ok = ok && l.add(map, 1, ObjType::kU32, entry1);
  ok = ok && l.add(map, 2, ObjType::kU32, entry2);
  ok = ok && l.add(map, 0, ObjType::kU8, 2);
  ok = ok && l.add(comm, 1, ObjType::kU32, cob);
  return ok;
}

}  // namespace

bool default_drive_setup(const DriveSetupParams& p, DriveObjectList& out) noexcept {
  out = DriveObjectList{};
  if (!valid_node(p.node) || !valid_node(p.master_node) || p.node == p.master_node) return false;
  std::uint8_t ip_value = 0;
  std::int8_t ip_index = 0;
  if (!interpolation_period(p.period, ip_value, ip_index)) return false;
  const double period_us = std::round(p.period * 1e6);
  if (period_us > 4294967295.0) return false;
  std::uint16_t hb_ms = 0;
  std::uint16_t consumer_ms = 0;
  if (!ms_u16(p.heartbeat_period, hb_ms) || !ms_u16(p.master_heartbeat_timeout, consumer_ms)) return false;
  if (p.heartbeat_period > 0 && hb_ms == 0) return false;
  if (p.master_heartbeat_timeout > 0 && consumer_ms == 0) return false;

  bool ok = add_pdo(out, kObjRpdo1Comm, kObjRpdo1Map, cob_rpdo1(p.node), pdo_map_entry(kObjControlword, 0, 16),
                    pdo_map_entry(kObjTargetPosition, 0, 32));
  ok = ok && add_pdo(out, kObjTpdo1Comm, kObjTpdo1Map, cob_tpdo1(p.node), pdo_map_entry(kObjStatusword, 0, 16),
                     pdo_map_entry(kObjPositionActual, 0, 32));
  ok = ok && out.add(kObjCyclePeriod, 0, ObjType::kU32, static_cast<std::uint32_t>(period_us));
  ok = ok && out.add(kObjProducerHeartbeat, 0, ObjType::kU16, hb_ms);
  ok = ok && out.add(kObjConsumerHeartbeat, 1, ObjType::kU32,
                     consumer_ms == 0 ? 0u : (static_cast<std::uint32_t>(p.master_node) << 16 | consumer_ms));
  ok = ok && out.add(kObjInterpolationPeriod, 1, ObjType::kU8, ip_value);
  ok = ok && out.add(kObjInterpolationPeriod, 2, ObjType::kI8, obj_bits(ObjType::kI8, ip_index));
  ok = ok && out.add(kObjAbortConnection, 0, ObjType::kI16, obj_bits(ObjType::kI16, p.abort_connection_option));
  ok = ok && out.add(kObjQuickStopOption, 0, ObjType::kI16, obj_bits(ObjType::kI16, p.quick_stop_option));
  ok = ok && out.add(kObjDisableOperationOption, 0, ObjType::kI16,
                     obj_bits(ObjType::kI16, p.disable_operation_option));
  if (p.quick_stop_deceleration > 0)
    ok = ok && out.add(kObjQuickStopDeceleration, 0, ObjType::kU32, p.quick_stop_deceleration);
  if (p.profile_deceleration > 0)
    ok = ok && out.add(kObjProfileDeceleration, 0, ObjType::kU32, p.profile_deceleration);
  if (p.following_window > 0) {
    ok = ok && out.add(kObjFollowingWindow, 0, ObjType::kU32, p.following_window);
    ok = ok && out.add(kObjFollowingTimeout, 0, ObjType::kU16, p.following_timeout_ms);
  }
  if (p.limits) {
    if (p.limit_min >= p.limit_max) return false;
    ok = ok && out.add(kObjSoftwareLimits, 1, ObjType::kI32, obj_bits(ObjType::kI32, p.limit_min));
    ok = ok && out.add(kObjSoftwareLimits, 2, ObjType::kI32, obj_bits(ObjType::kI32, p.limit_max));
  }
  ok = ok && out.add(kObjModesOfOperation, 0, ObjType::kI8, static_cast<std::uint32_t>(Mode::kCyclicSyncPosition));
  return ok;
}

}  // namespace coweld::cia402
