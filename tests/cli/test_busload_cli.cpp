// `coweld busload` (host/cli/busload_commands.hpp) and the deployment scripts: the figures
// against the closed form of the worst-case frame lengths written out here, the exit codes of
// the real binary, and `tools/flash --dry-run` / `tools/preflight` as a user runs them.
#include "common/link/signing.hpp"
#include "support/shell_run.hpp"
#include "support/loopback_config.hpp"
#include "support/temp_dir.hpp"
#include "host/cli/busload_commands.hpp"
#include "host/cli/cli_util.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <fstream>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

namespace coweld::cli {
namespace {
namespace fs = std::filesystem;

// Worst case, 11-bit ids (can_bus_load.hpp): bits(n) = 47 + 8n + floor((34 + 8n - 1) / 4).
constexpr double kCycleBits = 55 + 6 * 2 * 115;       // SYNC + 6 x (RPDO + TPDO), 6-byte PDOs
constexpr double kHeartbeatBitsPerS = 6 * 65 / 0.05;  // 6 drives, every 0.2 s / 4

const fs::path kSource = fs::path(COWELD_DATA_DIR).parent_path();
const fs::path kSimConfig = kSource / "data" / "controllers" / "paper-sim.yaml";

using coweld::test::ShellRun;
using coweld::test::sh;

std::string quoted(const fs::path& p) { return "'" + p.string() + "'"; }

nlohmann::json busload_json(const fs::path& config, std::optional<double> period, bool& ok) {
  std::ostringstream out;
  ok = run_busload(BusloadOptions{config.string(), period, true}, out);
  return nlohmann::json::parse(out.str());
}

// A TempDir named after this test file.
struct TempDir : coweld::test::TempDir {
  TempDir() : coweld::test::TempDir("coweld-busload") {}
};

// The paper-sim config with the heartbeats switched off, so that the closed form is exact.
fs::path quiet_copy(const TempDir& dir) {
  std::ifstream in(kSimConfig);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (std::size_t at; (at = text.find("heartbeat_timeout: 0.2")) != std::string::npos;) {
    text.replace(at, 22, "heartbeat_timeout: 0");
  }
  const fs::path p = dir.path() / "quiet.yaml";
  std::ofstream(p) << text;
  return p;
}

TEST(BusloadCli, PaperSimFiguresMatchTheClosedForm) {
  bool ok = false;
  const auto j = busload_json(kSimConfig, std::nullopt, ok);
  EXPECT_TRUE(ok);
  EXPECT_TRUE(j["ok"].get<bool>());
  EXPECT_DOUBLE_EQ(j["period"].get<double>(), 0.005);
  EXPECT_DOUBLE_EQ(j["limit"].get<double>(), 0.8);
  ASSERT_EQ(j["buses"].size(), 3u);
  const char* robots[] = {"robot1", "robot2", "robot3"};
  for (std::size_t i = 0; i < 3; ++i) {
    const auto& b = j["buses"][i];
    EXPECT_EQ(b["robot"], robots[i]);
    EXPECT_EQ(b["bus"], std::string("inproc:") + robots[i]);
    EXPECT_EQ(b["frames_per_cycle"], 13);
    EXPECT_NEAR(b["heartbeat_frames_per_cycle"].get<double>(), 6 * 0.005 / 0.05, 1e-12);
    EXPECT_EQ(b["bits_per_cycle"], 1435);
    const double busy = (kCycleBits + kHeartbeatBitsPerS * 0.005) / 1e6;
    EXPECT_NEAR(b["busy_per_cycle"].get<double>(), busy, 1e-15);
    EXPECT_NEAR(b["load"].get<double>(), busy / 0.005, 1e-12);
    EXPECT_NEAR(b["shortest_period"].get<double>(), kCycleBits / (0.8e6 - kHeartbeatBitsPerS), 1e-15);
    EXPECT_TRUE(b["ok"].get<bool>());
  }
}

TEST(BusloadCli, WithoutHeartbeats1435UsPerCycle) {
  TempDir dir;
  const fs::path quiet = quiet_copy(dir);
  bool ok = false;
  const auto at2 = busload_json(quiet, 0.002, ok);
  EXPECT_TRUE(ok);
  for (const auto& b : at2["buses"]) {
    EXPECT_DOUBLE_EQ(b["busy_per_cycle"].get<double>(), 1.435e-3);
    EXPECT_DOUBLE_EQ(b["load"].get<double>(), 0.7175);
    EXPECT_DOUBLE_EQ(b["shortest_period"].get<double>(), 1.435e-3 / 0.8);
    EXPECT_EQ(b["heartbeat_frames_per_cycle"].get<double>(), 0.0);
  }
  // Just above and below the shortest feasible period.
  EXPECT_TRUE(busload_json(quiet, 1.435e-3 / 0.8 * (1 + 1e-9), ok)["ok"].get<bool>());
  EXPECT_FALSE(busload_json(quiet, 1.435e-3 / 0.8 * (1 - 1e-9), ok)["ok"].get<bool>());
  EXPECT_FALSE(ok);

  std::ostringstream table;
  EXPECT_FALSE(run_busload(BusloadOptions{quiet.string(), 0.001, false}, table));
  const std::string t = table.str();
  EXPECT_NE(t.find("1.435 ms"), std::string::npos) << t;
  EXPECT_NE(t.find("143.50 %"), std::string::npos) << t;
  EXPECT_NE(t.find("REFUSED"), std::string::npos) << t;
  EXPECT_NE(t.find("1.794 ms"), std::string::npos) << t;  // shortest feasible period
  EXPECT_EQ(t.find(" OK "), std::string::npos) << t;
}

// Bad arguments are a UsageError (exit 2); a bad file is failed work (exit 1, README).
TEST(BusloadCli, BadArgumentsAreAUsageErrorBadFilesNot) {
  std::ostringstream out;
  EXPECT_THROW(run_busload(BusloadOptions{kSimConfig.string(), 0.0, false}, out), UsageError);
  EXPECT_THROW(run_busload(BusloadOptions{kSimConfig.string(), -1.0, false}, out), UsageError);
  EXPECT_THROW(run_busload(BusloadOptions{kSimConfig.string(), std::nan(""), false}, out), UsageError);
  TempDir dir;
  const fs::path bad = dir.path() / "bad.yaml";
  std::ofstream(bad) << "format: coweld-fw/1\nname: x\nrobots: []\n";
  try {
    run_busload(BusloadOptions{bad.string(), std::nullopt, false}, out);
    ADD_FAILURE() << "an empty robot list was accepted";
  } catch (const UsageError& e) {
    ADD_FAILURE() << "a wrong file is not a wrong command line: " << e.what();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(bad.string() + ":3:"), std::string::npos) << e.what();
  }
}

// The real binary: exit 0 within the limit, 1 over it or for a bad file, 2 for bad arguments.
TEST(BusloadCli, BinaryExitCodes) {
  const std::string coweld = std::string(COWELD_BIN_DIR) + "/coweld";
  const ShellRun help = sh(coweld + " busload --help");
  if (help.exit_code != 0) GTEST_SKIP() << "this coweld has no busload command yet: " << help.out;
  const ShellRun fine = sh(coweld + " busload --config " + quoted(kSimConfig));
  EXPECT_EQ(fine.exit_code, 0) << fine.out;
  EXPECT_NE(fine.out.find("robot3"), std::string::npos) << fine.out;
  const ShellRun over = sh(coweld + " busload --config " + quoted(kSimConfig) + " --period 0.001");
  EXPECT_EQ(over.exit_code, 1) << over.out;
  EXPECT_NE(over.out.find("REFUSED"), std::string::npos) << over.out;
  const ShellRun json = sh("{ " + coweld + " busload --json --config " + quoted(kSimConfig) + " --period 0.001 2>/dev/null; }");
  EXPECT_EQ(json.exit_code, 1);
  EXPECT_FALSE(nlohmann::json::parse(json.out)["ok"].get<bool>()) << json.out;
  EXPECT_EQ(sh(coweld + " busload --config " + quoted(kSimConfig) + " --period 0").exit_code, 2);
  // A missing or wrong file is failed work (1), as for every command (README).
  EXPECT_EQ(sh(coweld + " busload --config /nonexistent.yaml").exit_code, 1);
  EXPECT_EQ(sh(coweld + " busload --config " + quoted(kSource / "data" / "cells" / "paper.yaml")).exit_code, 1);
}

// tools/flash --dry-run prints every step and touches nothing: the board does not exist.
TEST(FlashTool, DryRunPrintsEveryStep) {
  TempDir dir;
  const fs::path key = dir.path() / "host.pub";
  std::ofstream(key) << std::string(64, 'a') << "\n";
  const fs::path board_key = dir.path() / "board.key";
  coweld::write_secret_key_file(board_key, coweld::generate_key_pair().secret_key);
  const std::string flash = (kSource / "tools" / "flash").string();
  const ShellRun r = sh(flash + " --board board.invalid --user op --dry-run --deb /nowhere/coweld-fw_0.1.0_amd64.deb"
                   " --config " + quoted(kSource / "data" / "controllers" / "paper-linux.yaml") +
                   " --key " + quoted(key) + " --controller-key " + quoted(board_key) + " --build-dir " +
                   quoted(dir.path() / "none"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  for (const std::string step :
       {"dpkg --print-architecture); [ \"$a\" = amd64 ]", "systemctl is-active --quiet coweld-fw.service", "scp ", "op@board.invalid:/tmp/coweld-flash.",
        "sudo dpkg -i /tmp/coweld-flash.", "/coweld-fw_0.1.0_amd64.deb",
        "/etc/coweld/controller.yaml", "/etc/coweld/host.pub", "mkdir -m 0700 -p /tmp/coweld-flash.",
        "sudo install -m 0600 -o coweld -g coweld /tmp/coweld-flash.", "/board.key /etc/coweld/controller.key",
        "/usr/share/coweld/tools/preflight",
        "sudo systemctl enable coweld-fw.service"}) {
    EXPECT_NE(r.out.find(step), std::string::npos) << "missing '" << step << "' in:\n" << r.out;
  }
  EXPECT_EQ(r.out.find("systemctl start"), r.out.rfind("systemctl start")) << "the service is only enabled";
  // The order matters: install before enabling, and nothing started.
  EXPECT_LT(r.out.find("dpkg -i"), r.out.find("systemctl enable")) << r.out;
  EXPECT_LT(r.out.find("preflight"), r.out.find("systemctl enable")) << r.out;
  // The board's architecture is checked before anything on it changes.
  EXPECT_LT(r.out.find("dpkg --print-architecture"), r.out.find("systemctl is-active")) << r.out;
  // The controller key lands after dpkg -i made the service user, and before the preflight.
  EXPECT_LT(r.out.find("dpkg -i"), r.out.find("/etc/coweld/controller.key")) << r.out;
  EXPECT_LT(r.out.find("/etc/coweld/controller.key"), r.out.find("/usr/share/coweld/tools/preflight")) << r.out;
  // A controller key that others may read is refused before anything runs.
  fs::permissions(board_key, fs::perms::group_read, fs::perm_options::add);
  const ShellRun leaky = sh(flash + " --board board.invalid --dry-run --deb /nowhere/coweld-fw_0.1.0_amd64.deb"
                            " --controller-key " + quoted(board_key));
  EXPECT_EQ(leaky.exit_code, 2) << leaky.out;
  EXPECT_NE(leaky.out.find("mode 640"), std::string::npos) << leaky.out;
  // Without --deb it would build the packages: printed, not run.
  const ShellRun build = sh(flash + " --board b --dry-run --build-dir " + quoted(dir.path() / "pkg"));
  ASSERT_EQ(build.exit_code, 0) << build.out;
  EXPECT_NE(build.out.find("cpack -G DEB"), std::string::npos) << build.out;
  EXPECT_FALSE(fs::exists(dir.path() / "pkg"));
  // Mistakes are refused before anything runs.
  EXPECT_EQ(sh(flash + " --dry-run").exit_code, 2);
  EXPECT_EQ(sh(flash + " --board b --dry-run --deb notadeb.txt").exit_code, 2);
  EXPECT_EQ(sh(flash + " --board b --bogus").exit_code, 2);
  EXPECT_EQ(sh(flash + " --board b --config /nonexistent.yaml").exit_code, 2);
}

// tools/preflight on this machine (not a controller board): it runs `coweld-fw --preflight`
// (firmware/app/preflight.hpp, tests/firmware/test_preflight.cpp), prints the table and fails on what a
// board would need; without a coweld-fw it says so in the same table.
TEST(PreflightTool, PrintsATableAndFailsOffBoard) {
  const std::string preflight = (kSource / "tools" / "preflight").string();
  const ShellRun missing = sh(preflight + " --no-service --fw /nonexistent/coweld-fw --config " +
                              quoted(kSource / "data" / "controllers" / "paper-linux.yaml"));
  EXPECT_EQ(missing.exit_code, 1) << missing.out;
  EXPECT_NE(missing.out.find("FAIL  coweld-fw"), std::string::npos) << missing.out;
  EXPECT_NE(missing.out.find("failed,"), std::string::npos) << missing.out;
  EXPECT_EQ(sh(preflight + " --bogus").exit_code, 2);
  const std::string fw = COWELD_FW;
  if (!fs::exists(fw)) GTEST_SKIP() << fw << " is not built";
  // The shipped config names host.pub and controller.key next to it: a copy with both keys.
  TempDir dir;
  coweld::test::copy_with_loopback_sensors(kSource / "data" / "controllers" / "paper-linux.yaml",
                                          dir.path() / "controller.yaml");
  std::ofstream(dir.path() / "host.pub") << std::string(64, 'a') << "\n";
  coweld::write_secret_key_file(dir.path() / "controller.key", coweld::generate_key_pair().secret_key);
  const ShellRun r = sh(preflight + " --no-service --fw " + quoted(fs::path(fw)) + " --config " + quoted(dir.path() / "controller.yaml"));
  EXPECT_EQ(r.exit_code, 1) << r.out;  // no PREEMPT_RT, no CAN interfaces, no F/T sensors here
  for (const std::string row : {"kernel", "rtprio", "memlock", "isolation", "clock", "config", "can:can0",
                                "can:can1", "can:can2", "ft:robot1"}) {
    EXPECT_NE(r.out.find(" " + row + " "), std::string::npos) << "no row '" << row << "' in:\n" << r.out;
  }
  EXPECT_NE(r.out.find("PASS  config"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("FAIL  can:can0"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("failed,"), std::string::npos) << r.out;
}

// The Debian packages' Depends (top-level CMakeLists.txt, as written into CPackConfig.cmake)
// must name the package of every shared library the built programs NEED.
std::string cpack_variable(const std::string& config, const std::string& name) {
  const std::string key = "set(" + name + " \"";
  const auto at = config.find(key);
  if (at == std::string::npos) return {};
  const auto begin = at + key.size();
  return config.substr(begin, config.find('"', begin) - begin);
}

TEST(DebDepends, CoverEveryNeededLibrary) {
  const fs::path build = fs::path(COWELD_BIN_DIR).parent_path();
  std::ifstream in(build / "CPackConfig.cmake");
  const std::string config((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (config.empty()) GTEST_SKIP() << "no CPackConfig.cmake in " << build;
  if (sh("command -v readelf && command -v dpkg && command -v gcc").exit_code != 0) {
    GTEST_SKIP() << "needs readelf, dpkg and gcc";
  }
  const std::pair<const char*, fs::path> programs[] = {
      {"CPACK_DEBIAN_FW_PACKAGE_DEPENDS", build / "firmware" / "coweld-fw"},
      {"CPACK_DEBIAN_HOST_PACKAGE_DEPENDS", build / "host" / "coweld"}};
  for (const auto& [variable, program] : programs) {
    if (!fs::exists(program)) {
      std::cout << "[ SKIPPED  ] " << program << " is not built\n";
      continue;
    }
    const std::string depends = cpack_variable(config, variable);
    ASSERT_FALSE(depends.empty()) << variable;
    const ShellRun needed =
        sh("readelf -d " + quoted(program) + " | sed -n 's/.*Shared library: \\[\\(.*\\)\\]/\\1/p'");
    ASSERT_EQ(needed.exit_code, 0) << needed.out;
    // One dpkg -S for all (it is slow); usrmerge: the database has /lib or /usr/lib.
    std::string names = needed.out;
    for (char& c : names) c = c == '\n' ? ' ' : c;
    const ShellRun owners = sh(
        "{ arch=$(gcc -print-multiarch); set --; for n in " + names +
        "; do set -- \"$@\" /lib/$arch/$n /usr/lib/$arch/$n; done; dpkg -S \"$@\" 2>/dev/null; } | tr '\\n' ' '");
    std::istringstream lines(needed.out);
    int count = 0;
    for (std::string lib; std::getline(lines, lib);) {
      ++count;
      // "zlib1g:amd64: /lib/x86_64-linux-gnu/libz.so.1"
      const auto at = owners.out.find("/" + lib + " ");
      ASSERT_NE(at, std::string::npos) << program << " needs " << lib << ", which no package owns: " << owners.out;
      const auto line_start = owners.out.rfind(' ', owners.out.rfind(": ", at) - 1);
      const std::string owner = owners.out.substr(line_start + 1, owners.out.find(':', line_start + 1) - line_start - 1);
      EXPECT_NE(depends.find(owner + " ("), std::string::npos)
          << program.filename() << " links " << lib << " of " << owner << ", missing from " << variable << ": "
          << depends;
    }
    EXPECT_GE(count, 3) << needed.out;  // at least libc6, libstdc++6, libgcc-s1
  }
}

TEST(DeployScripts, ShellcheckClean) {
  if (sh("command -v shellcheck").exit_code != 0) GTEST_SKIP() << "shellcheck is not installed";
  const ShellRun r = sh("shellcheck " + quoted(kSource / "tools" / "flash") + " " + quoted(kSource / "tools" / "preflight") +
                        " " + quoted(kSource / "tools" / "launch"));
  EXPECT_EQ(r.exit_code, 0) << r.out;
}

}  // namespace
}  // namespace coweld::cli
