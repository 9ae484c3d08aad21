// Controller configuration (firmware/app/fw_config.hpp): the shipped configs read with the values
// written in them, and every kind of mistake fails with the file, the line and the key path.
// The bus-load figures are checked against the closed form written out here, not against
// common/fieldbus/can_bus_load.cpp's own code.
#include "support/temp_dir.hpp"
#include "common/files/data_paths.hpp"
#include "common/files/yaml_reader.hpp"
#include "firmware/fieldbus/cia401_io.hpp"
#include "common/link/signing.hpp"
#include "firmware/app/fw_config.hpp"
#include "firmware/fieldbus/axis_limits.hpp"
#include "board/sim/inproc_can_bus.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string>
#include <vector>
#include <unistd.h>

namespace coweld::fw {
namespace {

using sim::InprocCanBus;
namespace fs = std::filesystem;

// Closed form (can_bus_load.hpp): a classic 11-bit frame with n data bytes is 47 + 8n bits, plus
// one stuff bit per 4 of the 34 + 8n stuffed bits after the first.
constexpr double kSyncBits = 47 + 0 + (34 - 1) / 4;            // 55
constexpr double kPdoBits = 47 + 48 + (34 + 48 - 1) / 4;       // 115 (6 data bytes)
constexpr double kHeartbeatBits = 47 + 8 + (34 + 8 - 1) / 4;   // 65 (1 data byte)
constexpr double kCycleBits = kSyncBits + 6 * 2 * kPdoBits;     // 1435

const double kCountsPerRad = std::ldexp(1.0, 20) / (2.0 * kPi);

// A TempDir named after this test file.
struct TempDir : coweld::test::TempDir {
  TempDir() : coweld::test::TempDir("coweld-fwcfg") {}
};

fs::path shipped(const std::string& name) { return data_dir() / "controllers" / name; }

// A small valid real-board config; line numbers are used by the tests below.
const std::string kBase =
    "format: coweld-fw/1\n"                                        // 1
    "name: test\n"                                                 // 2
    "period: 0.002\n"                                              // 3
    "robots:\n"                                                    // 4
    "  - name: a\n"                                                // 5
    "    model: er16-1600\n"                                       // 6
    "    can: {kind: socketcan, interface: can0}\n"                // 7
    "    nodes: [1, 2, 3, 4, 5, 6]\n"                              // 8
    "    counts_per_rad: [1000, 1000, 1000, 1000, 1000, 1000]\n"   // 9
    "  - name: b\n"                                                // 10
    "    model: ier8-720\n"                                        // 11
    "    can: {kind: socketcan, interface: can1}\n"                // 12
    "    nodes: [1, 2, 3, 4, 5, 6]\n"                              // 13
    "    counts_per_rad: [1000, -1000, 1000, 1000, 1000, 1000]\n"; // 14

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const auto at = text.find(from);
  if (at == std::string::npos) throw std::logic_error("test text lacks '" + from + "'");
  return text.replace(at, from.size(), to);
}

const std::string kKeyHex = "00112233445566778899aabbccddeeff0123456789abcdef0f1e2d3c4b5a6978";

// Reads `text` as a config file and expects a FileError at `line` and `key` whose message
// holds `words`.
void expect_error(const std::string& text, int line, const std::string& key, const std::string& words,
                  const std::string& extra_file = "", const std::string& extra_text = "") {
  TempDir dir;
  if (!extra_file.empty()) dir.write(extra_file, extra_text);
  const fs::path file = dir.write("controller.yaml", text);
  try {
    (void)read_fw_config(file);
    ADD_FAILURE() << "no error for:\n" << text;
  } catch (const FileError& e) {
    EXPECT_EQ(e.file(), file.string()) << e.what();
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.key(), key) << e.what();
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    // The one-line form a user sees: "file:line:col: key: message".
    EXPECT_EQ(std::string(e.what()).rfind(file.string() + ":" + std::to_string(line) + ":", 0), 0u) << e.what();
  }
}

TEST(FwConfig, BaseConfigReads) {
  TempDir dir;
  const FwConfig c = read_fw_config(dir.write("c.yaml", kBase));
  EXPECT_EQ(c.name, "test");
  EXPECT_DOUBLE_EQ(c.period, 0.002);
  ASSERT_EQ(c.robots.size(), 2u);
  EXPECT_EQ(c.robots[1].model.name, "ier8-720");
  EXPECT_EQ(c.robots[1].counts_per_rad[1], -1000.0);
  EXPECT_EQ(c.robots[0].can.kind, CanKind::kSocketcan);
  EXPECT_EQ(c.robots[0].can.bitrate, 1e6);
  EXPECT_FALSE(c.host_public_key.has_value());
  EXPECT_FALSE(c.sim_cell.has_value());
  // Header defaults where the file says nothing.
  EXPECT_EQ(c.overrun_limit, 3u);
  EXPECT_EQ(c.job_capacity, 32u << 20);
  EXPECT_EQ(c.bus_load_limit, 0.8);
  EXPECT_EQ(c.robots[0].heartbeat_timeout, 0.2);
}

// Several cells on one network (issue 17 item 3): the controller's cell id is `cell_id`, a
// short name of a-z 0-9 and '-'; without it the config's name, which must then be one.
TEST(FwConfig, CellIdIsAShortNameAndDefaultsToTheName) {
  TempDir dir;
  EXPECT_EQ(read_fw_config(dir.write("n.yaml", kBase)).cell_id.name(), "test");
  const FwConfig c = read_fw_config(dir.write("c.yaml", replaced(kBase, "name: test\n", "name: test\ncell_id: bay-3\n")));
  EXPECT_EQ(c.cell_id.name(), "bay-3");
  EXPECT_EQ(c.name, "test");
  expect_error(replaced(kBase, "name: test\n", "name: test\ncell_id: Bay_3\n"), 3, "controller.cell_id",
               "cell id 'Bay_3' has a character outside a-z, 0-9 and '-'");
  expect_error(replaced(kBase, "name: test\n", "name: test\ncell_id: " + std::string(33, 'c') + "\n"), 3,
               "controller.cell_id", "longer than 32 characters");
  expect_error(replaced(kBase, "name: test\n", "name: test\ncell_id: ''\n"), 3, "controller.cell_id", "non-empty");
  // A name that is no cell id needs the key.
  expect_error(replaced(kBase, "name: test\n", "name: Paper Cell\n"), 2, "controller.name", "give 'cell_id'");
  EXPECT_EQ(read_fw_config(dir.write("p.yaml", replaced(kBase, "name: test\n", "name: Paper Cell\ncell_id: paper\n")))
                .cell_id.name(),
            "paper");
}

// LinuxCNC's MIN_FERROR / FERROR: a window at standstill and one at the joint's speed limit,
// each a number or one per joint; the drives' own window is twice the larger; the target step
// follows each joint's speed (axis_limits.hpp).
TEST(FwConfig, FollowingWindowAtRestAndAtSpeedAndTheTargetStep) {
  TempDir dir;
  const FwConfig d = read_fw_config(dir.write("d.yaml", kBase));
  EXPECT_EQ(d.safety.following_window, Joints::Constant(0.01));
  EXPECT_EQ(d.safety.following_window_at_speed, Joints::Constant(0.04));
  const FwConfig c = read_fw_config(dir.write(
      "c.yaml", kBase + "safety: {following_window: [0.002, 0.002, 0.003, 0.004, 0.004, 0.005],\n"
                        "         following_window_at_speed: 0.03, speed_factor: 0.5}\n"));
  EXPECT_DOUBLE_EQ(c.safety.following_window[2], 0.003);
  EXPECT_DOUBLE_EQ(c.safety.following_window_at_speed[5], 0.03);
  const FollowingWindow w = following_window(c.safety);
  EXPECT_DOUBLE_EQ(w.at_rest[4], 0.004);
  const CanopenMasterConfig bus = canopen_config(c.robots[0], c.period, c.safety);
  const JointLimits& jl = c.robots[0].model.limits;
  for (int a = 0; a < kAxes; ++a) {
    EXPECT_DOUBLE_EQ(bus.axes[static_cast<std::size_t>(a)].max_target_step,
                     kTargetStepMargin * jl.max_velocity[a] * 0.5 * c.period)
        << a;
  }
  // 0x6065 = 2 x 0.03 rad in counts (1000 counts per rad).
  const int at = bus.axes[0].objects.find_last(cia402::kObjFollowingWindow, 0);
  ASSERT_GE(at, 0);
  EXPECT_EQ(bus.axes[0].objects.items[static_cast<std::size_t>(at)].value, 60u);
  // Only the floor given: the window at speed keeps the default growth.
  const FwConfig f = read_fw_config(dir.write("f.yaml", kBase + "safety: {following_window: 0.005}\n"));
  EXPECT_DOUBLE_EQ(f.safety.following_window_at_speed[0], 0.035);
  expect_error(kBase + "safety: {following_window: 0.02, following_window_at_speed: 0.01}\n", 15,
               "controller.safety.following_window_at_speed", "narrower than at standstill");
  expect_error(kBase + "safety: {following_window: [0.01, 0.01]}\n", 15, "controller.safety.following_window",
               "expected 6 items");
  expect_error(kBase + "safety: {following_window_at_speed: 2}\n", 15,
               "controller.safety.following_window_at_speed", "0.5");
}

TEST(FwConfig, ShippedSimConfig) {
  const FwConfig c = read_fw_config(shipped("paper-sim.yaml"));
  EXPECT_EQ(c.name, "paper-sim");
  EXPECT_DOUBLE_EQ(c.period, 0.005);
  EXPECT_EQ(c.lcm_url, "memq://");
  ASSERT_EQ(c.robots.size(), 3u);
  const char* names[] = {"robot1", "robot2", "robot3"};
  const char* models[] = {"er16-1600", "er16-1600", "ier8-720"};
  for (std::size_t i = 0; i < 3; ++i) {
    const FwRobotConfig& r = c.robots[i];
    EXPECT_EQ(r.name, names[i]);
    EXPECT_EQ(r.model_name, models[i]);
    EXPECT_EQ(r.model.name, models[i]);
    EXPECT_EQ(r.can.kind, CanKind::kInproc);
    for (std::size_t k = 0; k < 6; ++k) EXPECT_EQ(r.nodes[k], k + 1);
    for (int k = 0; k < 6; ++k) EXPECT_NEAR(r.counts_per_rad[k], kCountsPerRad, 1e-9);
    EXPECT_EQ(r.ft.has_value(), i < 2) << r.name;  // transfer robots carry the F/T sensor
    if (r.ft) {
      EXPECT_EQ(r.ft->port, 0);  // the simulated sensor
    }
  }
  ASSERT_TRUE(c.sim_cell.has_value());
  EXPECT_EQ(c.sim_cell->filename(), "paper.yaml");
  EXPECT_TRUE(fs::equivalent(*c.sim_cell, resolve_cell_file("paper")));
}

TEST(FwConfig, ShippedLinuxConfigWithItsKey) {
  // The repository ships no host.pub: the config must then fail at host_public_key_file.
  TempDir dir;
  std::ifstream in(shipped("paper-linux.yaml"));
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_FALSE(text.empty());
  const fs::path file = dir.write("controller.yaml", text);
  try {
    (void)read_fw_config(file);
    ADD_FAILURE() << "a missing key file was accepted";
  } catch (const FileError& e) {
    EXPECT_EQ(e.key(), "controller.host_public_key_file") << e.what();
    EXPECT_GT(e.line(), 1);
    EXPECT_NE(std::string(e.what()).find((dir.path() / "host.pub").string()), std::string::npos) << e.what();
  }
  dir.write("host.pub", kKeyHex + "\n");
  // Then at controller_secret_key_file: the controller's own key (it signs every answer).
  try {
    (void)read_fw_config(file);
    ADD_FAILURE() << "a missing controller key file was accepted";
  } catch (const FileError& e) {
    EXPECT_EQ(e.key(), "controller.controller_secret_key_file") << e.what();
    EXPECT_NE(std::string(e.what()).find((dir.path() / "controller.key").string()), std::string::npos) << e.what();
  }
  const KeyPair controller = generate_key_pair();
  write_secret_key_file(dir.path() / "controller.key", controller.secret_key);
  const FwConfig c = read_fw_config(file);
  ASSERT_TRUE(c.controller_secret_key.has_value());
  EXPECT_EQ(*c.controller_secret_key, controller.secret_key);
  ASSERT_TRUE(c.host_public_key.has_value());
  EXPECT_EQ((*c.host_public_key)[0], 0x00);
  EXPECT_EQ((*c.host_public_key)[1], 0x11);
  EXPECT_EQ((*c.host_public_key)[31], 0x78);
  EXPECT_DOUBLE_EQ(c.period, 0.005);  // the cells' planner.controller_period (test_period_source)
  // The load its comment gives: 29.48 % on each robot's bus at 200 Hz, heartbeats included.
  for (const auto& r : c.robots) {
    const double load = can_bus_load(bus_load_config(r), c.period).load;
    EXPECT_NEAR(load, (kCycleBits + 6 * kHeartbeatBits / 0.05 * 0.005) / 1e6 / 0.005, 1e-12) << r.name;
    EXPECT_NEAR(load, 0.2948, 1e-12) << r.name;
  }
  EXPECT_EQ(c.rt.cpu, 1);
  EXPECT_TRUE(c.rt.lock_memory);
  ASSERT_EQ(c.robots.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(c.robots[i].can.kind, CanKind::kSocketcan);
    EXPECT_EQ(c.robots[i].can.interface, "can" + std::to_string(i));
  }
  ASSERT_TRUE(c.robots[0].ft && c.robots[1].ft);
  EXPECT_EQ(c.robots[0].ft->address, "192.168.1.11");
  EXPECT_EQ(c.robots[1].ft->address, "192.168.1.12");
  EXPECT_EQ(c.robots[1].ft->port, 49152);
  EXPECT_FALSE(c.robots[2].ft.has_value());
  EXPECT_FALSE(c.sim_cell.has_value());
}

TEST(FwConfig, KeyFileIsRelativeToTheConfigAndHex) {
  TempDir dir;
  fs::create_directories(dir.path() / "keys");
  dir.write("keys/host.pub", "  " + kKeyHex + "\n");
  const FwConfig c = read_fw_config(dir.write("c.yaml", "host_public_key_file: keys/host.pub\n" + kBase));
  ASSERT_TRUE(c.host_public_key.has_value());
  EXPECT_EQ((*c.host_public_key)[0], 0x00);
  EXPECT_EQ((*c.host_public_key)[31], 0x78);
  // Key files are read as the host reads them (common/link/signing.hpp read_key_file): hex
  // only, as coweld key gen writes them; 32 raw bytes are refused, with the file, line and key.
  std::string raw(32, '\0');
  for (std::size_t i = 0; i < 32; ++i) raw[i] = static_cast<char>(255 - i);
  expect_error("host_public_key_file: raw.pub\n" + kBase, 1, "controller.host_public_key_file",
               "raw binary key", "raw.pub", raw);
  const FwConfig inline_key = read_fw_config(dir.write("d.yaml", "host_public_key: " + kKeyHex + "\n" + kBase));
  ASSERT_TRUE(inline_key.host_public_key.has_value());
  EXPECT_EQ((*inline_key.host_public_key)[10], 0xaa);
}

// The controller's secret key file: read as the host reads secret keys (one line of hex, the
// public half consistent) and refused, naming the file, line and key, when group or others
// may read it; the host's reading of the same config never opens it.
TEST(FwConfig, ControllerSecretKeyFileIsPrivateAndStaysOnTheController) {
  TempDir dir;
  const KeyPair k = generate_key_pair();
  write_secret_key_file(dir.path() / "board.key", k.secret_key);
  const fs::path cfg = dir.write("c.yaml", "controller_secret_key_file: board.key\n" + kBase);
  const FwConfig c = read_fw_config(cfg);
  ASSERT_TRUE(c.controller_secret_key.has_value());
  EXPECT_EQ(public_key_of(*c.controller_secret_key), k.public_key);
  EXPECT_FALSE(read_fw_config_for_host(cfg).controller_secret_key.has_value());

  fs::permissions(dir.path() / "board.key", fs::perms::others_read, fs::perm_options::add);
  try {
    (void)read_fw_config(cfg);
    ADD_FAILURE() << "a world-readable secret key was accepted";
  } catch (const FileError& e) {
    EXPECT_EQ(e.key(), "controller.controller_secret_key_file") << e.what();
    EXPECT_EQ(e.line(), 1);
    const std::string m = e.what();
    EXPECT_NE(m.find((dir.path() / "board.key").string()), std::string::npos) << m;
    EXPECT_NE(m.find("0604"), std::string::npos) << m;
    EXPECT_NE(m.find("chmod 600"), std::string::npos) << m;
  }
  // The host never opens it, readable or not, there or not.
  EXPECT_FALSE(read_fw_config_for_host(cfg).controller_secret_key.has_value());
  const fs::path missing = dir.write("m.yaml", "controller_secret_key_file: nowhere.key\n" + kBase);
  EXPECT_NO_THROW((void)read_fw_config_for_host(missing));
  expect_error("controller_secret_key_file: nowhere.key\n" + kBase, 1, "controller.controller_secret_key_file",
               "does not exist");
  // A public key where the secret one belongs is the wrong length, named.
  dir.write("pub.key", to_hex(k.public_key) + "\n");
  fs::permissions(dir.path() / "pub.key", fs::perms::owner_read | fs::perms::owner_write);
  try {
    (void)read_fw_config(dir.write("p.yaml", "controller_secret_key_file: pub.key\n" + kBase));
    ADD_FAILURE() << "a public key was taken for the secret one";
  } catch (const FileError& e) {
    EXPECT_EQ(e.key(), "controller.controller_secret_key_file") << e.what();
    EXPECT_NE(std::string(e.what()).find("expected 128 hex characters"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("pub.key"), std::string::npos) << e.what();
  }
}

TEST(FwConfig, SimCellByNameOrRelativePath) {
  const std::string sim_robots =
      "format: coweld-fw/1\nname: s\nrobots:\n"
      "  - {name: robot1, model: er16-1600, can: {kind: inproc}, nodes: [1, 2, 3, 4, 5, 6],\n"
      "     counts_per_rad: [1, 1, 1, 1, 1, 1], ft: {port: 0}}\n"
      "  - {name: robot2, model: er16-1600, can: {kind: inproc}, nodes: [1, 2, 3, 4, 5, 6],\n"
      "     counts_per_rad: [1, 1, 1, 1, 1, 1], ft: {port: 0}}\n"
      "  - {name: robot3, model: ier8-720, can: {kind: inproc}, nodes: [1, 2, 3, 4, 5, 6],\n"
      "     counts_per_rad: [1, 1, 1, 1, 1, 1]}\n";
  TempDir dir;
  for (const std::string& ref : std::vector<std::string>{"paper", "paper.yaml", (data_dir() / "cells" / "paper.yaml").string()}) {
    const FwConfig c = read_fw_config(dir.write("c.yaml", sim_robots + "sim: {cell: " + ref + "}\n"));
    ASSERT_TRUE(c.sim_cell.has_value()) << ref;
    EXPECT_TRUE(fs::equivalent(*c.sim_cell, resolve_cell_file("paper"))) << ref;
  }
  // A cell next to the config wins over the shipped one.
  fs::copy_file(resolve_cell_file("paper"), dir.path() / "paper.yaml");
  const FwConfig local = read_fw_config(dir.write("c.yaml", sim_robots + "sim: {cell: paper.yaml}\n"));
  EXPECT_TRUE(fs::equivalent(*local.sim_cell, dir.path() / "paper.yaml"));
  // The robots must be the cell's.
  expect_error(replaced(sim_robots, "model: ier8-720", "model: er16-1600") + "sim: {cell: paper}\n", 10,
               "controller.sim.cell", "the cell's robots are robot1 (er16-1600), robot2 (er16-1600), robot3 (ier8-720)");
  expect_error(replaced(sim_robots, ", ft: {port: 0}}\n  - {name: robot2", "}\n  - {name: robot2") +
                   "sim: {cell: paper}\n",
               4, "controller.robots[0]", "needs its wrist F/T sensor");
  expect_error(sim_robots + "sim: {cell: nocell}\n", 10, "controller.sim.cell", "no cell named 'nocell'");
  // Without a sim section neither the in-process bus nor the simulated sensor port exist.
  expect_error(sim_robots, 4, "controller.robots[0].can.kind", "simulated board");
}

TEST(FwConfig, BusLoadModel) {
  TempDir dir;
  const FwConfig c = read_fw_config(dir.write("c.yaml", kBase));
  const CanBusLoadConfig b = bus_load_config(c.robots[0]);
  EXPECT_EQ(b.bus, "can0");
  EXPECT_EQ(b.axes, 6);
  EXPECT_EQ(b.bitrate, 1e6);
  EXPECT_DOUBLE_EQ(b.heartbeat_period, 0.05);  // 0.2 s timeout / 4
  const CanBusLoad l = can_bus_load(b, 0.002);
  EXPECT_EQ(l.bits_per_cycle, 1435);
  const double expected = (kCycleBits + 6 * kHeartbeatBits / 0.05 * 0.002) / 1e6 / 0.002;
  EXPECT_NEAR(l.load, expected, 1e-12);
  // Heartbeats not monitored: exactly the 71.75 % of the closed form at 2 ms.
  const FwConfig quiet = read_fw_config(dir.write(
      "q.yaml", replaced(kBase, "    nodes: [1, 2, 3, 4, 5, 6]\n", "    heartbeat_timeout: 0\n    nodes: [1, 2, 3, 4, 5, 6]\n")));
  EXPECT_EQ(bus_load_config(quiet.robots[0]).heartbeat_period, 0.0);
  EXPECT_NEAR(can_bus_load(bus_load_config(quiet.robots[0]), 0.002).load, 0.7175, 1e-12);
}

TEST(FwConfig, BusOverLimitIsRefusedWithTheFigures) {
  // 1 ms at 1 Mbit/s: 1.435 ms of frames per cycle plus heartbeats.
  const double load = (kCycleBits + 6 * kHeartbeatBits / 0.05 * 0.001) / 1e6 / 0.001;
  const double shortest = kCycleBits / (0.8e6 - 6 * kHeartbeatBits / 0.05);
  char figures[64];
  std::snprintf(figures, sizeof figures, "load %.1f %% exceeds the limit 80.0 %%", 100 * load);
  char period[64];
  std::snprintf(period, sizeof period, "shortest feasible cycle %.3f ms", 1e3 * shortest);
  const std::string text = replaced(kBase, "period: 0.002", "period: 0.001");
  expect_error(text, 7, "controller.robots[0].can", "robot 'a': CAN bus 'can0' " + std::string(figures));
  expect_error(text, 7, "controller.robots[0].can", period);
  // Without heartbeats the closed form is exact: 143.5 % and 1.794 ms.
  expect_error(replaced(text, "    nodes: [1, 2, 3, 4, 5, 6]\n", "    heartbeat_timeout: 0\n    nodes: [1, 2, 3, 4, 5, 6]\n"),
               7, "controller.robots[0].can", "load 143.5 % exceeds the limit 80.0 %");
  // A looser limit admits it; the check is skipped on request (coweld busload).
  TempDir dir;
  const std::string at_1_5ms = replaced(kBase, "period: 0.002", "period: 0.0015");  // 96.4 %
  expect_error(at_1_5ms, 7, "controller.robots[0].can", "or raise 'bus_load_limit'");
  EXPECT_NO_THROW((void)read_fw_config(dir.write("c.yaml", at_1_5ms + "bus_load_limit: 1.0\n")));
  expect_error(text + "bus_load_limit: 1.0\n", 7, "controller.robots[0].can", "do not fit in one cycle");
  EXPECT_NO_THROW((void)read_fw_config_without_load_check(dir.write("d.yaml", text)));
  // A slower bus fails at the 2 ms that 1 Mbit/s passes.
  expect_error(replaced(kBase, "interface: can1}", "interface: can1, bitrate: 500000}"), 12,
               "controller.robots[1].can", "robot 'b': CAN bus 'can1'");
}

TEST(FwConfig, ErrorsNameFileLineAndKey) {
  expect_error(replaced(kBase, "coweld-fw/1", "coweld-fw/2"), 1, "controller.format", "coweld-fw/1");
  expect_error(kBase + "perod: 0.002\n", 15, "controller.perod", "unknown key");
  expect_error(kBase + "rt: {priority: 80, cpus: 1}\n", 15, "controller.rt.cpus", "unknown key");
  expect_error(replaced(kBase, "  - name: b", "  - name: a"), 10, "controller.robots[1].name", "used twice");
  expect_error(replaced(kBase, "nodes: [1, 2, 3, 4, 5, 6]\n    counts_per_rad: [1000, 1000",
                        "nodes: [1, 2, 3, 4, 5, 1]\n    counts_per_rad: [1000, 1000"),
               8, "controller.robots[0].nodes[5]", "node 1 is also joint 1's");
  expect_error(replaced(kBase, "nodes: [1, 2, 3, 4, 5, 6]", "nodes: [0, 2, 3, 4, 5, 6]"), 8,
               "controller.robots[0].nodes[0]", "[1, 127]");
  expect_error(replaced(kBase, "nodes: [1, 2, 3, 4, 5, 6]", "nodes: [1, 2, 3, 4, 5, 128]"), 8,
               "controller.robots[0].nodes[5]", "got 128");
  expect_error(replaced(kBase, "nodes: [1, 2, 3, 4, 5, 6]", "nodes: [1, 2, 3, 4, 5]"), 8,
               "controller.robots[0].nodes", "expected 6 items");
  expect_error(replaced(kBase, "[1000, 1000, 1000, 1000, 1000, 1000]", "[1000, 1000, 0, 1000, 1000, 1000]"), 9,
               "controller.robots[0].counts_per_rad[2]", "non-zero");
  expect_error(replaced(kBase, "[1000, 1000, 1000, 1000, 1000, 1000]", "[1000, 1000, 1e9, 1000, 1000, 1000]"), 9,
               "controller.robots[0].counts_per_rad[2]", "32-bit");
  expect_error(replaced(kBase, "[1000, 1000, 1000, 1000, 1000, 1000]", "[1000, 1000, .nan, 1000, 1000, 1000]"), 9,
               "controller.robots[0].counts_per_rad[2]", "finite");
  expect_error(replaced(kBase, "interface: can1", "interface: can0"), 12, "controller.robots[1].can",
               "one CAN bus per robot");
  expect_error(replaced(kBase, "period: 0.002", "period: 0"), 3, "controller.period", "[0.0001, 0.1]");
  expect_error(replaced(kBase, "period: 0.002", "period: 0.5"), 3, "controller.period", "[0.0001, 0.1]");
  // Issue 18: 1e-12 s made the timeouts' cycle counts (0.2 s / period) overflow their
  // conversion; no job can have a period below 1e-4 s anyway.
  expect_error(replaced(kBase, "period: 0.002", "period: 1e-12"), 3, "controller.period", "[0.0001, 0.1]");
  expect_error(replaced(kBase, "model: ier8-720", "model: er99"), 11, "controller.robots[1].model", "er99");
  expect_error(replaced(kBase, "{kind: socketcan, interface: can1}", "{kind: udp, local_port: 20000, remote: nowhere}"),
               12, "controller.robots[1].can.remote", "address:port");
  expect_error(replaced(kBase, "{kind: socketcan, interface: can1}", "{kind: vcan}"), 12,
               "controller.robots[1].can.kind", "not one of");
  expect_error(kBase + "    ft: {address: 192.168.1.300, port: 49152}\n", 15, "controller.robots[1].ft.address",
               "IPv4");
  expect_error(kBase + "    ft: {port: 0}\n", 15, "controller.robots[1].ft.port", "sim");
  expect_error(kBase + "    ft: {port: 49152, rate: 100}\n", 15, "controller.robots[1].ft.rate",
               "longer than the F/T timeout");
  expect_error(kBase + "lcm_url: http://x\n", 15, "controller.lcm_url", "LCM URL");
  expect_error(kBase + "safety: {speed_factor: 1.5}\n", 15, "controller.safety.speed_factor", "[0, 1]");
  expect_error(kBase + "robots2: []\n", 15, "controller.robots2", "unknown key");
}

TEST(FwConfig, KeyErrors) {
  expect_error(kBase + "host_public_key_file: missing.pub\n", 15, "controller.host_public_key_file",
               "missing.pub' does not exist");
  expect_error(kBase + "host_public_key: " + kKeyHex.substr(0, 62) + "zz\n", 15, "controller.host_public_key",
               "character 63 ('z') is not a hex digit");
  expect_error(kBase + "host_public_key: " + kKeyHex.substr(0, 60) + "\n", 15, "controller.host_public_key",
               "expected 64 hex characters");
  expect_error(kBase + "host_public_key_file: k.pub\n", 15, "controller.host_public_key_file", "k.pub': ",
               "k.pub", "not a key\n");
  expect_error(kBase + "host_public_key: " + kKeyHex + "\nhost_public_key_file: k.pub\n", 16,
               "controller.host_public_key_file", "not both", "k.pub", kKeyHex);
}

// An io section after kBase (line 15 on).
const std::string kIo =
    "io:\n"                                          // 15
    "  can: {kind: socketcan, interface: can2}\n"    // 16
    "  node: 32\n"                                   // 17
    "  output_bytes: 2\n"                            // 18
    "  input_bytes: 2\n"                             // 19
    "  outputs:\n"                                   // 20
    "    gripper.a: 0\n"                             // 21
    "    clamp: 2\n"                                 // 22
    "    arc: {bit: 11}\n"                           // 23
    "  inputs:\n"                                    // 24
    "    part_present: 0\n"                          // 25
    "    estop_chain_ok: 1\n"                        // 26
    "    collision.b: {bit: 5, invert: true}\n";     // 27

TEST(FwConfig, IoSectionReads) {
  TempDir dir;
  const FwConfig c = read_fw_config(dir.write("c.yaml", kBase + kIo));
  ASSERT_TRUE(c.io.has_value());
  const Cia401IoConfig& m = c.io->module;
  EXPECT_EQ(c.io->can.kind, CanKind::kSocketcan);
  EXPECT_EQ(c.io->can.interface, "can2");
  EXPECT_EQ(m.node, 32);
  EXPECT_EQ(m.output_bytes, 2);
  EXPECT_EQ(m.input_bytes, 2);
  EXPECT_EQ(m.gripper[0].bit, 0);
  EXPECT_FALSE(m.gripper[0].invert);
  EXPECT_FALSE(m.gripper[1].wired());  // b has no gripper
  EXPECT_EQ(m.clamp.bit, 2);
  EXPECT_EQ(m.arc.bit, 11);
  EXPECT_FALSE(m.arc.invert);
  EXPECT_EQ(m.part_present.bit, 0);
  EXPECT_EQ(m.estop_chain_ok.bit, 1);
  EXPECT_FALSE(m.collision[0].wired());
  EXPECT_EQ(m.collision[1].bit, 5);
  EXPECT_TRUE(m.collision[1].invert);
  // Defaults at 2 ms: 0.2 s heartbeat timeout = 100 cycles, 0.1 s input timeout = 50 cycles;
  // the module's timers a quarter and a half of them.
  EXPECT_EQ(m.heartbeat_timeout_cycles, 100u);
  EXPECT_EQ(m.input_timeout_cycles, 50u);
  EXPECT_EQ(m.heartbeat_producer_ms, 50);
  EXPECT_EQ(m.tpdo_event_timer_ms, 50);
  EXPECT_TRUE(m.configure_node);
  EXPECT_EQ(m.rpdo_deadline_ms, 10);  // five cycles
  // What the driver accepts.
  InprocCanBus bus;
  Cia401Io io;
  EXPECT_EQ(io.configure(m, bus.master()), Cia401Status::kOk);
  EXPECT_FALSE(read_fw_config(dir.write("d.yaml", kBase)).io.has_value());
}

TEST(FwConfig, ShippedLinuxConfigHasItsIoModule) {
  TempDir dir;
  std::ifstream in(shipped("paper-linux.yaml"));
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  dir.write("host.pub", kKeyHex + "\n");
  write_secret_key_file(dir.path() / "controller.key", generate_key_pair().secret_key);
  const FwConfig c = read_fw_config(dir.write("controller.yaml", text));
  ASSERT_TRUE(c.io.has_value());
  const Cia401IoConfig& m = c.io->module;
  EXPECT_EQ(m.node, 32);
  EXPECT_EQ(c.io->can.interface, "can3");
  for (const auto& r : c.robots) EXPECT_NE(r.can.interface, c.io->can.interface);
  EXPECT_EQ(m.output_bytes, 2);
  EXPECT_EQ(m.input_bytes, 2);
  EXPECT_TRUE(m.gripper[0].wired() && m.gripper[1].wired());  // the transfer robots
  EXPECT_TRUE(m.arc.wired() && m.part_present.wired() && m.estop_chain_ok.wired());
  for (int r = 0; r < 3; ++r) EXPECT_TRUE(m.collision[static_cast<std::size_t>(r)].wired()) << r;
  EXPECT_EQ(m.heartbeat_timeout_cycles, 40u);  // 0.2 s at 5 ms
  EXPECT_EQ(m.input_timeout_cycles, 20u);      // 0.1 s
  InprocCanBus bus;
  Cia401Io io;
  EXPECT_EQ(io.configure(m, bus.master()), Cia401Status::kOk);
}

TEST(FwConfig, IoErrorsNameFileLineAndKey) {
  const std::string base = kBase + kIo;
  expect_error(replaced(base, "    clamp: 2\n", "    clamp: 0\n"), 22, "controller.io.outputs.clamp",
               "output bit 0 is also 'gripper.a''s");
  expect_error(replaced(base, "    estop_chain_ok: 1\n", "    estop_chain_ok: 0\n"), 26,
               "controller.io.inputs.estop_chain_ok", "input bit 0 is also 'part_present''s");
  expect_error(replaced(base, "gripper.a: 0", "gripper.robot9: 0"), 21, "controller.io.outputs.gripper.robot9",
               "unknown robot 'robot9' (this config's robots: a, b)");
  expect_error(replaced(base, "collision.b:", "collision.c:"), 27, "controller.io.inputs.collision.c",
               "unknown robot 'c'");
  expect_error(replaced(base, "    arc: {bit: 11}\n", ""), 20, "controller.io.outputs",
               "'arc' is required");
  expect_error(replaced(base, "    part_present: 0\n", ""), 24, "controller.io.inputs", "'part_present'");
  expect_error(replaced(base, "    estop_chain_ok: 1\n", ""), 24, "controller.io.inputs", "'estop_chain_ok'");
  expect_error(replaced(base, "arc: {bit: 11}", "arc: {bit: 16}"), 23, "controller.io.outputs.arc.bit",
               "beyond the 16 output bits of 2 bytes");
  expect_error(replaced(base, "arc: {bit: 11}", "arc: {bit: 64}"), 23, "controller.io.outputs.arc.bit", "[0, 63]");
  expect_error(replaced(base, "arc: {bit: 11}", "arc: {bit: 11, inverted: true}"), 23,
               "controller.io.outputs.arc.inverted", "unknown key");
  // The arc and the chain must be active-high (power-up at 0, broken wire).
  expect_error(replaced(base, "arc: {bit: 11}", "arc: {bit: 11, invert: true}"), 23, "controller.io.outputs.arc",
               "must be active-high");
  expect_error(replaced(base, "    estop_chain_ok: 1\n", "    estop_chain_ok: {bit: 1, invert: true}\n"), 26,
               "controller.io.inputs.estop_chain_ok", "broken wire");
  expect_error(replaced(base, "  node: 32\n", "  node: 32\n  rpdo_deadline_ms: 3\n"), 18,
               "controller.io.rpdo_deadline_ms", "at least two controller cycles");
  expect_error(replaced(base, "    clamp: 2\n", "    lamp: 2\n"), 22, "controller.io.outputs.lamp",
               "unknown output 'lamp'");
  expect_error(replaced(base, "    clamp: 2\n", "    gripper.a: 3\n"), 22, "controller.io.outputs.gripper.a",
               "given twice");
  expect_error(replaced(base, "interface: can2}", "interface: can1}"), 16, "controller.io.can",
               "robot 'b''s bus");
  expect_error(replaced(base, "{kind: socketcan, interface: can2}", "{kind: udp, local_port: 1, remote: \"a:1\"}"), 16,
               "controller.io.can.kind", "must be socketcan");
  expect_error(replaced(base, "  node: 32\n", "  node: 0\n"), 17, "controller.io.node", "[1, 127]");
  expect_error(replaced(base, "  node: 32\n", ""), 15, "controller.io", "node");
  expect_error(replaced(base, "  node: 32\n", "  node: 32\n  input_timeout_cycles: 5\n  tpdo_event_timer_ms: 10\n"),
               19, "controller.io.tpdo_event_timer_ms", "shorter than the input timeout (5 cycles, 10.000 ms)");
  expect_error(replaced(base, "  node: 32\n", "  node: 32\n  heartbeat_timeout_cycles: 10\n  heartbeat_producer_ms: 20\n"),
               19, "controller.io.heartbeat_producer_ms", "shorter than the heartbeat timeout (10 cycles, 20.000 ms)");
  expect_error(replaced(base, "  node: 32\n", "  node: 32\n  nodes: 3\n"), 18, "controller.io.nodes", "unknown key");
  // A robot with an F/T sensor is a transfer robot: it needs a gripper (a has one, b not).
  {
    TempDir dir;
    EXPECT_NO_THROW((void)read_fw_config(dir.write("c.yaml", replaced(base, "  - name: b\n", "    ft: {port: 49152}\n  - name: b\n"))));
  }
  expect_error(kBase + "    ft: {port: 49152}\n" + kIo, 21, "controller.io.outputs",
               "robot 'b' has an F/T sensor (a transfer robot): it needs a 'gripper.b' output");
}

TEST(FwConfig, CanKindNames) {
  EXPECT_STREQ(to_string(CanKind::kInproc), "inproc");
  EXPECT_STREQ(to_string(CanKind::kSocketcan), "socketcan");
  EXPECT_STREQ(to_string(CanKind::kUdp), "udp");
}

}  // namespace
}  // namespace coweld::fw
