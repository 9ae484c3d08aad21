// coweld-fw --preflight (firmware/app/preflight.hpp): the pure evaluations against made-up facts,
// the probes of this machine against what the test finds itself (this is not a controller
// board: no PREEMPT_RT kernel, no AF_CAN), an F/T sensor that answers (board/sim's simulated
// EtherDAQ sensor on loopback) and one that does not, and the real binary's table and exit.
#include "support/shell_run.hpp"
#include "support/temp_dir.hpp"
#include "board/linux/udp_datagram.hpp"
#include "board/sim/sim_ft_server.hpp"
#include "firmware/app/preflight.hpp"

#include <gtest/gtest.h>

#include <linux/can.h>
#include <linux/can/netlink.h>
#include <netinet/in.h>
#include <pthread.h>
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
  fs::copy_file(kSource / "data" / "controllers" / "paper-linux.yaml", cfg);
  std::ofstream(dir.path() / "host.pub") << std::string(64, 'a') << "\n";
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
  for (const char* row : {"config", "kernel", "rtprio", "memlock", "isolation", "clock", "can:can0", "can:can1",
                          "can:can2", "ft:robot1", "ft:robot2"}) {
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
  // 192.168.1.11 is no sensor of this machine.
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

TEST(Preflight, FtSensorThatAnswers) {
  board::UdpDatagram link;  // unconnected: the sensor answers whoever asked
  ASSERT_EQ(link.open("127.0.0.1", 0), board::DatagramStatus::kOk);
  sim::SimFtServer server(link);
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
  const auto c = check_ft("robot1", ft, 2.0);
  stop.store(true);
  pump.join();
  EXPECT_EQ(c.status, CheckStatus::kPass) << c.detail;
  EXPECT_EQ(c.name, "ft:robot1");
  EXPECT_TRUE(has(c.detail, "answers")) << c.detail;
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
