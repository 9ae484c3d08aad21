#include "firmware/app/fw_config.hpp"

#include "firmware/fieldbus/axis_limits.hpp"

#include "firmware/app/eds_file.hpp"

#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "common/files/robot_file.hpp"
#include "common/files/yaml_reader.hpp"
#include "common/link/signing.hpp"

#include <arpa/inet.h>

#include <algorithm>

#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <stdexcept>
#include <string>
#include <utility>

namespace coweld::fw {
namespace fs = std::filesystem;

const char* to_string(CanKind k) noexcept {
  switch (k) {
    case CanKind::kInproc: return "inproc";
    case CanKind::kSocketcan: return "socketcan";
    case CanKind::kUdp: return "udp";
  }
  return "?";
}

CanBusLoadConfig bus_load_config(const FwRobotConfig& robot) {
  CanBusLoadConfig c;
  switch (robot.can.kind) {
    case CanKind::kSocketcan: c.bus = robot.can.interface; break;
    case CanKind::kUdp: c.bus = "udp:" + std::to_string(robot.can.local_port); break;
    case CanKind::kInproc: c.bus = "inproc:" + robot.name; break;
  }
  c.axes = kAxes;
  c.bitrate = robot.can.bitrate;
  c.heartbeat_period =
      robot.heartbeat_timeout > 0 ? robot.heartbeat_timeout / kHeartbeatsPerTimeout : 0.0;
  return c;
}

namespace {

constexpr std::string_view kFormat = "coweld-fw/1";
constexpr std::size_t kMaxRobots = 8;

std::string ms(double seconds) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3f ms", 1e3 * seconds);
  return b;
}

// A relative path in the config is relative to the config's own folder, so that a config and
// its key file can be copied together anywhere.
fs::path relative_to(const fs::path& dir, const std::string& ref) {
  const fs::path p(ref);
  return p.is_absolute() ? p : (dir / p).lexically_normal();
}

fs::path resolve_model(const YamlValue& model, const fs::path& dir) {
  const std::string ref = model.text();
  const fs::path given(ref);
  if (given.is_absolute()) {
    if (fs::is_regular_file(given)) return given;
    model.fail("robot file '" + ref + "' does not exist");
  }
  // Next to the config, then the shipped layout (controllers/ beside robots/), then by name.
  for (const fs::path& p : {dir / given, dir / (ref + ".yaml"), dir / ".." / "robots" / given,
                            dir / ".." / "robots" / (ref + ".yaml")}) {
    if (fs::is_regular_file(p)) return p.lexically_normal();
  }
  try {
    return resolve_robot_file(ref);
  } catch (const std::runtime_error& e) {
    model.fail(std::string("unknown robot model: ") + e.what() + "; also looked in " +
               dir.string());
  }
}

fs::path resolve_sim_cell(const YamlValue& cell, const fs::path& dir) {
  const std::string ref = cell.text();
  const fs::path given(ref);
  if (given.is_absolute()) {
    if (fs::is_regular_file(given)) return given;
    cell.fail("cell file '" + ref + "' does not exist");
  }
  for (const fs::path& p : {dir / given, dir / ".." / "cells" / given, data_dir() / "cells" / given}) {
    if (fs::is_regular_file(p)) return p.lexically_normal();
  }
  const std::string name = given.extension() == ".yaml" && !given.has_parent_path()
                               ? given.stem().string()
                               : ref;
  try {
    return resolve_cell_file(name);
  } catch (const std::runtime_error& e) {
    cell.fail(std::string("no such cell: ") + e.what() + "; also looked in " + dir.string());
  }
}

PublicKey to_public_key(const std::vector<std::uint8_t>& bytes) {
  PublicKey key{};
  std::copy(bytes.begin(), bytes.end(), key.begin());
  return key;
}

// host_public_key: 64 hex characters, parsed as key files are (common/link/signing.hpp).
PublicKey parse_inline_key(const YamlValue& v) {
  try {
    return to_public_key(parse_key_hex(v.text(), kPublicKeySize));
  } catch (const std::runtime_error& e) {
    v.fail(e.what());
  }
}

// host_public_key_file: read by the host's own key-file reader (common/link/signing.hpp: one
// line of hex, as `coweld key gen` writes it); its message gets this file, line and key.
PublicKey read_host_key_file(const YamlValue& v, const fs::path& dir) {
  const fs::path file = relative_to(dir, v.text());
  if (!fs::is_regular_file(file)) {
    v.fail("key file '" + file.string() +
           "' does not exist (a relative path is relative to this config's folder)");
  }
  try {
    return to_public_key(read_key_file(file, kPublicKeySize));
  } catch (const std::runtime_error& e) {
    v.fail(e.what());
  }
}

// controller_secret_key_file: the controller's own secret key (it signs its answers), read by
// the host's secret-key reader (common/link/signing.hpp read_secret_key_file: one line of hex,
// refused when group or others may read it); its message gets this file, line and key.
SecretKey read_controller_key_file(const YamlValue& v, const fs::path& dir) {
  const fs::path file = relative_to(dir, v.text());
  if (!fs::is_regular_file(file)) {
    v.fail("key file '" + file.string() +
           "' does not exist (a relative path is relative to this config's folder; coweld key gen --controller "
           "makes one, tools/flash --controller-key installs it)");
  }
  try {
    return read_secret_key_file(file);
  } catch (const std::runtime_error& e) {
    v.fail(e.what());
  }
}

FwCanConfig read_can(const YamlValue& c, bool sim) {
  FwCanConfig can;
  const YamlValue kind = c.at("kind");
  const std::string k = kind.choice({"inproc", "socketcan", "udp"});
  if (k == "inproc") {
    c.allow_keys({"kind", "bitrate"});
    can.kind = CanKind::kInproc;
    if (!sim) kind.fail("'inproc' is the simulated board's bus: add a 'sim' section or use socketcan or udp");
  } else if (k == "socketcan") {
    c.allow_keys({"kind", "interface", "bitrate"});
    can.kind = CanKind::kSocketcan;
    const YamlValue iface = c.at("interface");
    can.interface = iface.text();
    // IFNAMSIZ is 16 including the terminator.
    if (can.interface.size() > 15) iface.fail("an interface name has at most 15 characters");
  } else {
    c.allow_keys({"kind", "local_port", "remote", "bitrate"});
    can.kind = CanKind::kUdp;
    can.local_port = static_cast<std::uint16_t>(c.at("local_port").integer_in(1, 65535));
    const YamlValue remote = c.at("remote");
    can.remote = remote.text();
    const auto colon = can.remote.rfind(':');
    bool ok = colon != std::string::npos && colon > 0 && colon + 1 < can.remote.size();
    if (ok) {
      const std::string port = can.remote.substr(colon + 1);
      ok = port.size() <= 5 && port.find_first_not_of("0123456789") == std::string::npos &&
           std::stoi(port) >= 1 && std::stoi(port) <= 65535;
    }
    if (!ok) remote.fail("expected \"address:port\" (e.g. \"127.0.0.1:20000\"), got '" + can.remote + "'");
  }
  // Classic CAN: 10 kbit/s .. 1 Mbit/s.
  if (const auto b = c.find("bitrate")) can.bitrate = b->number_in(10e3, 1e6);
  return can;
}

FwFtConfig read_ft(const YamlValue& f, bool sim) {
  f.allow_keys({"address", "port", "counts_per_force", "counts_per_torque", "rate"});
  FwFtConfig ft;
  if (const auto a = f.find("address")) {
    ft.address = a->text();
    in_addr addr{};
    if (inet_pton(AF_INET, ft.address.c_str(), &addr) != 1) {
      a->fail("expected an IPv4 address such as 192.168.1.10, got '" + ft.address + "'");
    }
  }
  const YamlValue port = f.at("port");
  ft.port = static_cast<std::uint16_t>(port.integer_in(0, 65535));
  if (ft.port == 0 && !sim) port.fail("port 0 (the simulated sensor) needs a 'sim' section");
  if (const auto v = f.find("counts_per_force")) ft.counts_per_force = v->positive();
  if (const auto v = f.find("counts_per_torque")) ft.counts_per_torque = v->positive();
  if (const auto v = f.find("rate")) ft.rate = v->number_in(1.0, 10000.0);
  return ft;
}

cia402::ObjType read_obj_type(const YamlValue& v) {
  const std::string t = v.choice({"u8", "i8", "u16", "i16", "u32", "i32"});
  using cia402::ObjType;
  return t == "u8" ? ObjType::kU8 : t == "i8" ? ObjType::kI8 : t == "u16" ? ObjType::kU16
       : t == "i16" ? ObjType::kI16 : t == "u32" ? ObjType::kU32 : ObjType::kI32;
}

// One object of the drives section: [index, sub, type, value].
cia402::ObjWrite read_drive_object(const YamlValue& v) {
  const auto parts = v.items(4, 4);
  cia402::ObjWrite w;
  w.index = static_cast<std::uint16_t>(parts[0].integer_in(0x1000, 0xFFFF));
  w.sub = static_cast<std::uint8_t>(parts[1].integer_in(0, 255));
  w.type = read_obj_type(parts[2]);
  const std::uint8_t n = cia402::size_of(w.type);
  const bool is_signed = w.type == cia402::ObjType::kI8 || w.type == cia402::ObjType::kI16 ||
                         w.type == cia402::ObjType::kI32;
  const long long lo = is_signed ? -(1ll << (8 * n - 1)) : 0;
  const long long hi = is_signed ? (1ll << (8 * n - 1)) - 1 : (1ll << (8 * n)) - 1;
  w.value = cia402::obj_bits(w.type, parts[3].integer_in(lo, hi));
  if (w.index < 0x2000 && w.index != cia402::kObjCyclePeriod && w.index != cia402::kObjProducerHeartbeat &&
      w.index != cia402::kObjConsumerHeartbeat)
    parts[0].fail("the communication objects below 0x2000 are the controller's to write (PDO mapping, "
                  "identity): only 0x1006, 0x1016, 0x1017 may be given here");
  return w;
}

std::uint32_t read_u32(const YamlValue& v) { return static_cast<std::uint32_t>(v.integer_in(0, 0xFFFFFFFFll)); }

FwDrivesConfig read_drives(const YamlValue& d, const std::array<std::uint8_t, kAxes>& nodes, const fs::path& dir) {
  d.allow_keys({"identity", "objects", "check_units", "parking", "parking_tolerance", "master_node",
                "master_heartbeat_period", "eds"});
  FwDrivesConfig c;
  if (const auto id = d.find("identity")) {
    id->allow_keys({"device_type", "vendor", "product", "revision"});
    if (const auto v = id->find("device_type")) {
      c.identity.device_type = read_u32(*v);
      if ((c.identity.device_type & 0xFFFF) != cia402::kDeviceProfile402)
        v->fail("the low 16 bits of 0x1000 are the device profile: 0x0192 (CiA 402) for a drive");
    }
    if (const auto v = id->find("vendor")) c.identity.vendor = read_u32(*v);
    if (const auto v = id->find("product")) c.identity.product = read_u32(*v);
    if (const auto v = id->find("revision")) c.identity.revision = read_u32(*v);
  }
  if (const auto o = d.find("objects")) {
    for (const YamlValue& item : o->items(0, cia402::kMaxDriveObjects)) c.objects.push_back(read_drive_object(item));
  }
  if (const auto v = d.find("check_units")) c.check_units = v->boolean();
  if (const auto v = d.find("parking")) c.parking = v->joints();
  if (const auto v = d.find("parking_tolerance")) c.parking_tolerance = v->number_in(1e-4, 1.0);
  if (const auto v = d.find("master_node")) {
    c.master_node = static_cast<std::uint8_t>(v->integer_in(1, 127));
    for (std::size_t a = 0; a < nodes.size(); ++a)
      if (nodes[a] == c.master_node)
        v->fail("node " + std::to_string(c.master_node) + " is joint " + std::to_string(a + 1) +
                "'s drive: the controller's heartbeat needs an id of its own");
  }
  if (const auto v = d.find("master_heartbeat_period")) c.master_heartbeat_period = v->number_in(0.0, 10.0);
  if (const auto v = d.find("eds")) {
    const fs::path p = fs::path(v->text()).is_absolute() ? fs::path(v->text()) : dir / v->text();
    if (!fs::exists(p)) v->fail("EDS file '" + p.string() + "' does not exist (a relative path is relative to this config's folder)");
    c.eds = p;
    EdsFile eds;
    try {
      eds = read_eds_file(p);
    } catch (const std::runtime_error& e) {
      v->fail(e.what());
    }
    const auto id = d.find("identity");
    if (!(id && id->find("vendor")) && eds.vendor != 0) c.identity.vendor = eds.vendor;
    if (!(id && id->find("product")) && eds.product != 0) c.identity.product = eds.product;
  }
  return c;
}

// The drives' bring-up script (every object written and read) against their EDS.
void check_drives_against_eds(const YamlValue& where, const CanopenMasterConfig& c, const fs::path& file) {
  const EdsFile eds = read_eds_file(file);
  std::vector<EdsUse> uses;
  BringUpScript script;
  for (std::size_t a = 0; a < c.axis_count; ++a) {
    if (!make_bring_up_script(c.axes[a], script)) where.fail("axis " + std::to_string(a + 1) + ": the bring-up script does not fit");
    for (std::size_t k = 0; k < script.count; ++k) {
      const ScriptStep& st = script.steps[k];
      const bool seen = std::any_of(uses.begin(), uses.end(), [&](const EdsUse& u) {
        return u.index == st.index && u.sub == st.sub && u.write == st.write;
      });
      if (!seen) uses.push_back(EdsUse{st.index, st.sub, st.type, st.write});
    }
  }
  const std::vector<std::string> problems = check_against_eds(eds, uses);
  if (problems.empty()) return;
  std::string text = std::to_string(problems.size()) + " of the " + std::to_string(uses.size()) +
                     " objects the controller uses disagree with " + file.string() + ":";
  for (const std::string& p : problems) text += "\n  " + p;
  where.fail(text);
}

FwRobotConfig read_robot(const YamlValue& r, const fs::path& dir, bool sim, double period,
                         const FwSafetyConfig& safety) {
  r.allow_keys({"name", "model", "can", "nodes", "counts_per_rad", "zero_counts",
                "heartbeat_timeout", "zero_calibrated", "drives", "ft"});
  FwRobotConfig robot;
  robot.name = r.at("name").text();
  const YamlValue model = r.at("model");
  robot.model_name = model.text();
  robot.model = load_robot_file(resolve_model(model, dir));
  robot.can = read_can(r.at("can"), sim);

  const YamlValue nodes = r.at("nodes");
  const auto node_items = nodes.items(kAxes, kAxes);
  for (std::size_t i = 0; i < node_items.size(); ++i) {
    robot.nodes[i] = static_cast<std::uint8_t>(node_items[i].integer_in(1, 127));
    for (std::size_t j = 0; j < i; ++j) {
      if (robot.nodes[j] == robot.nodes[i]) {
        node_items[i].fail("node " + std::to_string(robot.nodes[i]) + " is also joint " +
                           std::to_string(j + 1) + "'s: each drive on a bus needs its own node id");
      }
    }
  }

  const YamlValue cpr = r.at("counts_per_rad");
  const auto cpr_items = cpr.items(kAxes, kAxes);
  for (int i = 0; i < kAxes; ++i) {
    const auto k = static_cast<std::size_t>(i);
    robot.counts_per_rad[i] = cpr_items[k].number();
    if (robot.counts_per_rad[i] == 0.0) cpr_items[k].fail("must be non-zero (its sign sets the direction)");
  }
  const auto zc_items = r.find("zero_counts");
  if (zc_items) {
    const auto items = zc_items->items(kAxes, kAxes);
    for (std::size_t i = 0; i < items.size(); ++i) {
      robot.zero_counts[i] = static_cast<std::int32_t>(items[i].integer_in(
          std::numeric_limits<std::int32_t>::min(), std::numeric_limits<std::int32_t>::max()));
    }
  }
  // CSP targets are 32-bit counts: the whole joint range must map into them.
  for (int i = 0; i < kAxes; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const double reach = std::max(std::abs(robot.model.limits.lower[i]), std::abs(robot.model.limits.upper[i]));
    const double extreme = std::abs(robot.counts_per_rad[i]) * reach + std::abs(static_cast<double>(robot.zero_counts[k]));
    if (extreme > static_cast<double>(std::numeric_limits<std::int32_t>::max())) {
      cpr_items[k].fail("joint " + std::to_string(i + 1) + "'s range (" + std::to_string(reach) +
                        " rad) at this scaling needs " + std::to_string(extreme) +
                        " counts, beyond a 32-bit position");
    }
  }

  if (const auto h = r.find("heartbeat_timeout")) {
    robot.heartbeat_timeout = h->non_negative();
    if (robot.heartbeat_timeout > 0 && robot.heartbeat_timeout < 2.0 * period) {
      h->fail("must be 0 (not monitored) or at least two cycles (" + ms(2.0 * period) + ")");
    }
  }
  robot.zero_calibrated = robot.can.kind == CanKind::kInproc;  // the simulated drives' zeros are exact
  if (const auto z = r.find("zero_calibrated")) robot.zero_calibrated = z->boolean();
  if (const auto d = r.find("drives")) robot.drives = read_drives(*d, robot.nodes, dir);
  CanopenMasterConfig bus;
  try {
    bus = canopen_config(robot, period, safety);
  } catch (const std::runtime_error& e) {
    (r.find("drives") ? *r.find("drives") : r).fail(e.what());
  }
  if (robot.drives.eds) check_drives_against_eds(r.at("drives").at("eds"), bus, *robot.drives.eds);
  if (const auto f = r.find("ft")) {
    robot.ft = read_ft(*f, sim);
    // At least one sample must arrive within the F/T timeout, or the sensor always times out.
    const double sample = 1.0 / robot.ft->rate;
    if (sample > safety.ft_timeout_cycles * period) {
      f->at("rate").fail(std::to_string(robot.ft->rate) + " Hz is one sample every " + ms(sample) +
                         ", longer than the F/T timeout of " + std::to_string(safety.ft_timeout_cycles) +
                         " cycles (" + ms(safety.ft_timeout_cycles * period) + ")");
    }
  }
  return robot;
}

// A number for every joint, or a list of six, each within [lo, hi].
Joints per_joint(const YamlValue& v, double lo, double hi) {
  if (!v.is_sequence()) return Joints::Constant(v.number_in(lo, hi));
  const auto items = v.items(kAxes, kAxes);
  Joints j;
  for (int a = 0; a < kAxes; ++a) j[a] = items[static_cast<std::size_t>(a)].number_in(lo, hi);
  return j;
}

FwSafetyConfig read_safety(const YamlValue& s) {
  s.allow_keys({"speed_factor", "following_window", "following_window_at_speed", "position_margin",
                "ft_timeout_cycles", "drive_timeout_cycles"});
  FwSafetyConfig c;
  if (const auto v = s.find("speed_factor")) {
    c.speed_factor = v->number_in(0.0, 1.0);
    if (!(c.speed_factor > 0)) v->fail("must be > 0 (a factor on the data-sheet joint speeds)");
  }
  const auto rest = s.find("following_window");
  const auto fast = s.find("following_window_at_speed");
  if (rest) c.following_window = per_joint(*rest, 1e-5, 0.5);
  // Without its own value the window at speed keeps the default's growth over the floor.
  c.following_window_at_speed = fast ? per_joint(*fast, 1e-5, 0.5)
                                     : (c.following_window + Joints::Constant(0.03)).cwiseMin(0.5);
  for (int a = 0; a < kAxes; ++a) {
    if (c.following_window_at_speed[a] < c.following_window[a]) {
      (fast ? *fast : *rest)
          .fail("joint " + std::to_string(a + 1) + ": the window at speed (" +
                std::to_string(c.following_window_at_speed[a]) + " rad) is narrower than at standstill (" +
                std::to_string(c.following_window[a]) + " rad); it may only grow with speed");
    }
  }
  if (const auto v = s.find("position_margin")) c.position_margin = v->number_in(0.0, 0.2);
  if (const auto v = s.find("ft_timeout_cycles")) c.ft_timeout_cycles = static_cast<std::uint32_t>(v->integer_in(1, 1000));
  if (const auto v = s.find("drive_timeout_cycles")) c.drive_timeout_cycles = static_cast<std::uint32_t>(v->integer_in(1, 1000));
  return c;
}

FwRtConfig read_rt(const YamlValue& r) {
  r.allow_keys({"priority", "cpu", "lock_memory"});
  FwRtConfig c;
  if (const auto v = r.find("priority")) c.priority = static_cast<int>(v->integer_in(1, 99));
  if (const auto v = r.find("cpu")) c.cpu = static_cast<int>(v->integer_in(-1, 1023));
  if (const auto v = r.find("lock_memory")) c.lock_memory = v->boolean();
  return c;
}

// One bus per robot: two robots on one interface or port would share its bandwidth, which the
// per-robot load check does not count.
void check_distinct_buses(const std::vector<FwRobotConfig>& robots, const std::vector<YamlValue>& items) {
  for (std::size_t i = 0; i < robots.size(); ++i) {
    for (std::size_t j = 0; j < i; ++j) {
      const FwCanConfig& a = robots[i].can;
      const FwCanConfig& b = robots[j].can;
      if (a.kind == CanKind::kInproc || a.kind != b.kind) continue;
      const bool same = a.kind == CanKind::kSocketcan ? a.interface == b.interface
                                                     : a.local_port == b.local_port;
      if (same) {
        items[i].at("can").fail("robot '" + robots[i].name + "' uses the same bus as robot '" +
                                robots[j].name + "' (" + bus_load_config(robots[i]).bus +
                                "): one CAN bus per robot");
      }
    }
  }
}

void check_against_cell(const YamlValue& where, const fs::path& cell_file,
                        const std::vector<FwRobotConfig>& robots, const std::vector<YamlValue>& items) {
  const CellModel cell = load_cell_file(cell_file);
  auto list = [](auto&& names) {
    std::string s;
    for (const auto& n : names) s += (s.empty() ? "" : ", ") + n;
    return s;
  };
  std::vector<std::string> mine, theirs;
  for (const auto& r : robots) mine.push_back(r.name + " (" + r.model.name + ")");
  for (const auto& r : cell.robots) theirs.push_back(r.name + " (" + r.model.name + ")");
  if (mine != theirs) {
    where.fail("the cell's robots are " + list(theirs) + " but this config has " + list(mine) +
               " (same names and models in the same order)");
  }
  for (std::size_t i = 0; i < robots.size(); ++i) {
    if (cell.robots[i].role == RobotRole::kTransfer && !robots[i].ft) {
      items[i].fail("robot '" + robots[i].name + "' is a transfer robot in " + cell_file.string() +
                    ": it needs its wrist F/T sensor ('ft')");
    }
  }
}

// One signal of the io section: `bit` or {bit: N, invert: true}.
IoBit read_io_bit(const YamlValue& v, std::uint8_t bytes, const char* image) {
  IoBit b;
  if (v.is_map()) {
    v.allow_keys({"bit", "invert"});
    if (const auto inv = v.find("invert")) b.invert = inv->boolean();
  }
  // A fresh value, never an assignment: assigning a YAML::Node writes into the node it refers to.
  const YamlValue bit = v.is_map() ? v.at("bit") : v;
  const long long n = bit.integer_in(0, kIoMaxBits - 1);
  if (n >= 8 * bytes) {
    bit.fail("bit " + std::to_string(n) + " is beyond the " + std::to_string(8 * bytes) + " " + image + " bits of " +
             std::to_string(bytes) + " byte" + (bytes == 1 ? "" : "s") + " (" + image + "_bytes)");
  }
  b.bit = static_cast<std::int8_t>(n);
  return b;
}

// outputs / inputs: a map from signal names to bits. The names are fixed words or
// `<word>.<robot>`; each bit is used once in its image.
void read_io_map(const YamlValue& map, bool outputs, std::uint8_t bytes, const std::vector<FwRobotConfig>& robots,
                 Cia401IoConfig& m) {
  if (!map.is_map()) map.fail("expected a map from signal names to bits");
  const char* image = outputs ? "output" : "input";
  const std::string per_robot = outputs ? "gripper." : "collision.";
  std::vector<std::pair<std::string, int>> used;  // name, bit
  std::vector<std::string> names;
  for (auto it = map.node().begin(); it != map.node().end(); ++it) {
    const YAML::Node k = it->first;
    const std::string name = k.IsScalar() ? k.Scalar() : std::string();
    const YamlValue v = map.at(name);
    const std::string key = map.path() + "." + name;
    for (const auto& n : names) {
      if (n == name) {
        throw FileError(map.file(), k.Mark().line + 1, k.Mark().column + 1, key, "signal '" + name + "' given twice");
      }
    }
    names.push_back(name);
    IoBit* slot = nullptr;
    if (outputs && name == "clamp") {
      slot = &m.clamp;
    } else if (outputs && name == "arc") {
      slot = &m.arc;
    } else if (!outputs && name == "part_present") {
      slot = &m.part_present;
    } else if (!outputs && name == "estop_chain_ok") {
      slot = &m.estop_chain_ok;
    } else if (name.rfind(per_robot, 0) == 0) {
      const std::string robot = name.substr(per_robot.size());
      std::string known;
      for (std::size_t r = 0; r < robots.size(); ++r) {
        if (robots[r].name == robot) slot = outputs ? &m.gripper[r] : &m.collision[r];
        known += (known.empty() ? "" : ", ") + robots[r].name;
      }
      if (slot == nullptr) v.fail("unknown robot '" + robot + "' (this config's robots: " + known + ")");
    } else {
      v.fail("unknown " + std::string(image) + " '" + name + "' (allowed: " +
             (outputs ? "gripper.<robot>, clamp, arc" : "part_present, estop_chain_ok, collision.<robot>") + ")");
    }
    *slot = read_io_bit(v, bytes, image);
    if (slot->invert && (slot == &m.arc || slot == &m.estop_chain_ok)) {
      v.fail(std::string("'") + name + "' must be active-high (no invert): " +
             (slot == &m.arc ? "a module powering up with its outputs at 0 must not enable the arc"
                             : "a broken wire must read as an open E-stop chain"));
    }
    for (const auto& [other, bit] : used) {
      if (bit == slot->bit) {
        v.fail(std::string(image) + " bit " + std::to_string(bit) + " is also '" + other + "''s: one signal per bit");
      }
    }
    used.emplace_back(name, slot->bit);
  }
}

std::uint32_t cycles_for(double seconds, double period) {
  // Clamped before the conversion: a double beyond the type's range converts undefined.
  return static_cast<std::uint32_t>(std::clamp(std::ceil(seconds / period - 1e-9), 2.0, 4294967295.0));
}

FwIoConfig read_io(const YamlValue& io, const std::vector<FwRobotConfig>& robots, double period) {
  io.allow_keys({"can", "node", "output_bytes", "input_bytes", "heartbeat_timeout_cycles", "input_timeout_cycles",
                 "configure_node", "heartbeat_producer_ms", "tpdo_event_timer_ms", "rpdo_deadline_ms", "outputs",
                 "inputs"});
  FwIoConfig c;
  const YamlValue can = io.at("can");
  if (can.is_map() && can.has("kind") && can.at("kind").text() != "socketcan") {
    can.at("kind").fail("the I/O module's bus must be socketcan (the linux board's CAN interfaces)");
  }
  c.can = read_can(can, false);
  for (const auto& r : robots) {
    if (r.can.kind == CanKind::kSocketcan && r.can.interface == c.can.interface) {
      can.fail("interface " + c.can.interface + " is robot '" + r.name +
               "''s bus: its CANopen master reads every frame there; the I/O module needs a bus of its own");
    }
  }
  Cia401IoConfig& m = c.module;
  m.node = static_cast<std::uint8_t>(io.at("node").integer_in(1, 127));
  if (const auto v = io.find("output_bytes")) m.output_bytes = static_cast<std::uint8_t>(v->integer_in(1, 8));
  if (const auto v = io.find("input_bytes")) m.input_bytes = static_cast<std::uint8_t>(v->integer_in(1, 8));
  m.heartbeat_timeout_cycles = cycles_for(0.2, period);
  m.input_timeout_cycles = cycles_for(0.1, period);
  const auto hb = io.find("heartbeat_timeout_cycles");
  const auto in = io.find("input_timeout_cycles");
  if (hb) m.heartbeat_timeout_cycles = static_cast<std::uint32_t>(hb->integer_in(2, 100000));
  if (in) m.input_timeout_cycles = static_cast<std::uint32_t>(in->integer_in(2, 100000));
  m.nmt_retry_cycles = cycles_for(0.05, period);
  m.sdo_timeout_cycles = cycles_for(0.05, period);
  if (const auto v = io.find("configure_node")) m.configure_node = v->boolean();
  // The module's timers: a quarter of the heartbeat timeout, half the input timeout.
  const double hb_s = m.heartbeat_timeout_cycles * period;
  const double in_s = m.input_timeout_cycles * period;
  m.heartbeat_producer_ms = static_cast<std::uint16_t>(std::clamp(std::floor(250.0 * hb_s), 1.0, 65535.0));
  m.tpdo_event_timer_ms = static_cast<std::uint16_t>(std::clamp(std::floor(500.0 * in_s), 1.0, 65535.0));
  const auto hp = io.find("heartbeat_producer_ms");
  const auto et = io.find("tpdo_event_timer_ms");
  if (hp) m.heartbeat_producer_ms = static_cast<std::uint16_t>(hp->integer_in(1, 65535));
  if (et) m.tpdo_event_timer_ms = static_cast<std::uint16_t>(et->integer_in(1, 65535));
  // A timer at least as long as the timeout watching it trips the E-stop in normal running.
  if (!(m.heartbeat_producer_ms * 1e-3 < hb_s)) {
    (hp ? *hp : hb ? *hb : io).fail("the module's heartbeat (" + std::to_string(m.heartbeat_producer_ms) +
                                    " ms) must be shorter than the heartbeat timeout (" +
                                    std::to_string(m.heartbeat_timeout_cycles) + " cycles, " + ms(hb_s) + ")");
  }
  if (!(m.tpdo_event_timer_ms * 1e-3 < in_s)) {
    (et ? *et : in ? *in : io).fail("the module's TPDO1 event timer (" + std::to_string(m.tpdo_event_timer_ms) +
                                    " ms) must be shorter than the input timeout (" +
                                    std::to_string(m.input_timeout_cycles) + " cycles, " + ms(in_s) + ")");
  }

  // The module's deadline for our RPDO1: five cycles by default; at least two, or a normal
  // cycle's jitter would trip it.
  m.rpdo_deadline_ms = static_cast<std::uint16_t>(std::clamp(std::ceil(5000.0 * period - 1e-9), 1.0, 65535.0));
  if (const auto rd = io.find("rpdo_deadline_ms")) {
    m.rpdo_deadline_ms = static_cast<std::uint16_t>(rd->integer_in(1, 65535));
    if (m.rpdo_deadline_ms * 1e-3 < 2.0 * period) {
      rd->fail("the module's RPDO1 deadline (" + std::to_string(m.rpdo_deadline_ms) +
               " ms) must be at least two controller cycles (" + ms(2.0 * period) + ")");
    }
  }

  const YamlValue outputs = io.at("outputs");
  const YamlValue inputs = io.at("inputs");
  read_io_map(outputs, true, m.output_bytes, robots, m);
  read_io_map(inputs, false, m.input_bytes, robots, m);
  for (std::size_t r = 0; r < robots.size(); ++r) {
    if (robots[r].ft && !m.gripper[r].wired()) {
      outputs.fail("robot '" + robots[r].name + "' has an F/T sensor (a transfer robot): it needs a 'gripper." +
                   robots[r].name + "' output");
    }
  }
  if (!m.arc.wired()) outputs.fail("the arc enable output 'arc' is required");
  if (!m.part_present.wired()) inputs.fail("the 'part_present' input is required (no job starts without a part)");
  if (!m.estop_chain_ok.wired()) inputs.fail("the 'estop_chain_ok' input is required (1 = E-stop chain closed)");
  return c;
}

// The controller's cell on the link (common/link/cell_id.hpp). Without the key, the config's
// name: it already names this controller's configuration, so an existing file keeps working
// and two controllers get different ids exactly when their files already differ in name.
link::CellId read_cell_id(const YamlValue& root) {
  link::CellId id;
  if (const auto v = root.find("cell_id")) {
    const std::string text = v->text();
    const link::CellIdError e = link::CellId::parse(text, id);
    if (e != link::CellIdError::kOk) v->fail("cell id '" + text + "' " + link::to_string(e));
    return id;
  }
  const YamlValue name = root.at("name");
  const std::string text = name.text();
  const link::CellIdError e = link::CellId::parse(text, id);
  if (e != link::CellIdError::kOk) {
    name.fail("the name '" + text + "' is the cell id when 'cell_id' is not given, and it " + link::to_string(e) +
              ": give 'cell_id' (1..32 characters of a-z, 0-9 and '-')");
  }
  return id;
}

FwConfig read(const fs::path& file, bool check_load, bool read_key_file) {
  const YamlValue root = YamlValue::load_file(file, "controller");
  root.allow_keys({"format", "name", "cell_id", "period", "overrun_limit", "lcm_url", "host_public_key",
                   "host_public_key_file", "controller_secret_key_file", "job_capacity_mb",
                   "telemetry_decimation", "rt",
                   "bus_load_limit", "safety", "robots", "sim", "io"});
  require_format(root, kFormat);
  const fs::path dir = file.parent_path().empty() ? fs::path(".") : file.parent_path();
  FwConfig c;
  c.file = file;
  c.name = root.at("name").text();
  c.cell_id = read_cell_id(root);
  if (const auto v = root.find("period")) {
    // At least the job format's shortest period: every timeout below is a count of cycles
    // (cycles_for), and a period of 1e-12 s made those counts overflow.
    c.period = v->number_in(1e-4, 0.1);
  }
  if (const auto v = root.find("overrun_limit")) c.overrun_limit = static_cast<std::uint32_t>(v->integer_in(1, 1000));
  if (const auto v = root.find("lcm_url")) {
    c.lcm_url = v->text();
    const auto sep = c.lcm_url.find("://");
    static const std::set<std::string> providers{"udpm", "memq", "tcpq", "mpudpm", "file"};
    if (sep == std::string::npos || providers.count(c.lcm_url.substr(0, sep)) == 0) {
      v->fail("expected an LCM URL (udpm://, memq://, tcpq://, mpudpm:// or file://), got '" +
              c.lcm_url + "'");
    }
  }
  const auto key = root.find("host_public_key");
  const auto key_file = root.find("host_public_key_file");
  if (key && key_file) key_file->fail("give either 'host_public_key' or 'host_public_key_file', not both");
  if (key) c.host_public_key = parse_inline_key(*key);
  if (key_file) {
    (void)key_file->text();  // a name is required either way
    if (read_key_file) c.host_public_key = read_host_key_file(*key_file, dir);
  }
  // The controller's secret stays on the controller: the host's reading never opens it.
  if (const auto v = root.find("controller_secret_key_file")) {
    (void)v->text();
    if (read_key_file) c.controller_secret_key = read_controller_key_file(*v, dir);
  }
  if (const auto v = root.find("job_capacity_mb")) {
    c.job_capacity = static_cast<std::size_t>(v->integer_in(1, 1024)) << 20;
  }
  if (const auto v = root.find("telemetry_decimation")) {
    c.telemetry_decimation = static_cast<std::uint32_t>(v->integer_in(1, 10000));
  }
  if (const auto v = root.find("rt")) c.rt = read_rt(*v);
  const auto limit = root.find("bus_load_limit");
  if (limit) {
    c.bus_load_limit = limit->number_in(0.0, 1.0);
    if (!(c.bus_load_limit > 0)) limit->fail("must be > 0 (a fraction of the bus, 0.8 = 80 %)");
  }
  if (const auto v = root.find("safety")) c.safety = read_safety(*v);

  const auto sim = root.find("sim");
  if (sim) {
    sim->allow_keys({"cell"});
    c.sim_cell = resolve_sim_cell(sim->at("cell"), dir);
  }

  const YamlValue robots = root.at("robots");
  const auto items = robots.items(1, kMaxRobots);
  for (const auto& r : items) {
    FwRobotConfig robot = read_robot(r, dir, sim.has_value(), c.period, c.safety);
    for (const auto& other : c.robots) {
      if (other.name == robot.name) r.at("name").fail("robot name '" + robot.name + "' used twice");
    }
    c.robots.push_back(std::move(robot));
  }
  check_distinct_buses(c.robots, items);
  if (sim) check_against_cell(sim->at("cell"), *c.sim_cell, c.robots, items);
  if (const auto io = root.find("io")) c.io = read_io(*io, c.robots, c.period);

  if (check_load) {
    for (std::size_t i = 0; i < c.robots.size(); ++i) {
      const CanBusLoadConfig bus = bus_load_config(c.robots[i]);
      const std::string problem = can_bus_load_problem(bus, c.period, c.bus_load_limit);
      if (!problem.empty()) {
        const bool fits_at_all = can_bus_load(bus, c.period).load <= 1.0;
        items[i].at("can").fail("robot '" + c.robots[i].name + "': " + problem + "; lengthen 'period'" +
                                (fits_at_all ? " or raise 'bus_load_limit'" : " (the frames do not fit in one cycle)"));
      }
    }
  }
  return c;
}

}  // namespace

FollowingWindow following_window(const FwSafetyConfig& safety) {
  FollowingWindow w;
  w.at_rest = safety.following_window;
  w.at_speed = safety.following_window_at_speed;
  return w;
}

CanopenMasterConfig canopen_config(const FwRobotConfig& r, double period, const FwSafetyConfig& safety) {
  CanopenMasterConfig c;
  c.axis_count = kAxes;
  c.master_node = r.drives.master_node;
  c.master_heartbeat_period = r.drives.master_heartbeat_period;
  for (int a = 0; a < kAxes; ++a) {
    const auto k = static_cast<std::size_t>(a);
    CanopenAxisConfig& ax = c.axes[k];
    ax.node = r.nodes[k];
    ax.counts_per_rad = r.counts_per_rad[a];
    ax.zero_counts = r.zero_counts[k];
    ax.heartbeat_timeout = r.heartbeat_timeout;
    ax.zero_calibrated = r.zero_calibrated;
    if (r.drives.parking) {
      ax.has_parking = true;
      ax.parking = (*r.drives.parking)[a];
      ax.parking_tolerance = r.drives.parking_tolerance;
    }
    ax.check_units = r.drives.check_units;
    ax.identity = r.drives.identity;
    for (const cia402::ObjWrite& w : r.drives.objects) {
      if (!ax.objects.add(w.index, w.sub, w.type, w.value))
        throw std::runtime_error("robot " + r.name + ": more than " + std::to_string(cia402::kMaxDriveObjects) +
                                 " drive objects");
    }
  }
  apply_joint_limits(c, r.model.limits, period, safety.speed_factor);
  DefaultObjectsParams p;
  p.period = period;
  p.heartbeats_per_timeout = kHeartbeatsPerTimeout;
  // The drive's own check is the looser one (it cannot follow the speed), so the controller's
  // trips first.
  p.following_window = 2.0 * safety.following_window_at_speed.maxCoeff();
  std::size_t bad = 0;
  if (!default_objects(c, p, &bad))
    throw std::runtime_error("robot " + r.name + " axis " + std::to_string(bad + 1) + " (node " +
                             std::to_string(r.nodes[bad]) +
                             "): the drive object list does not fit (more than " +
                             std::to_string(cia402::kMaxDriveObjects) +
                             " objects, a period that is not a whole number of microseconds, or a heartbeat "
                             "over 65.535 s)");
  return c;
}

FwConfig read_fw_config(const fs::path& file) { return read(file, true, true); }

FwConfig read_fw_config_without_load_check(const fs::path& file) { return read(file, false, true); }

FwConfig read_fw_config_for_host(const fs::path& file) { return read(file, false, false); }

}  // namespace coweld::fw
