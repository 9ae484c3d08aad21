// coweld-fw --preflight (firmware/app/preflight.hpp): the pure evaluations against made-up facts,
// the probes of this machine against what the test finds itself (this is not a controller
// board: no PREEMPT_RT kernel, no AF_CAN), an F/T sensor that answers (board/sim's simulated
// EtherDAQ sensor on loopback) and one that does not, and the real binary's table and exit.
#include "support/shell_run.hpp"
#include "support/loopback_config.hpp"
#include "support/temp_dir.hpp"
#include "board/linux/udp_datagram.hpp"
#include "board/sim/sim_ft_server.hpp"
#include "common/link/signing.hpp"
#include "firmware/app/preflight.hpp"

#include <gtest/gtest.h>

#include <linux/can.h>
#include <linux/can/netlink.h>
#include <netinet/in.h>
#include <pthread.h>
#include <sched.h>
#include <sys/socket.h>
#include <sys/utsname.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace coweld::fw {
namespace {
namespace fs = std::filesystem;

const fs::path kSource = fs::path(COWELD_DATA_DIR).parent_path();

using coweld::test::ShellRun;
using coweld::test::sh;

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

// A TempDir named after this test file.
struct TempDir : coweld::test::TempDir {
  TempDir() : coweld::test::TempDir("coweld-preflight") {}
};

// The shipped board config with a key next to it, as tools/flash installs it.
fs::path board_config(const TempDir& dir) {
  const fs::path cfg = dir.path() / "controller.yaml";
  coweld::test::copy_with_loopback_sensors(kSource / "data" / "controllers" / "paper-linux.yaml", cfg);
  std::ofstream(dir.path() / "host.pub") << std::string(64, 'a') << "\n";
  // controller_secret_key_file: controller.key, the controller's own key (0600).
  write_secret_key_file(dir.path() / "controller.key", generate_key_pair().secret_key);
  return cfg;
}

TEST(Preflight, ParseCpuList) {
  EXPECT_EQ(parse_cpu_list("0-2,5"), (std::vector<int>{0, 1, 2, 5}));
  EXPECT_EQ(parse_cpu_list("managed_irq,domain,1-3"), (std::vector<int>{1, 2, 3}));
  EXPECT_EQ(parse_cpu_list("3"), (std::vector<int>{3}));
  EXPECT_TRUE(parse_cpu_list("").empty());
  EXPECT_TRUE(parse_cpu_list("x-y,").empty());
}

TEST(Preflight, Kernel) {
  const auto rt = check_kernel(board::KernelRtInfo{true, "/sys/kernel/realtime = 1"});
  EXPECT_EQ(rt.status, CheckStatus::kPass);
  const auto plain = check_kernel(board::KernelRtInfo{false, "uname -v: #1 SMP PREEMPT_DYNAMIC"});
  EXPECT_EQ(plain.status, CheckStatus::kFail);
  EXPECT_TRUE(has(plain.detail, "PREEMPT_DYNAMIC")) << plain.detail;
  EXPECT_TRUE(has(plain.fix, "linux-image-rt")) << plain.fix;
}

TEST(Preflight, Isolation) {
  EXPECT_EQ(check_isolation(1, "root=/dev/sda1", std::string("1"), 4).status, CheckStatus::kPass);
  EXPECT_EQ(check_isolation(2, "quiet isolcpus=managed_irq,domain,1-2", std::nullopt, 4).status, CheckStatus::kPass);
  EXPECT_EQ(check_isolation(3, "nohz_full=3", std::string(""), 4).status, CheckStatus::kPass);
  const auto no = check_isolation(1, "quiet isolcpus=2", std::string("2"), 4);
  EXPECT_EQ(no.status, CheckStatus::kWarn);
  EXPECT_TRUE(has(no.fix, "isolcpus=1 nohz_full=1 rcu_nocbs=1")) << no.fix;
  EXPECT_EQ(check_isolation(-1, "", std::string(""), 4).status, CheckStatus::kWarn);
  const auto missing = check_isolation(8, "isolcpus=8", std::string("8"), 4);
  EXPECT_EQ(missing.status, CheckStatus::kFail);
  EXPECT_TRUE(has(missing.detail, "4 CPUs")) << missing.detail;
}

TEST(Preflight, CanEvaluation) {
  FwCanConfig can;
  can.kind = CanKind::kSocketcan;
  can.interface = "can0";
  can.bitrate = 1e6;
  CanProbe good;
  good.af_can = good.exists = good.is_can = good.up = good.lib = true;
  good.bitrate = 1000000;
  good.state = CAN_STATE_ERROR_ACTIVE;
  EXPECT_EQ(check_can(can, good).status, CheckStatus::kPass);
  EXPECT_EQ(check_can(can, good).name, "can:can0");

  CanProbe p = good;
  p.af_can = false;
  p.af_can_errno = EAFNOSUPPORT;
  auto c = check_can(can, p);
  EXPECT_EQ(c.status, CheckStatus::kFail);
  EXPECT_TRUE(has(c.detail, "no SocketCAN")) << c.detail;
  EXPECT_TRUE(has(c.fix, "modprobe can can_raw")) << c.fix;

  p = good;
  p.exists = false;
  EXPECT_EQ(check_can(can, p).status, CheckStatus::kFail);
  p = good;
  p.is_can = false;
  EXPECT_EQ(check_can(can, p).status, CheckStatus::kFail);
  p = good;
  p.up = false;
  c = check_can(can, p);
  EXPECT_EQ(c.status, CheckStatus::kFail);
  EXPECT_TRUE(has(c.fix, "ip link set can0 type can bitrate 1000000")) << c.fix;
  p = good;
  p.bitrate = 500000;
  c = check_can(can, p);
  EXPECT_EQ(c.status, CheckStatus::kFail);
  EXPECT_TRUE(has(c.detail, "500000")) << c.detail;
  p = good;
  p.state = CAN_STATE_BUS_OFF;
  c = check_can(can, p);
  EXPECT_EQ(c.status, CheckStatus::kFail);
  EXPECT_TRUE(has(c.detail, "BUS-OFF")) << c.detail;
  p = good;
  p.state = CAN_STATE_ERROR_PASSIVE;
  EXPECT_EQ(check_can(can, p).status, CheckStatus::kWarn);
  p = good;
  p.lib = false;
  c = check_can(can, p);
  EXPECT_EQ(c.status, CheckStatus::kWarn);
  EXPECT_TRUE(has(c.fix, "libsocketcan2")) << c.fix;
  p = good;
  p.bitrate.reset();  // vcan
  EXPECT_EQ(check_can(can, p).status, CheckStatus::kWarn);
}

FwCanConfig can0_config() {
  FwCanConfig can;
  can.kind = CanKind::kSocketcan;
  can.interface = "can0";
  can.bitrate = 1e6;
  return can;
}

// A CAN interface that is there, as probe_can reports it.
CanProbe can0_probe() {
  CanProbe p;
  p.af_can = p.exists = p.is_can = p.up = p.lib = true;
  p.bitrate = 1000000;
  p.state = CAN_STATE_ERROR_ACTIVE;
  p.sysfs = "/sys/class/net/can0";
  return p;
}

TEST(Preflight, CanTxQueueLen) {
  const FwCanConfig can = can0_config();
  CanProbe p = can0_probe();
  p.txqueuelen = 10;  // the kernel's default for a CAN device
  auto c = check_can_txqueue(can, p);
  EXPECT_EQ(c.name, "txq:can0");
  EXPECT_EQ(c.status, CheckStatus::kFail);
  EXPECT_TRUE(has(c.detail, "can0 txqueuelen 10 < 64 (/sys/class/net/can0/tx_queue_len)")) << c.detail;
  EXPECT_TRUE(has(c.detail, "ENOBUFS")) << c.detail;
  EXPECT_TRUE(has(c.fix, "ip link set can0 txqueuelen 64")) << c.fix;
  EXPECT_TRUE(has(c.fix, "--fix")) << c.fix;
  EXPECT_TRUE(has(c.fix, "ATTR{tx_queue_len}=\"64\"")) << c.fix;

  p.txqueuelen = 64;
  c = check_can_txqueue(can, p);
  EXPECT_EQ(c.status, CheckStatus::kPass) << c.detail;
  EXPECT_TRUE(has(c.detail, "can0 txqueuelen 64")) << c.detail;
  p.txqueuelen = 1000;
  EXPECT_EQ(check_can_txqueue(can, p).status, CheckStatus::kPass);

  p.txqueuelen.reset();
  c = check_can_txqueue(can, p);
  EXPECT_EQ(c.status, CheckStatus::kWarn);
  EXPECT_TRUE(has(c.detail, "/sys/class/net/can0/tx_queue_len unreadable")) << c.detail;

  p = CanProbe{};
  p.sysfs = "/sys/class/net/can0";  // missing interface
  c = check_can_txqueue(can, p);
  EXPECT_EQ(c.status, CheckStatus::kFail);
  EXPECT_TRUE(has(c.detail, "no network interface can0 (/sys/class/net/can0)")) << c.detail;
  EXPECT_TRUE(has(c.fix, "ip -details link show")) << c.fix;
}

TEST(Preflight, CanRestartMs) {
  const FwCanConfig can = can0_config();
  CanProbe p = can0_probe();
  p.restart_ms = 0;
  auto c = check_can_restart(can, p);
  EXPECT_EQ(c.name, "restart:can0");
  EXPECT_EQ(c.status, CheckStatus::kFail);
  EXPECT_TRUE(has(c.detail, "can0 restart-ms 0 (need > 0")) << c.detail;
  EXPECT_TRUE(has(c.detail, "bus-off")) << c.detail;
  EXPECT_TRUE(
      has(c.fix, "ip link set can0 down && ip link set can0 type can restart-ms 100 && ip link set can0 up"))
      << c.fix;
  EXPECT_TRUE(has(c.fix, "only be set while the link is down")) << c.fix;
  EXPECT_TRUE(has(c.fix, "RestartSec=100ms")) << c.fix;

  p.restart_ms = 100;
  c = check_can_restart(can, p);
  EXPECT_EQ(c.status, CheckStatus::kPass) << c.detail;
  EXPECT_TRUE(has(c.detail, "can0 restart-ms 100")) << c.detail;

  p.restart_ms.reset();
  p.lib = p.ip = false;
  c = check_can_restart(can, p);
  EXPECT_EQ(c.status, CheckStatus::kWarn);
  EXPECT_TRUE(has(c.fix, "iproute2")) << c.fix;
  p.ip = true;  // ip answered, without a restart-ms: vcan
  EXPECT_EQ(check_can_restart(can, p).status, CheckStatus::kWarn);

  p = CanProbe{};
  p.sysfs = "/sys/class/net/can0";
  c = check_can_restart(can, p);
  EXPECT_EQ(c.status, CheckStatus::kFail);
  EXPECT_TRUE(has(c.detail, "no network interface can0")) << c.detail;
}

TEST(Preflight, CanDownFixSetsRestartAndQueueToo) {
  CanProbe p = can0_probe();
  p.up = false;
  const auto c = check_can(can0_config(), p);
  EXPECT_EQ(c.status, CheckStatus::kFail);
  EXPECT_TRUE(has(c.fix,
                  "ip link set can0 type can bitrate 1000000 restart-ms 100 && ip link set can0 txqueuelen 64 "
                  "&& ip link set can0 up"))
      << c.fix;
  // Without libsocketcan, `ip -details` gives the bitrate and state.
  p = can0_probe();
  p.lib = false;
  p.ip = true;
  EXPECT_EQ(check_can(can0_config(), p).status, CheckStatus::kPass);
}

// What `ip -details link show` prints (iproute2 6.x): an SJA1000 at 1 Mbit/s, a CAN FD
// controller that was never configured, and a vcan.
const char* const kIpCan0 =
    "3: can0: <NOARP,UP,LOWER_UP,ECHO> mtu 16 qdisc pfifo_fast state UP mode DEFAULT group default qlen 10\n"
    "    link/can  promiscuity 0  allmulti 0 minmtu 0 maxmtu 0 \n"
    "    can state ERROR-ACTIVE (berr-counter tx 0 rx 0) restart-ms 0 \n"
    "\t  bitrate 1000000 sample-point 0.750\n"
    "\t  tq 125 prop-seg 2 phase-seg1 3 phase-seg2 2 sjw 1 brp 1\n"
    "\t  sja1000: tseg1 1..16 tseg2 1..8 sjw 1..4 brp 1..64 brp_inc 1\n"
    "\t  clock 8000000 numtxqueues 1 numrxqueues 1 gso_max_size 65536 gso_max_segs 65535 \n";
const char* const kIpCanFdDown =
    "4: can1: <NOARP,ECHO> mtu 72 qdisc noop state DOWN mode DEFAULT group default qlen 10\n"
    "    link/can  promiscuity 0 minmtu 0 maxmtu 0 \n"
    "    can <FD> state STOPPED restart-ms 100 \n"
    "\t  m_can: tseg1 2..256 tseg2 2..128 sjw 1..128 brp 1..512 brp_inc 1\n"
    "\t  m_can: dtseg1 1..32 dtseg2 1..16 dsjw 1..16 dbrp 1..32 dbrp_inc 1\n"
    "\t  dbitrate 5000000 dsample-point 0.750\n"
    "\t  clock 40000000 numtxqueues 1 numrxqueues 1 gso_max_size 65536 gso_max_segs 65535\n";
const char* const kIpVcan =
    "5: vcan0: <NOARP,UP,LOWER_UP> mtu 72 qdisc noqueue state UNKNOWN mode DEFAULT group default qlen 1000\n"
    "    link/can  promiscuity 0 minmtu 0 maxmtu 0 \n"
    "    vcan numtxqueues 1 numrxqueues 1 gso_max_size 65536 gso_max_segs 65535 \n";

TEST(Preflight, ParseIpCanDetails) {
  auto d = board::parse_ip_can_details(kIpCan0);
  EXPECT_TRUE(d.can);
  EXPECT_EQ(d.bitrate, std::optional<std::uint32_t>(1000000));
  EXPECT_EQ(d.state, std::optional<int>(CAN_STATE_ERROR_ACTIVE));  // not the first line's "state UP"
  EXPECT_EQ(d.restart_ms, std::optional<std::uint32_t>(0));
  d = board::parse_ip_can_details(kIpCanFdDown);
  EXPECT_TRUE(d.can);
  EXPECT_FALSE(d.bitrate) << *d.bitrate;  // no arbitration bitrate yet; "dbitrate" is not it
  EXPECT_EQ(d.state, std::optional<int>(CAN_STATE_STOPPED));
  EXPECT_EQ(d.restart_ms, std::optional<std::uint32_t>(100));
  d = board::parse_ip_can_details(kIpVcan);
  EXPECT_FALSE(d.can);
  EXPECT_FALSE(d.restart_ms);
  EXPECT_FALSE(board::parse_ip_can_details("").can);
}

// probe_can on a made-up /sys/class/net and ip output (this machine has no AF_CAN, no vcan).
TEST(Preflight, CanProbeOfAFakeSysTree) {
  TempDir dir;
  const fs::path net = dir.path() / "class-net";
  const auto iface = [&](const std::string& name, const std::string& type, const std::string& flags,
                         const std::string& qlen) {
    fs::create_directories(net / name);
    std::ofstream(net / name / "type") << type << "\n";
    std::ofstream(net / name / "flags") << flags << "\n";
    std::ofstream(net / name / "tx_queue_len") << qlen << "\n";
  };
  iface("can0", "280", "0x40c1", "10");  // IFF_UP | IFF_RUNNING | IFF_NOARP | IFF_ECHO
  iface("can1", "280", "0x40080", "64");
  iface("eth0", "1", "0x1003", "1000");
  std::vector<std::string> asked;
  board::CanProbeInputs in;
  in.sys_class_net = net.string();
  in.socketcan_lib = false;
  in.ip_details = [&asked](const std::string& i) -> std::optional<std::string> {
    asked.push_back(i);
    if (i == "can0") return std::string(kIpCan0);
    if (i == "can1") return std::string(kIpCanFdDown);
    return std::nullopt;
  };
  const FwCanConfig can = can0_config();

  CanProbe p = board::probe_can("can0", in);
  EXPECT_TRUE(p.exists);
  EXPECT_TRUE(p.is_can);
  EXPECT_TRUE(p.up);
  EXPECT_FALSE(p.lib);
  EXPECT_TRUE(p.ip);
  EXPECT_EQ(p.sysfs, (net / "can0").string());
  EXPECT_EQ(p.txqueuelen, std::optional<std::uint32_t>(10));
  EXPECT_EQ(p.bitrate, std::optional<std::uint32_t>(1000000));
  EXPECT_EQ(p.state, std::optional<int>(CAN_STATE_ERROR_ACTIVE));
  EXPECT_EQ(p.restart_ms, std::optional<std::uint32_t>(0));
  auto c = check_can_txqueue(can, p);
  EXPECT_EQ(c.status, CheckStatus::kFail);
  EXPECT_TRUE(has(c.detail, "txqueuelen 10 < 64 (" + (net / "can0" / "tx_queue_len").string() + ")")) << c.detail;
  EXPECT_EQ(check_can_restart(can, p).status, CheckStatus::kFail);
  p.af_can = true;  // as on a board
  EXPECT_EQ(check_can(can, p).status, CheckStatus::kPass) << check_can(can, p).detail;

  p = board::probe_can("can1", in);
  EXPECT_FALSE(p.up);
  EXPECT_EQ(p.txqueuelen, std::optional<std::uint32_t>(64));
  EXPECT_EQ(p.restart_ms, std::optional<std::uint32_t>(100));
  EXPECT_EQ(check_can_txqueue(can, p).status, CheckStatus::kPass);
  EXPECT_EQ(check_can_restart(can, p).status, CheckStatus::kPass);

  p = board::probe_can("eth0", in);
  EXPECT_TRUE(p.exists);
  EXPECT_FALSE(p.is_can);
  EXPECT_FALSE(p.ip);  // ip is asked about CAN interfaces only
  EXPECT_EQ(check_can_restart(can, p).status, CheckStatus::kFail);

  p = board::probe_can("can9", in);
  EXPECT_FALSE(p.exists);
  EXPECT_FALSE(p.txqueuelen);
  EXPECT_EQ(check_can_txqueue(can, p).status, CheckStatus::kFail);
  EXPECT_TRUE(has(check_can_txqueue(can, p).detail, "no network interface can0"))
      << check_can_txqueue(can, p).detail;
  EXPECT_EQ(asked, (std::vector<std::string>{"can0", "can1"}));

  // No ip (and no libsocketcan): restart-ms unknown, a WARN that says so.
  in.ip_details = [](const std::string&) -> std::optional<std::string> { return std::nullopt; };
  p = board::probe_can("can0", in);
  EXPECT_FALSE(p.ip);
  EXPECT_FALSE(p.restart_ms);
  c = check_can_restart(can, p);
  EXPECT_EQ(c.status, CheckStatus::kWarn);
  EXPECT_TRUE(has(c.detail, "restart-ms unknown")) << c.detail;
}

// The config row fails, with the fix, when a key the controller cannot run without is missing:
// the host's (jobs and commands) or the controller's own (it signs every answer).
TEST(Preflight, ConfigRowNeedsBothKeys) {
  TempDir dir;
  FwConfig config = read_fw_config(board_config(dir));
  for (auto& r : config.robots) r.ft.reset();  // no F/T probe: nothing is sent anywhere
  board::CanProbeInputs in;
  in.sys_class_net = (dir.path() / "no-net").string();
  in.socketcan_lib = false;
  in.ip_details = [](const std::string&) -> std::optional<std::string> { return std::nullopt; };
  const auto row = [&] { return *run_preflight(&config, "", PreflightOptions{false, 0.01}, in).find("config"); };
  EXPECT_EQ(row().status, CheckStatus::kPass) << row().detail;
  EXPECT_TRUE(has(row().detail, "controller key set")) << row().detail;
  config.controller_secret_key.reset();
  EXPECT_EQ(row().status, CheckStatus::kFail);
  EXPECT_TRUE(has(row().detail, "controller key NOT set")) << row().detail;
  EXPECT_TRUE(has(row().fix, "--controller-key")) << row().fix;
  config.host_public_key.reset();
  EXPECT_EQ(row().status, CheckStatus::kFail);
  EXPECT_TRUE(has(row().fix, "host's public key")) << row().fix;
}

// run_preflight adds a CAN interface's queue and restart rows when it is there and a CAN one.
TEST(Preflight, RunAddsQueueAndRestartRowsPerInterface) {
  TempDir dir;
  const FwConfig config = read_fw_config(board_config(dir));
  const fs::path net = dir.path() / "class-net";
  fs::create_directories(net / "can0");
  std::ofstream(net / "can0" / "type") << "280\n";
  std::ofstream(net / "can0" / "flags") << "0x40c1\n";
  std::ofstream(net / "can0" / "tx_queue_len") << "10\n";
  board::CanProbeInputs in;
  in.sys_class_net = net.string();
  in.socketcan_lib = false;
  in.ip_details = [](const std::string& i) -> std::optional<std::string> {
    if (i == "can0") return std::string(kIpCan0);
    return std::nullopt;
  };
  const PreflightReport rep = run_preflight(&config, "", PreflightOptions{false, 0.05}, in);
  ASSERT_NE(rep.find("txq:can0"), nullptr);
  EXPECT_EQ(rep.find("txq:can0")->status, CheckStatus::kFail);
  ASSERT_NE(rep.find("restart:can0"), nullptr);
  EXPECT_EQ(rep.find("restart:can0")->status, CheckStatus::kFail);
  ASSERT_NE(rep.find("can:can1"), nullptr);  // not there: its link row says so, nothing more
  EXPECT_TRUE(has(rep.find("can:can1")->detail, "no SocketCAN") ||
              has(rep.find("can:can1")->detail, "no network"));
  EXPECT_EQ(rep.find("txq:can1"), nullptr);
  EXPECT_EQ(rep.find("restart:can1"), nullptr);
  std::ostringstream out;
  print_preflight(rep, out);
  EXPECT_TRUE(has(out.str(), "FAIL  txq:can0       can0 txqueuelen 10 < 64")) << out.str();
  EXPECT_TRUE(has(out.str(), "FAIL  restart:can0   can0 restart-ms 0")) << out.str();
}

TEST(Preflight, AffinityEvaluation) {
  board::AffinityProbe a;
  a.tried = true;
  a.started_on = "0";
  a.online = "0-1";
  a.cpuset = "0-1";
  auto c = check_affinity(1, a);
  EXPECT_EQ(c.name, "affinity");
  EXPECT_EQ(c.status, CheckStatus::kPass);
  EXPECT_TRUE(
      has(c.detail, "a thread started on CPUs 0 pinned itself to rt.cpu 1 (online 0-1, cgroup cpuset 0-1)"))
      << c.detail;
  a.error = EINVAL;
  a.cpuset = "0";
  c = check_affinity(1, a);
  EXPECT_EQ(c.status, CheckStatus::kFail);
  EXPECT_TRUE(has(c.detail, "could not pin itself to rt.cpu 1")) << c.detail;
  EXPECT_TRUE(has(c.detail, "cgroup cpuset 0")) << c.detail;
  EXPECT_TRUE(has(c.fix, "AllowedCPUs=")) << c.fix;
  EXPECT_EQ(check_affinity(-1, board::AffinityProbe{}).status, CheckStatus::kPass);
}

// The preflight counterpart of rt_setup's narrowed start: this thread narrowed to CPU 0 (as
// under CPUAffinity=0), the probe thread it starts must still reach CPU 1.
TEST(Preflight, AffinityFromANarrowedStart) {
  if (sysconf(_SC_NPROCESSORS_ONLN) < 2) GTEST_SKIP() << "only one CPU online";
  cpu_set_t saved;
  CPU_ZERO(&saved);
  ASSERT_EQ(sched_getaffinity(0, sizeof saved, &saved), 0);
  cpu_set_t zero;
  CPU_ZERO(&zero);
  CPU_SET(0, &zero);
  if (sched_setaffinity(0, sizeof zero, &zero) != 0) GTEST_SKIP() << "cannot narrow to CPU 0";
  const PreflightCheck c = check_affinity(1);
  ASSERT_EQ(sched_setaffinity(0, sizeof saved, &saved), 0);
  // Whether CPU 1 is allowed at all (cgroup cpuset), asked directly.
  int direct = -1;
  std::thread t([&direct] {
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(1, &one);
    direct = sched_setaffinity(0, sizeof one, &one);
  });
  t.join();
  EXPECT_EQ(c.status, direct == 0 ? CheckStatus::kPass : CheckStatus::kFail) << c.detail;
  EXPECT_TRUE(has(c.detail, "started on CPUs 0 ")) << c.detail;
  cpu_set_t now;
  CPU_ZERO(&now);
  ASSERT_EQ(sched_getaffinity(0, sizeof now, &now), 0);
  EXPECT_TRUE(CPU_EQUAL(&now, &saved));
}

// tools/preflight's service rows against a made-up systemctl (the unit is not installed here):
// the unit's CPUAffinity and AllowedCPUs against the config's rt.cpu 1.
TEST(Preflight, ToolChecksTheUnitsCpuAffinity) {
  if (sysconf(_SC_NPROCESSORS_ONLN) < 2) GTEST_SKIP() << "rt.cpu 1 needs two CPUs";
  TempDir dir;
  const fs::path cfg = board_config(dir);
  const fs::path fake = dir.write("systemctl",
                                  "#!/bin/sh\n"
                                  "case \"$1\" in\n"
                                  "  cat) exit 0 ;;\n"
                                  "  show) case \"$3\" in\n"
                                  "    LimitRTPRIO) echo 95 ;;\n"
                                  "    LimitMEMLOCK) echo infinity ;;\n"
                                  "    CPUAffinity) echo \"$FAKE_AFFINITY\" ;;\n"
                                  "    AllowedCPUs) echo \"$FAKE_ALLOWED\" ;;\n"
                                  "  esac ;;\n"
                                  "esac\n");
  fs::permissions(fake, fs::perms::owner_all);
  const auto run = [&](const std::string& affinity, const std::string& allowed) {
    return sh("COWELD_SYSTEMCTL='" + fake.string() + "' FAKE_AFFINITY='" + affinity + "' FAKE_ALLOWED='" +
              allowed + "' '" + (kSource / "tools" / "preflight").string() + "' --fw /bin/true --config '" +
              cfg.string() + "'");
  };
  ShellRun r = run("0", "");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(has(r.out, "PASS  service        LimitRTPRIO 95 >= rt.priority 80")) << r.out;
  EXPECT_TRUE(has(r.out, "PASS  service        CPUAffinity 0 keeps the non-RT threads off rt.cpu 1")) << r.out;
  r = run("", "");  // not set: every CPU
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(has(r.out, "WARN  service        CPUAffinity not set")) << r.out;
  EXPECT_TRUE(has(r.out, "fix: CPUAffinity=0 in coweld-fw.service")) << r.out;
  r = run("0-1", "");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_TRUE(has(r.out, "WARN  service        CPUAffinity 0-1 includes rt.cpu 1")) << r.out;
  r = run("1", "");
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_TRUE(has(r.out, "FAIL  service        CPUAffinity 1 is rt.cpu 1 only")) << r.out;
  EXPECT_TRUE(has(r.out, "fix: CPUAffinity=0 in coweld-fw.service")) << r.out;
  r = run("0", "0");
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_TRUE(has(r.out, "FAIL  service        AllowedCPUs 0 (the unit's cgroup cpuset) excludes rt.cpu 1"))
      << r.out;
  r = run("7", "");
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_TRUE(has(r.out, "FAIL  service        CPUAffinity 7 has no online CPU")) << r.out;
}

// What this machine is, found independently of the code under test.
bool kernel_is_rt() {
  std::ifstream f("/sys/kernel/realtime");
  int v = 0;
  if (f >> v && v == 1) return true;
  utsname u{};
  uname(&u);
  return has(u.version, "PREEMPT_RT");
}

bool af_can_available() {
  const int fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) return false;
  close(fd);
  return true;
}

TEST(Preflight, ThisMachine) {
  TempDir dir;
  const FwConfig config = read_fw_config(board_config(dir));
  const PreflightReport rep = run_preflight(&config, "", PreflightOptions{false, 0.2});
  for (const char* row : {"config", "kernel", "rtprio", "memlock", "isolation", "affinity", "clock", "can:can0",
                          "can:can1", "can:can2", "ft:robot1", "ft:robot2"}) {
    EXPECT_NE(rep.find(row), nullptr) << row;
  }
  ASSERT_NE(rep.find("config"), nullptr);
  EXPECT_EQ(rep.find("config")->status, CheckStatus::kPass) << rep.find("config")->detail;
  ASSERT_NE(rep.find("kernel"), nullptr);
  EXPECT_EQ(rep.find("kernel")->status, kernel_is_rt() ? CheckStatus::kPass : CheckStatus::kFail);
  ASSERT_NE(rep.find("can:can0"), nullptr);
  const auto& can0 = *rep.find("can:can0");
  if (!af_can_available()) {
    EXPECT_EQ(can0.status, CheckStatus::kFail);
    EXPECT_TRUE(has(can0.detail, "no SocketCAN")) << can0.detail;
  } else if (!fs::exists("/sys/class/net/can0")) {
    EXPECT_EQ(can0.status, CheckStatus::kFail);
    EXPECT_TRUE(has(can0.detail, "no network interface can0")) << can0.detail;
  }
  // 127.0.0.11 (the config's 192.168.1.11 moved to loopback) answers nothing.
  EXPECT_EQ(rep.find("ft:robot1")->status, CheckStatus::kFail) << rep.find("ft:robot1")->detail;
  if (!kernel_is_rt() || !af_can_available()) {
    EXPECT_GT(rep.failed(), 0);
    EXPECT_EQ(preflight_exit_code(rep), 1);
  }
  std::ostringstream out;
  print_preflight(rep, out);
  EXPECT_TRUE(has(out.str(), "RESULT CHECK")) << out.str();
  EXPECT_TRUE(has(out.str(), "      fix: ")) << out.str();
  EXPECT_TRUE(has(out.str(), "preflight: " + std::to_string(rep.failed()) + " failed, ")) << out.str();
}

// SCHED_FIFO is reported as permitted exactly when a thread of this test can take it.
TEST(Preflight, RtPermissionMatchesATry) {
  int rc = -1;
  std::thread t([&rc] {
    sched_param sp{};
    sp.sched_priority = 10;
    rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  });
  t.join();
  const auto c = check_rt_permissions(10);
  EXPECT_EQ(c.status, rc == 0 ? CheckStatus::kPass : CheckStatus::kFail) << c.detail;
  EXPECT_TRUE(has(c.detail, "RLIMIT_RTPRIO")) << c.detail;
  // The probe left this thread as it was.
  int policy = -1;
  sched_param sp{};
  pthread_getschedparam(pthread_self(), &policy, &sp);
  EXPECT_EQ(policy, SCHED_OTHER);
}

// A simulated sensor on a loopback socket, pumped on the wall clock as preflight runs, with the
// faults given, and its ft:ROBOT row (rate and status watched for rate_time seconds).
PreflightCheck ft_row_with(const sim::SimFtFaults& faults, const std::string& robot, double rate_time) {
  board::UdpDatagram link;  // unconnected: the sensor answers whoever asked
  EXPECT_EQ(link.open("127.0.0.1", 0), board::DatagramStatus::kOk);
  sim::SimFtServer server(link);
  server.set_faults(faults);
  std::atomic<bool> stop{false};
  std::thread pump([&] {
    const auto t0 = std::chrono::steady_clock::now();
    while (!stop.load()) {
      server.pump(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  FwFtConfig ft;
  ft.address = "127.0.0.1";
  ft.port = server.port();
  const PreflightCheck c = check_ft(robot, ft, 2.0, rate_time);
  stop.store(true);
  pump.join();
  return c;
}

TEST(Preflight, FtSensorThatAnswers) {
  const auto c = ft_row_with({}, "robot1", 2.0);
  EXPECT_EQ(c.status, CheckStatus::kPass) << c.detail;
  EXPECT_EQ(c.name, "ft:robot1");
  EXPECT_TRUE(has(c.detail, "answers")) << c.detail;
  EXPECT_TRUE(has(c.detail, "; rate ")) << c.detail;  // watched, within 5 % of 1000 Hz
}

// The rate and status part of the F/T bring-up check (firmware/app/ft_check.hpp): a sensor
// that streams slower than configured, or reports an error in its status word, fails its row.
TEST(Preflight, FtSensorAtALowRateFails) {
  sim::SimFtFaults f;
  f.max_rate_hz = 100.0;
  const PreflightCheck c = ft_row_with(f, "robot2", 0.5);
  EXPECT_EQ(c.status, CheckStatus::kFail) << c.detail;
  EXPECT_TRUE(has(c.detail, "; rate: ")) << c.detail;
  EXPECT_TRUE(has(c.detail, "configured 1000 Hz")) << c.detail;
  EXPECT_FALSE(c.fix.empty());
}

TEST(Preflight, FtSensorReportingAnErrorFails) {
  sim::SimFtFaults f;
  f.status = 0x80000000u;
  const PreflightCheck c = ft_row_with(f, "robot2", 0.5);
  EXPECT_EQ(c.status, CheckStatus::kFail) << c.detail;
  EXPECT_TRUE(has(c.detail, "report a sensor error, status 0x80000000")) << c.detail;
}

TEST(Preflight, FtSensorThatIsSilent) {
  // A port that nobody holds: a socket was bound to it and closed.
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof a), 0);
  socklen_t len = sizeof a;
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  close(fd);
  FwFtConfig ft;
  ft.address = "127.0.0.1";
  ft.port = ntohs(a.sin_port);
  const auto c = check_ft("robot2", ft, 0.2);
  EXPECT_EQ(c.status, CheckStatus::kFail) << c.detail;
  // Loopback reports the closed port (ICMP) to the re-sent request; a real network may not.
  EXPECT_TRUE(has(c.detail, "no record within 200 ms") || has(c.detail, "could not be sent (Connection refused)"))
      << c.detail;
  EXPECT_FALSE(c.fix.empty());
  FwFtConfig bad = ft;
  bad.address = "not.an.address";
  EXPECT_EQ(check_ft("robot2", bad, 0.1).status, CheckStatus::kFail);
}

TEST(Preflight, BinaryOnThisMachine) {
  const std::string fw = COWELD_FW;
  if (!fs::exists(fw)) GTEST_SKIP() << fw << " is not built";
  TempDir dir;
  const fs::path cfg = board_config(dir);
  const ShellRun r = sh("'" + fw + "' --preflight --config '" + cfg.string() + "'");
  if (!kernel_is_rt() || !af_can_available()) {
    EXPECT_EQ(r.exit_code, 1) << r.out;
  }
  if (!kernel_is_rt()) {
    EXPECT_TRUE(has(r.out, "FAIL  kernel")) << r.out;
  }
  if (!af_can_available()) {
    EXPECT_TRUE(has(r.out, "FAIL  can:can0")) << r.out;
  }
  EXPECT_TRUE(has(r.out, "PASS  config")) << r.out;
  EXPECT_TRUE(has(r.out, "preflight: ")) << r.out;
  // A config that does not read is a FAIL row, the machine's checks still run.
  std::ofstream(dir.path() / "bad.yaml") << "format: coweld-fw/1\nperiod: -1\n";
  const ShellRun bad = sh("'" + fw + "' --preflight --config '" + (dir.path() / "bad.yaml").string() + "'");
  EXPECT_EQ(bad.exit_code, 1) << bad.out;
  EXPECT_TRUE(has(bad.out, "FAIL  config")) << bad.out;
  EXPECT_TRUE(has(bad.out, " kernel ")) << bad.out;
  EXPECT_EQ(sh("'" + fw + "' --preflight").exit_code, 2);
  // tools/preflight is the same table (the service rows only where the unit is installed).
  const ShellRun tool = sh("'" + (kSource / "tools" / "preflight").string() + "' --no-service --fw '" + fw +
                           "' --config '" + cfg.string() + "'");
  EXPECT_EQ(tool.exit_code, r.exit_code) << tool.out;
  EXPECT_TRUE(has(tool.out, "RESULT CHECK")) << tool.out;
  // tools/launch: preflight first, nothing started when it fails.
  const ShellRun launch = sh("'" + (kSource / "tools" / "launch").string() + "' --dry-run --fw '" + fw +
                             "' --config '" + cfg.string() + "'");
  if (r.exit_code == 1) {
    EXPECT_EQ(launch.exit_code, 1) << launch.out;
    EXPECT_FALSE(has(launch.out, "systemctl start")) << launch.out;
  }
}

TEST(Launch, DryRunStartsAfterAPassingPreflight) {
  const std::string launch = (kSource / "tools" / "launch").string();
  const ShellRun svc = sh("'" + launch + "' --dry-run --fw /bin/true --config /etc/coweld/controller.yaml");
  EXPECT_EQ(svc.exit_code, 0) << svc.out;
  EXPECT_TRUE(has(svc.out, "+ /bin/true --preflight --config /etc/coweld/controller.yaml")) << svc.out;
  EXPECT_TRUE(has(svc.out, "systemctl start coweld-fw.service")) << svc.out;
  EXPECT_LT(svc.out.find("--preflight"), svc.out.find("systemctl start")) << svc.out;
  const ShellRun fg = sh("'" + launch + "' --dry-run --fw /bin/true --foreground -- --no-io");
  EXPECT_EQ(fg.exit_code, 0) << fg.out;
  EXPECT_TRUE(has(fg.out, "+ exec /bin/true --board linux --config /etc/coweld/controller.yaml --state-dir "
                          "/var/lib/coweld --no-io"))
      << fg.out;
  EXPECT_FALSE(has(fg.out, "systemctl")) << fg.out;
  const ShellRun fail = sh("'" + launch + "' --dry-run --fw /bin/false");
  EXPECT_EQ(fail.exit_code, 1) << fail.out;
  EXPECT_FALSE(has(fail.out, "systemctl start")) << fail.out;
  EXPECT_EQ(sh("'" + launch + "' --bogus").exit_code, 2);
  EXPECT_EQ(sh("'" + launch + "' --dry-run -- --no-io").exit_code, 2);
}

}  // namespace
}  // namespace coweld::fw
