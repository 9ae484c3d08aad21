#include "firmware/preflight.hpp"

#include "firmware/ft_sensor_driver.hpp"

#include <dlfcn.h>
#include <linux/can.h>
#include <linux/can/netlink.h>
#include <net/if.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <thread>

namespace coweld::fw {
namespace {

std::optional<std::string> read_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  std::ostringstream s;
  s << in.rdbuf();
  std::string t = s.str();
  while (!t.empty() && (t.back() == '\n' || t.back() == ' ')) t.pop_back();
  return t;
}

std::string limit_text(rlim_t v) { return v == RLIM_INFINITY ? "unlimited" : std::to_string(v); }

PreflightCheck make(std::string name, CheckStatus s, std::string detail, std::string fix = {}) {
  return PreflightCheck{std::move(name), s, std::move(detail), std::move(fix)};
}

bool contains(const std::vector<int>& v, int x) { return std::find(v.begin(), v.end(), x) != v.end(); }

// The cpu list of one kernel parameter ("isolcpus=managed_irq,domain,1-3" -> {1, 2, 3}).
std::vector<int> cmdline_cpus(const std::string& cmdline, const std::string& key) {
  std::vector<int> out;
  std::istringstream words(cmdline);
  for (std::string w; words >> w;) {
    if (w.rfind(key + "=", 0) == 0) {
      const auto cpus = parse_cpu_list(w.substr(key.size() + 1));
      out.insert(out.end(), cpus.begin(), cpus.end());
    }
  }
  return out;
}

// libsocketcan, loaded on first use (see the header for why it is not linked).
struct SocketCanLib {
  void* handle = nullptr;
  int (*get_bittiming)(const char*, can_bittiming*) = nullptr;
  int (*get_state)(const char*, int*) = nullptr;
  int (*set_bitrate)(const char*, std::uint32_t) = nullptr;
  int (*do_start)(const char*) = nullptr;
  int (*do_stop)(const char*) = nullptr;
  bool ok() const { return get_bittiming && get_state && set_bitrate && do_start && do_stop; }
};

template <class F>
void load_symbol(void* h, const char* name, F& f) {
  f = reinterpret_cast<F>(dlsym(h, name));
}

const SocketCanLib& socketcan_lib() {
  static const SocketCanLib lib = [] {
    SocketCanLib l;
    l.handle = dlopen("libsocketcan.so.2", RTLD_NOW | RTLD_LOCAL);
    if (l.handle == nullptr) return l;
    load_symbol(l.handle, "can_get_bittiming", l.get_bittiming);
    load_symbol(l.handle, "can_get_state", l.get_state);
    load_symbol(l.handle, "can_set_bitrate", l.set_bitrate);
    load_symbol(l.handle, "can_do_start", l.do_start);
    load_symbol(l.handle, "can_do_stop", l.do_stop);
    return l;
  }();
  return lib;
}

const char* can_state_name(int s) {
  switch (s) {
    case CAN_STATE_ERROR_ACTIVE: return "ERROR-ACTIVE";
    case CAN_STATE_ERROR_WARNING: return "ERROR-WARNING";
    case CAN_STATE_ERROR_PASSIVE: return "ERROR-PASSIVE";
    case CAN_STATE_BUS_OFF: return "BUS-OFF";
    case CAN_STATE_STOPPED: return "STOPPED";
    case CAN_STATE_SLEEPING: return "SLEEPING";
    default: return "unknown";
  }
}

}  // namespace

const char* to_string(CheckStatus s) noexcept {
  switch (s) {
    case CheckStatus::pass: return "PASS";
    case CheckStatus::warn: return "WARN";
    case CheckStatus::fail: return "FAIL";
  }
  return "?";
}

int PreflightReport::failed() const noexcept {
  return static_cast<int>(std::count_if(checks.begin(), checks.end(),
                                        [](const PreflightCheck& c) { return c.status == CheckStatus::fail; }));
}

int PreflightReport::warned() const noexcept {
  return static_cast<int>(std::count_if(checks.begin(), checks.end(),
                                        [](const PreflightCheck& c) { return c.status == CheckStatus::warn; }));
}

const PreflightCheck* PreflightReport::find(const std::string& name) const noexcept {
  for (const auto& c : checks) {
    if (c.name == name) return &c;
  }
  return nullptr;
}

PreflightCheck check_kernel(const board::KernelRtInfo& info) {
  if (info.preempt_rt) return make("kernel", CheckStatus::pass, "PREEMPT_RT (" + info.evidence + ")");
  return make("kernel", CheckStatus::fail, "not a PREEMPT_RT kernel (" + info.evidence + ")",
              "install and boot a PREEMPT_RT kernel (Debian 12: apt install linux-image-rt-amd64 or "
              "linux-image-rt-arm64, then reboot into it)");
}

std::vector<int> parse_cpu_list(const std::string& list) {
  std::vector<int> out;
  std::istringstream parts(list);
  for (std::string part; std::getline(parts, part, ',');) {
    const auto cut = part.find_first_of(":/");  // "0-7:2/4" group syntax: take the range only
    if (cut != std::string::npos) part.resize(cut);
    const auto dash = part.find('-');
    const std::string a = part.substr(0, dash);
    const std::string b = dash == std::string::npos ? a : part.substr(dash + 1);
    const auto digits = [](const std::string& s) {
      return !s.empty() && s.size() < 6 && std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
    };
    if (!digits(a) || !digits(b)) continue;
    const int lo = std::stoi(a);
    const int hi = std::stoi(b);
    for (int c = lo; c <= hi; ++c) out.push_back(c);
  }
  return out;
}

PreflightCheck check_isolation(int cpu, const std::string& cmdline, const std::optional<std::string>& isolated,
                               int cpus) {
  const std::string fix_words = "isolcpus=" + std::to_string(cpu < 0 ? 1 : cpu) +
                                " nohz_full=" + std::to_string(cpu < 0 ? 1 : cpu) +
                                " rcu_nocbs=" + std::to_string(cpu < 0 ? 1 : cpu);
  const std::string boot_fix = "add '" + fix_words +
                               "' to the kernel command line (GRUB_CMDLINE_LINUX in /etc/default/grub, "
                               "update-grub, reboot; or the board's boot loader)";
  if (cpu < 0) {
    return make("isolation", CheckStatus::warn, "rt.cpu is -1: the RT thread is not pinned to a CPU",
                "set rt.cpu in the config to an isolated CPU and " + boot_fix);
  }
  if (cpus > 0 && cpu >= cpus) {
    return make("isolation", CheckStatus::fail,
                "rt.cpu " + std::to_string(cpu) + " does not exist (" + std::to_string(cpus) + " CPUs online)",
                "set rt.cpu to a CPU of this board (0.." + std::to_string(cpus - 1) + ")");
  }
  const auto sys = isolated ? parse_cpu_list(*isolated) : std::vector<int>{};
  const auto iso = cmdline_cpus(cmdline, "isolcpus");
  const auto nohz = cmdline_cpus(cmdline, "nohz_full");
  const std::string c = std::to_string(cpu);
  if (contains(sys, cpu) || contains(iso, cpu)) {
    return make("isolation", CheckStatus::pass,
                "CPU " + c + " is isolated (/sys/devices/system/cpu/isolated: " +
                    (isolated ? (isolated->empty() ? "empty" : *isolated) : "unreadable") + ")" +
                    (contains(nohz, cpu) ? ", nohz_full" : ""));
  }
  if (contains(nohz, cpu)) {
    return make("isolation", CheckStatus::pass, "CPU " + c + " is nohz_full (not in isolcpus)");
  }
  return make("isolation", CheckStatus::warn,
              "rt.cpu " + c + " is not isolated (/sys/devices/system/cpu/isolated: " +
                  (isolated ? (isolated->empty() ? "empty" : *isolated) : "unreadable") +
                  "; no isolcpus/nohz_full for it on /proc/cmdline): other tasks share it",
              boot_fix);
}

PreflightCheck check_can(const FwCanConfig& can, const CanProbe& p, const std::string& config_key) {
  const std::string name = "can:" + can.interface;
  const auto want = static_cast<std::uint32_t>(can.bitrate);
  const std::string w = std::to_string(want);
  const std::string& i = can.interface;
  const std::string up_fix = "ip link set " + i + " type can bitrate " + w + " && ip link set " + i +
                             " up (or coweld-fw --preflight --fix, or systemd-networkd with "
                             "/usr/share/coweld/systemd/80-coweld-can.network)";
  if (!p.af_can) {
    return make(name, CheckStatus::fail,
                std::string("the kernel has no SocketCAN (socket(PF_CAN, SOCK_RAW, CAN_RAW): ") +
                    std::strerror(p.af_can_errno) + ")",
                "load it: modprobe can can_raw (kernel CONFIG_CAN, CONFIG_CAN_RAW) and the CAN "
                "controller's driver");
  }
  if (!p.exists) {
    return make(name, CheckStatus::fail, "no network interface " + i,
                "load the CAN controller's driver (device tree, modprobe) and check the name: ip -details link show");
  }
  if (!p.is_can) {
    return make(name, CheckStatus::fail, i + " is not a CAN interface",
                "correct " + config_key + " in the config (ip -details link show lists the CAN ones)");
  }
  if (!p.up) return make(name, CheckStatus::fail, i + " is down (the config wants " + w + " bit/s)", up_fix);
  if (!p.lib) {
    return make(name, CheckStatus::warn, i + " is up; bitrate and state not checked: libsocketcan.so.2 not found",
                "apt install libsocketcan2");
  }
  if (!p.bitrate) {
    return make(name, CheckStatus::warn, i + " is up with no bit timing (a virtual CAN interface?)",
                "use the board's CAN controller for the robots, vcan is for tests");
  }
  if (*p.bitrate != want) {
    return make(name, CheckStatus::fail,
                i + " is up at " + std::to_string(*p.bitrate) + " bit/s, the config says " + w,
                "ip link set " + i + " down && " + up_fix);
  }
  const std::string at = i + " up at " + w + " bit/s";
  if (!p.state) return make(name, CheckStatus::pass, at + ", state unknown");
  const std::string st = can_state_name(*p.state);
  switch (*p.state) {
    case CAN_STATE_ERROR_ACTIVE: return make(name, CheckStatus::pass, at + ", " + st);
    case CAN_STATE_ERROR_WARNING:
    case CAN_STATE_ERROR_PASSIVE:
      return make(name, CheckStatus::warn, at + ", " + st + " (error frames on the bus)",
                  "check wiring, termination (120 ohm at both ends) and that every drive runs at " + w + " bit/s");
    default:
      return make(name, CheckStatus::fail, at + " but " + st,
                  "check wiring, termination and the drives' bitrate, then restart it: ip link set " + i +
                      " down && ip link set " + i + " up (restart-ms 100 recovers a bus-off by itself)");
  }
}

CanProbe probe_can(const std::string& interface) {
  CanProbe p;
  const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) {
    p.af_can_errno = errno;
  } else {
    p.af_can = true;
    ::close(fd);
  }
  p.exists = !interface.empty() && interface.size() < IFNAMSIZ && ::if_nametoindex(interface.c_str()) != 0;
  if (!p.exists) return p;
  const std::string sys = "/sys/class/net/" + interface;
  p.is_can = read_text(sys + "/type").value_or("") == "280";  // ARPHRD_CAN
  const auto flags = read_text(sys + "/flags");
  if (flags) {
    try {
      p.up = (std::stoul(*flags, nullptr, 16) & IFF_UP) != 0;
    } catch (const std::exception&) {
      p.up = false;
    }
  }
  const auto& lib = socketcan_lib();
  p.lib = lib.ok();
  if (p.lib && p.is_can) {
    can_bittiming bt{};
    if (lib.get_bittiming(interface.c_str(), &bt) == 0 && bt.bitrate != 0) p.bitrate = bt.bitrate;
    int state = 0;
    if (lib.get_state(interface.c_str(), &state) == 0) p.state = state;
  }
  return p;
}

std::string fix_can(const std::string& interface, std::uint32_t bitrate) {
  const auto& lib = socketcan_lib();
  if (!lib.ok()) return "libsocketcan.so.2 not found (apt install libsocketcan2)";
  lib.do_stop(interface.c_str());  // the bitrate can only be set while it is down
  if (lib.set_bitrate(interface.c_str(), bitrate) != 0) {
    return "can_set_bitrate(" + interface + ", " + std::to_string(bitrate) + ") failed: " + std::strerror(errno) +
           " (needs root or CAP_NET_ADMIN)";
  }
  if (lib.do_start(interface.c_str()) != 0) {
    return "can_do_start(" + interface + ") failed: " + std::strerror(errno) + " (needs root or CAP_NET_ADMIN)";
  }
  return {};
}

PreflightCheck check_rt_permissions(int priority) {
  rlimit rl{};
  getrlimit(RLIMIT_RTPRIO, &rl);
  const std::string limit = "RLIMIT_RTPRIO " + limit_text(rl.rlim_cur);
  if (priority <= 0) return make("rtprio", CheckStatus::warn, "rt.priority 0: SCHED_FIFO is not used", "set rt.priority (80)");
  int rc = 0;
  try {
    // A throw-away thread: its policy goes with it, this process is left as it was.
    std::thread t([&rc, priority] {
      sched_param sp{};
      sp.sched_priority = priority;
      rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
    });
    t.join();
  } catch (const std::exception& e) {
    return make("rtprio", CheckStatus::fail, std::string("could not start a probe thread: ") + e.what(), "");
  }
  const bool beyond = rl.rlim_cur != RLIM_INFINITY && rl.rlim_cur < static_cast<rlim_t>(priority);
  if (rc == 0) {
    return make("rtprio", CheckStatus::pass,
                "SCHED_FIFO " + std::to_string(priority) + " permitted (" + limit + (beyond ? ", CAP_SYS_NICE)" : ")"));
  }
  return make("rtprio", CheckStatus::fail,
              "SCHED_FIFO " + std::to_string(priority) + " refused: " + std::strerror(rc) + " (" + limit +
                  ", uid " + std::to_string(geteuid()) + ")",
              "run as the service (LimitRTPRIO=95 in coweld-fw.service), or give the user rtprio 95 in "
              "/etc/security/limits.d/, or CAP_SYS_NICE; in a container: --cap-add SYS_NICE");
}

PreflightCheck check_memlock(bool lock_memory, std::size_t job_capacity) {
  if (!lock_memory) {
    return make("memlock", CheckStatus::warn, "rt.lock_memory is false: page faults may stall cycles",
                "set rt.lock_memory: true");
  }
  rlimit rl{};
  getrlimit(RLIMIT_MEMLOCK, &rl);
  if (rl.rlim_cur == RLIM_INFINITY) return make("memlock", CheckStatus::pass, "RLIMIT_MEMLOCK unlimited");
  const std::string limit = "RLIMIT_MEMLOCK " + std::to_string(rl.rlim_cur >> 10) + " KiB";
  constexpr rlim_t kMaxProbe = 256u << 20;
  if (rl.rlim_cur < kMaxProbe) {
    // More than the limit allows: only CAP_IPC_LOCK (root) can lock it.
    std::vector<unsigned char> probe(static_cast<std::size_t>(rl.rlim_cur) + (1u << 20), 1);
    if (mlock(probe.data(), probe.size()) == 0) {
      munlock(probe.data(), probe.size());
      return make("memlock", CheckStatus::pass, "mlock permitted beyond " + limit + " (CAP_IPC_LOCK)");
    }
  }
  const std::size_t need = 2 * job_capacity + (64u << 20);  // two job buffers + code, stacks, heap
  const std::string fix = "LimitMEMLOCK=infinity in coweld-fw.service (or memlock unlimited in /etc/security/limits.d/)";
  if (rl.rlim_cur >= need) {
    return make("memlock", CheckStatus::warn, limit + " is finite: mlockall(MCL_FUTURE) fails once the process outgrows it", fix);
  }
  return make("memlock", CheckStatus::fail,
              limit + " < the ~" + std::to_string(need >> 20) + " MiB the controller locks (two " +
                  std::to_string(job_capacity >> 20) + " MiB job buffers and the rest)",
              fix);
}

PreflightCheck check_clock() {
  const auto clk = read_text("/sys/devices/system/clocksource/clocksource0/current_clocksource");
  if (!clk) return make("clock", CheckStatus::warn, "clocksource unknown (no /sys/devices/system/clocksource)", "");
  if (*clk == "tsc" || *clk == "arch_sys_counter" || *clk == "kvm-clock") {
    return make("clock", CheckStatus::pass, "clocksource " + *clk);
  }
  return make("clock", CheckStatus::warn, "clocksource " + *clk + " is slow or coarse",
              "tsc (x86) or arch_sys_counter (arm64): clocksource= on the kernel command line");
}

PreflightCheck check_ft(const std::string& robot, const FwFtConfig& ft, double wait) {
  const std::string name = "ft:" + robot;
  const std::string where = ft.address + ":" + std::to_string(ft.port);
  if (ft.port == 0) return make(name, CheckStatus::warn, "port 0: the simulated board's sensor, not checked", "");
  FtSensorDriver d;
  FtDriverOptions o;
  o.timeout = wait;
  const FtResult r = d.open(ft.address.c_str(), ft.port, ft.counts_per_force, ft.counts_per_torque, ft.rate, o);
  if (r != FtResult::Ok) {
    return make(name, CheckStatus::fail, where + ": " + to_string(r) + " (" + std::strerror(d.last_errno()) + ")",
                "correct robots[].ft.address/port in the config");
  }
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  const auto since = [&] { return std::chrono::duration<double>(clock::now() - t0).count(); };
  FtResult sent = d.start();
  bool resent = false;
  FtReading got;
  while (since() < wait) {
    got = d.poll(since());
    if (got.status == FtStatus::Fresh) break;
    if (!resent && since() > wait / 2) {  // UDP may have lost the request
      sent = d.start();
      resent = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  d.stop();
  const std::string fix = "is the sensor powered and on the cell network (ping " + ft.address +
                          ")? Its EtherDAQ UDP port is " + std::to_string(ft.port);
  if (got.status == FtStatus::Fresh) {
    std::ostringstream s;
    s << where << " answers: first record after " << std::fixed << std::setprecision(1) << since() * 1e3
      << " ms, |F| " << std::setprecision(2) << got.wrench.head<3>().norm() << " N";
    return make(name, CheckStatus::pass, s.str());
  }
  if (sent != FtResult::Ok) {
    return make(name, CheckStatus::fail, where + ": the request could not be sent (" + std::strerror(d.last_errno()) + ")", fix);
  }
  const auto& c = d.counters();
  std::string detail = where + ": no record within " + std::to_string(static_cast<int>(wait * 1e3)) + " ms";
  if (c.socket_errors > 0) detail += " (" + std::to_string(c.socket_errors) + " socket errors: port unreachable?)";
  if (c.rejected_status > 0) detail += " (sensor status " + std::to_string(c.latched_status) + ")";
  return make(name, CheckStatus::fail, detail, fix);
}

PreflightReport run_preflight(const FwConfig* config, const std::string& config_error, const PreflightOptions& options) {
  PreflightReport rep;
  if (config != nullptr) {
    std::ostringstream s;
    s << config->file.string() << ": " << config->name << ", period " << config->period * 1e3 << " ms, "
      << config->robots.size() << " robots, host key " << (config->host_public_key ? "set" : "NOT set");
    rep.checks.push_back(config->host_public_key
                             ? make("config", CheckStatus::pass, s.str())
                             : make("config", CheckStatus::fail, s.str(),
                                    "install the host's public key (coweld key gen on the host, tools/flash --key)"));
  } else {
    rep.checks.push_back(make("config", CheckStatus::fail, config_error,
                              "correct the file (coweld-fw --check-config FILE names file, line and key)"));
  }
  const FwRtConfig rt = config != nullptr ? config->rt : FwRtConfig{};
  rep.checks.push_back(check_kernel(board::kernel_rt_info()));
  rep.checks.push_back(check_rt_permissions(rt.priority));
  rep.checks.push_back(check_memlock(rt.lock_memory, config != nullptr ? config->job_capacity : (32u << 20)));
  const long online = sysconf(_SC_NPROCESSORS_ONLN);
  rep.checks.push_back(check_isolation(rt.cpu, read_text("/proc/cmdline").value_or(""),
                                       read_text("/sys/devices/system/cpu/isolated"), static_cast<int>(online)));
  rep.checks.push_back(check_clock());
  if (config == nullptr) return rep;
  auto socketcan = [&](const FwCanConfig& can, const std::string& key) {
    CanProbe p = probe_can(can.interface);
    PreflightCheck c = check_can(can, p, key);
    if (c.status == CheckStatus::fail && options.fix && p.af_can && p.exists && p.is_can) {
      const std::string why = fix_can(can.interface, static_cast<std::uint32_t>(can.bitrate));
      p = probe_can(can.interface);
      c = check_can(can, p, key);
      c.detail += why.empty() ? " (after --fix)" : " (--fix: " + why + ")";
    }
    rep.checks.push_back(std::move(c));
  };
  for (const auto& r : config->robots) {
    if (r.can.kind == CanKind::socketcan) {
      socketcan(r.can, "robots[].can.interface");
    } else {
      const std::string what = r.can.kind == CanKind::inproc ? "in-process bus: the simulated board only"
                                                             : "UDP (cannelloni) bus " + r.can.remote + ": not checked";
      rep.checks.push_back(make("can:" + r.name, r.can.kind == CanKind::inproc ? CheckStatus::fail : CheckStatus::warn,
                                what, r.can.kind == CanKind::inproc ? "use kind: socketcan on a board" : ""));
    }
  }
  // The I/O module's bus (its own interface: fw_config refuses a robot's).
  if (config->io) socketcan(config->io->can, "io.can.interface");
  for (const auto& r : config->robots) {
    if (r.ft) rep.checks.push_back(check_ft(r.name, *r.ft, options.ft_wait));
  }
  return rep;
}

void print_preflight(const PreflightReport& report, std::ostream& out) {
  const auto row = [&out](const std::string& a, const std::string& b, const std::string& c) {
    out << std::left << std::setw(5) << a << ' ' << std::setw(14) << b << ' ' << c << '\n';
  };
  row("RESULT", "CHECK", "DETAIL");
  for (const auto& c : report.checks) {
    row(to_string(c.status), c.name, c.detail);
    if (c.status != CheckStatus::pass && !c.fix.empty()) out << "      fix: " << c.fix << '\n';
  }
  out << "preflight: " << report.failed() << " failed, " << report.warned() << " warnings\n";
}

int preflight_exit_code(const PreflightReport& report) noexcept { return report.failed() > 0 ? 1 : 0; }

int preflight_main(const std::string& config_file, const PreflightOptions& options, std::ostream& out) {
  if (config_file.empty()) {
    std::cerr << "coweld-fw: --preflight needs --config FILE\n";
    return 2;
  }
  std::optional<FwConfig> config;
  std::string error;
  try {
    config = read_fw_config(config_file);
  } catch (const std::exception& e) {
    error = e.what();
  }
  char host[256] = {};
  gethostname(host, sizeof host - 1);
  out << "coweld preflight on " << host << ", config " << config_file << (options.fix ? " (--fix)" : "") << '\n';
  const PreflightReport rep = run_preflight(config ? &*config : nullptr, error, options);
  print_preflight(rep, out);
  return preflight_exit_code(rep);
}

}  // namespace coweld::fw
