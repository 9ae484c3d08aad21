#include "firmware/app/preflight.hpp"

#include "board/linux/udp_datagram.hpp"
#include "firmware/app/ft_check.hpp"
#include "firmware/fieldbus/ft_sensor_driver.hpp"

#include <linux/can/netlink.h>  // CAN_STATE_* (the values of CanProbe::state)
#include <unistd.h>              // gethostname

#include <algorithm>
#include <chrono>
#include <cstring>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <thread>

namespace coweld::fw {
namespace {

std::string limit_text(const board::SoftLimit& l) { return l.unlimited ? "unlimited" : std::to_string(l.value); }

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
    case CheckStatus::kPass: return "PASS";
    case CheckStatus::kWarn: return "WARN";
    case CheckStatus::kFail: return "FAIL";
  }
  return "?";
}

int PreflightReport::failed() const noexcept {
  return static_cast<int>(std::count_if(checks.begin(), checks.end(),
                                        [](const PreflightCheck& c) { return c.status == CheckStatus::kFail; }));
}

int PreflightReport::warned() const noexcept {
  return static_cast<int>(std::count_if(checks.begin(), checks.end(),
                                        [](const PreflightCheck& c) { return c.status == CheckStatus::kWarn; }));
}

const PreflightCheck* PreflightReport::find(const std::string& name) const noexcept {
  for (const auto& c : checks) {
    if (c.name == name) return &c;
  }
  return nullptr;
}

PreflightCheck check_kernel(const board::KernelRtInfo& info) {
  if (info.preempt_rt) return make("kernel", CheckStatus::kPass, "PREEMPT_RT (" + info.evidence + ")");
  return make("kernel", CheckStatus::kFail, "not a PREEMPT_RT kernel (" + info.evidence + ")",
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
    return make("isolation", CheckStatus::kWarn, "rt.cpu is -1: the RT thread is not pinned to a CPU",
                "set rt.cpu in the config to an isolated CPU and " + boot_fix);
  }
  if (cpus > 0 && cpu >= cpus) {
    return make("isolation", CheckStatus::kFail,
                "rt.cpu " + std::to_string(cpu) + " does not exist (" + std::to_string(cpus) + " CPUs online)",
                "set rt.cpu to a CPU of this board (0.." + std::to_string(cpus - 1) + ")");
  }
  const auto sys = isolated ? parse_cpu_list(*isolated) : std::vector<int>{};
  const auto iso = cmdline_cpus(cmdline, "isolcpus");
  const auto nohz = cmdline_cpus(cmdline, "nohz_full");
  const std::string c = std::to_string(cpu);
  if (contains(sys, cpu) || contains(iso, cpu)) {
    return make("isolation", CheckStatus::kPass,
                "CPU " + c + " is isolated (/sys/devices/system/cpu/isolated: " +
                    (isolated ? (isolated->empty() ? "empty" : *isolated) : "unreadable") + ")" +
                    (contains(nohz, cpu) ? ", nohz_full" : ""));
  }
  if (contains(nohz, cpu)) {
    return make("isolation", CheckStatus::kPass, "CPU " + c + " is nohz_full (not in isolcpus)");
  }
  return make("isolation", CheckStatus::kWarn,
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
  const std::string up_fix = "ip link set " + i + " type can bitrate " + w + " restart-ms " +
                             std::to_string(kCanRestartMs) + " && ip link set " + i + " txqueuelen " +
                             std::to_string(kCanMinTxQueueLen) + " && ip link set " + i +
                             " up (or coweld-fw --preflight --fix, or systemd-networkd with "
                             "/usr/share/coweld/systemd/80-coweld-can.network)";
  if (!p.af_can) {
    return make(name, CheckStatus::kFail,
                std::string("the kernel has no SocketCAN (socket(PF_CAN, SOCK_RAW, CAN_RAW): ") +
                    std::strerror(p.af_can_errno) + ")",
                "load it: modprobe can can_raw (kernel CONFIG_CAN, CONFIG_CAN_RAW) and the CAN "
                "controller's driver");
  }
  if (!p.exists) {
    return make(name, CheckStatus::kFail, "no network interface " + i,
                "load the CAN controller's driver (device tree, modprobe) and check the name: ip -details link show");
  }
  if (!p.is_can) {
    return make(name, CheckStatus::kFail, i + " is not a CAN interface",
                "correct " + config_key + " in the config (ip -details link show lists the CAN ones)");
  }
  if (!p.up) return make(name, CheckStatus::kFail, i + " is down (the config wants " + w + " bit/s)", up_fix);
  if (!p.lib && !p.ip) {
    return make(
        name, CheckStatus::kWarn,
        i + " is up; bitrate and state not checked: libsocketcan.so.2 not found and `ip -details link show " + i +
            "` gave no CAN details",
        "apt install libsocketcan2 (or iproute2)");
  }
  if (!p.bitrate) {
    return make(name, CheckStatus::kWarn, i + " is up with no bit timing (a virtual CAN interface?)",
                "use the board's CAN controller for the robots, vcan is for tests");
  }
  if (*p.bitrate != want) {
    return make(name, CheckStatus::kFail,
                i + " is up at " + std::to_string(*p.bitrate) + " bit/s, the config says " + w,
                "ip link set " + i + " down && " + up_fix);
  }
  const std::string at = i + " up at " + w + " bit/s";
  if (!p.state) return make(name, CheckStatus::kPass, at + ", state unknown");
  const std::string st = can_state_name(*p.state);
  switch (*p.state) {
    case CAN_STATE_ERROR_ACTIVE: return make(name, CheckStatus::kPass, at + ", " + st);
    case CAN_STATE_ERROR_WARNING:
    case CAN_STATE_ERROR_PASSIVE:
      return make(name, CheckStatus::kWarn, at + ", " + st + " (error frames on the bus)",
                  "check wiring, termination (120 ohm at both ends) and that every drive runs at " + w + " bit/s");
    default:
      return make(name, CheckStatus::kFail, at + " but " + st,
                  "check wiring, termination and the drives' bitrate, then restart it: ip link set " + i +
                      " down && ip link set " + i + " up (restart-ms 100 recovers a bus-off by itself)");
  }
}

PreflightCheck check_can_txqueue(const FwCanConfig& can, const CanProbe& p) {
  const std::string& i = can.interface;
  const std::string name = "txq:" + i;
  const std::string need = std::to_string(kCanMinTxQueueLen);
  const std::string file = p.sysfs + "/tx_queue_len";
  if (!p.exists) {
    return make(
        name, CheckStatus::kFail, "no network interface " + i + " (" + p.sysfs + "): txqueuelen not read",
        "load the CAN controller's driver (device tree, modprobe) and check the name: ip -details link show");
  }
  const std::string fix = "ip link set " + i + " txqueuelen " + need +
                          " (at once, up or down; or coweld-fw --preflight --fix); at every boot: a udev rule "
                          "SUBSYSTEM==\"net\", ACTION==\"add\", KERNEL==\"can*\", ATTR{tx_queue_len}=\"" +
                          need + "\"";
  if (!p.txqueuelen) {
    return make(name, CheckStatus::kWarn,
                i + " txqueuelen unknown: " + file + " unreadable (need >= " + need + ")", fix);
  }
  const std::string have = std::to_string(*p.txqueuelen);
  if (*p.txqueuelen < kCanMinTxQueueLen) {
    return make(name, CheckStatus::kFail,
                i + " txqueuelen " + have + " < " + need + " (" + file +
                    "): the first cycle queues 13+ frames at once, the ones beyond the queue fail (ENOBUFS)",
                fix);
  }
  return make(name, CheckStatus::kPass, i + " txqueuelen " + have + " (>= " + need + ", " + file + ")");
}

PreflightCheck check_can_restart(const FwCanConfig& can, const CanProbe& p) {
  const std::string& i = can.interface;
  const std::string name = "restart:" + i;
  const std::string ms = std::to_string(kCanRestartMs);
  if (!p.exists) {
    return make(
        name, CheckStatus::kFail, "no network interface " + i + " (" + p.sysfs + "): restart-ms not read",
        "load the CAN controller's driver (device tree, modprobe) and check the name: ip -details link show");
  }
  if (!p.is_can) {
    return make(name, CheckStatus::kFail, i + " is not a CAN interface: it has no restart-ms",
                "name a CAN interface in the config (ip -details link show lists the CAN ones)");
  }
  const std::string fix = "ip link set " + i + " down && ip link set " + i + " type can restart-ms " + ms +
                          " && ip link set " + i +
                          " up (restart-ms can only be set while the link is down: the bus stops for a moment, "
                          "not while a job runs; or coweld-fw --preflight --fix, which does the same); at every "
                          "boot: RestartSec=" +
                          ms + "ms in the [CAN] section of 80-coweld-can.network";
  if (!p.restart_ms) {
    const std::string why =
        !p.lib && !p.ip
            ? "libsocketcan.so.2 not found and `ip -details link show " + i + "` gave no CAN details"
            : "neither libsocketcan nor `ip -details link show " + i + "` reports it (a virtual CAN interface?)";
    return make(name, CheckStatus::kWarn, i + " restart-ms unknown (need > 0): " + why,
                !p.lib && !p.ip ? "apt install iproute2 (or libsocketcan2)"
                                : "use the board's CAN controller for the robots, vcan is for tests");
  }
  if (*p.restart_ms == 0) {
    return make(name, CheckStatus::kFail,
                i + " restart-ms 0 (need > 0; --fix sets " + ms +
                    "): after a bus-off the controller stays off the bus, every drive times out, until "
                    "someone restarts the link by hand",
                fix);
  }
  return make(name, CheckStatus::kPass,
              i + " restart-ms " + std::to_string(*p.restart_ms) + " (> 0: a bus-off recovers by itself)");
}

PreflightCheck check_affinity(int cpu, const board::AffinityProbe& a) {
  const std::string where = "online " + (a.online.empty() ? std::string("unknown") : a.online) +
                            ", cgroup cpuset " + (a.cpuset.empty() ? std::string("unknown") : a.cpuset);
  if (cpu < 0 || !a.tried) {
    return make("affinity", CheckStatus::kPass,
                "rt.cpu -1: the RT thread is not pinned, nothing to try (" + where + ")");
  }
  const std::string c = std::to_string(cpu);
  if (!a.thread_started) {
    return make("affinity", CheckStatus::kFail, "could not start a probe thread: " + a.thread_error, "");
  }
  const std::string from = "a thread started on CPUs " + (a.started_on.empty() ? std::string("?") : a.started_on);
  if (a.error == 0)
    return make("affinity", CheckStatus::kPass, from + " pinned itself to rt.cpu " + c + " (" + where + ")");
  return make("affinity", CheckStatus::kFail,
              from + " could not pin itself to rt.cpu " + c + ": sched_setaffinity: " + std::strerror(a.error) +
                  " (" + where + ")",
              "set rt.cpu to an online CPU of the cgroup's cpuset" +
                  (a.cpuset.empty() ? std::string() : " (" + a.cpuset + ")") +
                  ", or widen the cpuset (systemd AllowedCPUs= of coweld-fw.service or its slice; a container's "
                  "--cpuset-cpus)");
}

PreflightCheck check_affinity(int cpu) { return check_affinity(cpu, board::probe_affinity(cpu)); }

PreflightCheck check_rt_permissions(int priority, const board::SchedFifoProbe& probe) {
  const std::string limit = "RLIMIT_RTPRIO " + limit_text(probe.rtprio);
  if (priority <= 0) return make("rtprio", CheckStatus::kWarn, "rt.priority 0: SCHED_FIFO is not used", "set rt.priority (80)");
  if (!probe.thread_started) {
    return make("rtprio", CheckStatus::kFail, "could not start a probe thread: " + probe.thread_error, "");
  }
  const bool beyond = !probe.rtprio.unlimited && probe.rtprio.value < static_cast<std::uint64_t>(priority);
  if (probe.error == 0) {
    return make("rtprio", CheckStatus::kPass,
                "SCHED_FIFO " + std::to_string(priority) + " permitted (" + limit + (beyond ? ", CAP_SYS_NICE)" : ")"));
  }
  return make("rtprio", CheckStatus::kFail,
              "SCHED_FIFO " + std::to_string(priority) + " refused: " + std::strerror(probe.error) + " (" + limit +
                  ", uid " + std::to_string(probe.euid) + ")",
              "run as the service (LimitRTPRIO=95 in coweld-fw.service), or give the user rtprio 95 in "
              "/etc/security/limits.d/, or CAP_SYS_NICE; in a container: --cap-add SYS_NICE");
}

PreflightCheck check_rt_permissions(int priority) { return check_rt_permissions(priority, board::probe_sched_fifo(priority)); }

PreflightCheck check_memlock(bool lock_memory, std::size_t job_capacity, const board::MemlockProbe& probe) {
  if (!lock_memory) {
    return make("memlock", CheckStatus::kWarn, "rt.lock_memory is false: page faults may stall cycles",
                "set rt.lock_memory: true");
  }
  if (probe.memlock.unlimited) return make("memlock", CheckStatus::kPass, "RLIMIT_MEMLOCK unlimited");
  const std::string limit = "RLIMIT_MEMLOCK " + std::to_string(probe.memlock.value >> 10) + " KiB";
  if (probe.beyond_limit) {
    return make("memlock", CheckStatus::kPass, "mlock permitted beyond " + limit + " (CAP_IPC_LOCK)");
  }
  const std::size_t need = 2 * job_capacity + (64u << 20);  // two job buffers + code, stacks, heap
  const std::string fix = "LimitMEMLOCK=infinity in coweld-fw.service (or memlock unlimited in /etc/security/limits.d/)";
  if (probe.memlock.value >= need) {
    return make("memlock", CheckStatus::kWarn, limit + " is finite: mlockall(MCL_FUTURE) fails once the process outgrows it", fix);
  }
  return make("memlock", CheckStatus::kFail,
              limit + " < the ~" + std::to_string(need >> 20) + " MiB the controller locks (two " +
                  std::to_string(job_capacity >> 20) + " MiB job buffers and the rest)",
              fix);
}

PreflightCheck check_memlock(bool lock_memory, std::size_t job_capacity) {
  // Nothing is probed (no buffer locked) when memory locking is off.
  return check_memlock(lock_memory, job_capacity, lock_memory ? board::probe_memlock() : board::MemlockProbe{});
}

PreflightCheck check_clock() { return check_clock(board::clocksource_info()); }

PreflightCheck check_clock(const board::ClockSourceInfo& info) {
  const auto& clk = info.current;
  if (!clk) return make("clock", CheckStatus::kWarn, "clocksource unknown (no /sys/devices/system/clocksource)", "");
  if (*clk == "tsc" || *clk == "arch_sys_counter" || *clk == "kvm-clock") {
    return make("clock", CheckStatus::kPass, "clocksource " + *clk);
  }
  return make("clock", CheckStatus::kWarn, "clocksource " + *clk + " is slow or coarse",
              "tsc (x86) or arch_sys_counter (arm64): clocksource= on the kernel command line");
}

PreflightCheck check_ft(const std::string& robot, const FwFtConfig& ft, double wait, double rate_time) {
  const std::string name = "ft:" + robot;
  const std::string where = ft.address + ":" + std::to_string(ft.port);
  if (ft.port == 0) return make(name, CheckStatus::kWarn, "port 0: the simulated board's sensor, not checked", "");
  board::UdpDatagram link;  // declared before the driver: it outlives it
  FtSensorDriver d;
  FtDriverOptions o;
  o.timeout = wait;
  const FtResult r = d.open(link, ft.address.c_str(), ft.port, ft.counts_per_force, ft.counts_per_torque, ft.rate, o);
  if (r != FtResult::kOk) {
    return make(name, CheckStatus::kFail, where + ": " + to_string(r) + " (" + std::strerror(d.last_errno()) + ")",
                "correct robots[].ft.address/port in the config");
  }
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  const auto since = [&] { return std::chrono::duration<double>(clock::now() - t0).count(); };
  FtResult sent = d.start();
  bool resent = false;
  FtReading got;
  // The first record: a healthy one, or any (a sensor reporting an error sends only those).
  while (since() < wait) {
    got = d.poll(since());
    if (got.status == FtStatus::kFresh || d.counters().datagrams > 0) break;
    if (!resent && since() > wait / 2) {  // UDP may have lost the request
      sent = d.start();
      resent = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const double first = since();
  // Then its rate and status over rate_time (firmware/app/ft_check.hpp: no person needed).
  std::optional<FtRate> rate;
  if (d.counters().datagrams > 0 && rate_time > 0.0) {
    const FtCounters c0 = d.counters();
    const double r0 = since();
    while (since() - r0 < rate_time) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      (void)d.poll(since());
    }
    rate = ft_rate(c0, r0, d.counters(), since());
  }
  d.stop();
  const std::string fix = "is the sensor powered and on the cell network (ping " + ft.address +
                          ")? Its EtherDAQ UDP port is " + std::to_string(ft.port);
  const auto& c = d.counters();
  if (c.datagrams > 0) {
    std::ostringstream s;
    s << where << " answers: first record after " << std::fixed << std::setprecision(1) << first * 1e3 << " ms";
    if (got.status == FtStatus::kFresh) s << ", |F| " << std::setprecision(2) << got.wrench.head<3>().norm() << " N";
    const FtCheckFinding status = check_ft_status(c);
    if (!status.ok) return make(name, CheckStatus::kFail, s.str() + "; status: " + status.detail, status.fix);
    if (rate) {
      for (const FtCheckFinding& f : {check_ft_rate(ft.rate, *rate), check_ft_loss(*rate)}) {
        if (!f.ok) return make(name, CheckStatus::kFail, s.str() + "; " + f.check + ": " + f.detail, f.fix);
      }
      s << "; rate " << std::setprecision(1) << rate->sensor_hz << " Hz of " << std::defaultfloat << ft.rate
        << " configured, status 0"
        << "; counts per unit and frame: coweld-fw --ft-check --load-kg M (a person hangs a known load)";
    }
    return make(name, CheckStatus::kPass, s.str());
  }
  if (sent != FtResult::kOk) {
    return make(name, CheckStatus::kFail, where + ": the request could not be sent (" + std::strerror(d.last_errno()) + ")", fix);
  }
  std::string detail = where + ": no record within " + std::to_string(static_cast<int>(wait * 1e3)) + " ms";
  if (c.socket_errors > 0) detail += " (" + std::to_string(c.socket_errors) + " socket errors: port unreachable?)";
  return make(name, CheckStatus::kFail, detail, fix);
}

PreflightReport run_preflight(const FwConfig* config, const std::string& config_error, const PreflightOptions& options) {
  return run_preflight(config, config_error, options, board::CanProbeInputs{});
}

PreflightReport run_preflight(const FwConfig* config, const std::string& config_error,
                              const PreflightOptions& options, const board::CanProbeInputs& can_inputs) {
  PreflightReport rep;
  if (config != nullptr) {
    std::ostringstream s;
    s << config->file.string() << ": " << config->name << ", period " << config->period * 1e3 << " ms, "
      << config->robots.size() << " robots, host key " << (config->host_public_key ? "set" : "NOT set")
      << ", controller key " << (config->controller_secret_key ? "set" : "NOT set");
    if (!config->host_public_key) {
      rep.checks.push_back(make("config", CheckStatus::kFail, s.str(),
                                "install the host's public key (coweld key gen on the host, tools/flash --key)"));
    } else if (!config->controller_secret_key) {
      rep.checks.push_back(make("config", CheckStatus::kFail, s.str(),
                                "install the controller's secret key (coweld key gen --controller on the host, "
                                "controller_secret_key_file, tools/flash --controller-key)"));
    } else {
      rep.checks.push_back(make("config", CheckStatus::kPass, s.str()));
    }
  } else {
    rep.checks.push_back(make("config", CheckStatus::kFail, config_error,
                              "correct the file (coweld-fw --check-config FILE names file, line and key)"));
  }
  const FwRtConfig rt = config != nullptr ? config->rt : FwRtConfig{};
  rep.checks.push_back(check_kernel(board::kernel_rt_info()));
  rep.checks.push_back(check_rt_permissions(rt.priority));
  rep.checks.push_back(check_memlock(rt.lock_memory, config != nullptr ? config->job_capacity : (32u << 20)));
  const board::CpuIsolationInfo iso = board::cpu_isolation_info();
  rep.checks.push_back(check_isolation(rt.cpu, iso.cmdline, iso.isolated, iso.cpus_online));
  rep.checks.push_back(check_affinity(rt.cpu));
  rep.checks.push_back(check_clock());
  if (config == nullptr) return rep;
  auto socketcan = [&](const FwCanConfig& can, const std::string& key) {
    CanProbe p = board::probe_can(can.interface, can_inputs);
    // The link row, then (on a CAN interface that is there) its queue and its bus-off recovery.
    const auto evaluate = [&] {
      std::vector<PreflightCheck> rows{check_can(can, p, key)};
      if (p.exists && p.is_can) {
        rows.push_back(check_can_txqueue(can, p));
        rows.push_back(check_can_restart(can, p));
      }
      return rows;
    };
    std::vector<PreflightCheck> rows = evaluate();
    const auto failed = [&rows](std::size_t k) { return k < rows.size() && rows[k].status == CheckStatus::kFail; };
    if (options.fix && p.af_can && p.exists && p.is_can && (failed(0) || failed(1) || failed(2))) {
      board::CanFix f;
      if (failed(0) || failed(2)) {  // the link goes down and up: bitrate and restart-ms together
        f.bitrate = static_cast<std::uint32_t>(can.bitrate);
        if (!p.restart_ms || *p.restart_ms == 0) f.restart_ms = kCanRestartMs;
      }
      if (failed(1)) f.txqueuelen = kCanMinTxQueueLen;
      const std::vector<bool> before{failed(0), failed(1), failed(2)};
      const std::string why = board::fix_can(can.interface, f);
      p = board::probe_can(can.interface, can_inputs);
      rows = evaluate();
      for (std::size_t k = 0; k < rows.size() && k < before.size(); ++k) {
        if (before[k]) rows[k].detail += why.empty() ? " (after --fix)" : " (--fix: " + why + ")";
      }
    }
    for (auto& c : rows) rep.checks.push_back(std::move(c));
  };
  for (const auto& r : config->robots) {
    if (r.can.kind == CanKind::kSocketcan) {
      socketcan(r.can, "robots[].can.interface");
    } else {
      // A UDP bus drives no real robot: a failure unless the run says it is a bench test.
      const bool inproc = r.can.kind == CanKind::kInproc;
      const std::string what = inproc ? "in-process bus: the simulated board only"
                                      : "UDP (cannelloni) bus " + r.can.remote + ": a test bus, not checked";
      const CheckStatus st = inproc || !options.test_bus ? CheckStatus::kFail : CheckStatus::kWarn;
      rep.checks.push_back(make("can:" + r.name, st, what,
                                inproc ? "use kind: socketcan on a board"
                                       : options.test_bus ? "" : "use kind: socketcan, or --test-bus for a bench run"));
    }
  }
  // The I/O module's bus (its own interface: fw_config refuses a robot's).
  if (config->io) socketcan(config->io->can, "io.can.interface");
  for (const auto& r : config->robots) {
    if (r.ft) rep.checks.push_back(check_ft(r.name, *r.ft, options.ft_wait, options.ft_rate_time));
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
    if (c.status != CheckStatus::kPass && !c.fix.empty()) out << "      fix: " << c.fix << '\n';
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
