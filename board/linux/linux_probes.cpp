#include "board/linux/linux_probes.hpp"

#include "board/linux/rt_setup.hpp"  // cgroup_cpuset

#include <dlfcn.h>
#include <fcntl.h>
#include <linux/can.h>
#include <linux/can/netlink.h>
#include <net/if.h>
#include <pthread.h>
#include <sched.h>
#include <spawn.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <exception>
#include <fstream>
#include <sstream>
#include <thread>
#include <vector>

extern char** environ;

namespace coweld::board {
namespace {

// libsocketcan, loaded on first use (see the header for why it is not linked).
struct SocketCanLib {
  void* handle = nullptr;
  int (*get_bittiming)(const char*, can_bittiming*) = nullptr;
  int (*get_state)(const char*, int*) = nullptr;
  int (*set_bitrate)(const char*, std::uint32_t) = nullptr;
  int (*do_start)(const char*) = nullptr;
  int (*do_stop)(const char*) = nullptr;
  // Optional (not in every libsocketcan): restart-ms then comes from / goes to `ip`.
  int (*get_restart_ms)(const char*, std::uint32_t*) = nullptr;
  int (*set_restart_ms)(const char*, std::uint32_t) = nullptr;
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
    load_symbol(l.handle, "can_get_restart_ms", l.get_restart_ms);
    load_symbol(l.handle, "can_set_restart_ms", l.set_restart_ms);
    return l;
  }();
  return lib;
}

SoftLimit soft_limit(int resource) {
  rlimit rl{};
  getrlimit(resource, &rl);  // unreadable: stays 0
  SoftLimit l;
  l.unlimited = rl.rlim_cur == RLIM_INFINITY;
  if (!l.unlimited) l.value = static_cast<std::uint64_t>(rl.rlim_cur);
  return l;
}

// Runs argv (argv[0] an absolute path) with stdin from /dev/null; stdout and stderr go to
// `out`. The exit status, or -1 when it could not be run.
int run_program(const std::vector<std::string>& argv, std::string& out) {
  out.clear();
  int pipe_fd[2];
  if (pipe2(pipe_fd, O_CLOEXEC) != 0) return -1;
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&fa, pipe_fd[1], 1);
  posix_spawn_file_actions_adddup2(&fa, pipe_fd[1], 2);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  ::close(pipe_fd[1]);
  if (rc != 0) {
    ::close(pipe_fd[0]);
    return -1;
  }
  char buf[4096];
  for (;;) {
    const ssize_t n = ::read(pipe_fd[0], buf, sizeof buf);
    if (n > 0) {
      out.append(buf, static_cast<std::size_t>(n));
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else {
      break;
    }
  }
  ::close(pipe_fd[0]);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return -1;
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// iproute2's ip: /usr/sbin is not on a Debian user's PATH, so the places it lives are tried.
std::string ip_program() {
  for (const char* p : {"/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip"}) {
    if (::access(p, X_OK) == 0) return p;
  }
  return {};
}

// Runs `ip args...`; "" on success, else "ip args: output (exit N)".
std::string run_ip(const std::vector<std::string>& args) {
  const std::string ip = ip_program();
  std::string what = "ip";
  for (const auto& a : args) what += " " + a;
  if (ip.empty()) return what + ": ip not found (apt install iproute2)";
  std::vector<std::string> argv{ip};
  argv.insert(argv.end(), args.begin(), args.end());
  std::string out;
  const int rc = run_program(argv, out);
  if (rc == 0) return {};
  while (!out.empty() && (out.back() == '\n' || out.back() == ' ')) out.pop_back();
  return what + ": " + (out.empty() ? std::string("failed") : out) + " (exit " + std::to_string(rc) + ")";
}

std::optional<std::uint32_t> to_u32(const std::string& s) {
  if (s.empty() || s.size() > 10 || s.find_first_not_of("0123456789") != std::string::npos) return std::nullopt;
  const unsigned long long v = std::stoull(s);
  if (v > 0xffffffffull) return std::nullopt;
  return static_cast<std::uint32_t>(v);
}

bool is_directory(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

}  // namespace

std::optional<std::string> read_text(const std::string& path) {
  std::ifstream in(path);
  if (!in) return std::nullopt;
  std::ostringstream s;
  s << in.rdbuf();
  std::string t = s.str();
  while (!t.empty() && (t.back() == '\n' || t.back() == ' ')) t.pop_back();
  return t;
}

IpCanDetails parse_ip_can_details(const std::string& text) {
  IpCanDetails d;
  std::istringstream in(text);
  std::vector<std::string> w;
  for (std::string t; in >> t;) w.push_back(t);
  // The CAN section starts at "can" followed (after an optional "<CTRLMODE,...>") by "state".
  std::size_t i = 0;
  for (; i < w.size(); ++i) {
    if (w[i] != "can") continue;
    std::size_t j = i + 1;
    if (j < w.size() && !w[j].empty() && w[j].front() == '<') {
      while (j < w.size() && w[j].back() != '>') ++j;
      ++j;
    }
    if (j < w.size() && w[j] == "state") break;
  }
  if (i >= w.size()) return d;
  d.can = true;
  static const std::pair<const char*, int> kStates[] = {{"ERROR-ACTIVE", CAN_STATE_ERROR_ACTIVE},
                                                        {"ERROR-WARNING", CAN_STATE_ERROR_WARNING},
                                                        {"ERROR-PASSIVE", CAN_STATE_ERROR_PASSIVE},
                                                        {"BUS-OFF", CAN_STATE_BUS_OFF},
                                                        {"STOPPED", CAN_STATE_STOPPED},
                                                        {"SLEEPING", CAN_STATE_SLEEPING}};
  for (std::size_t k = i + 1; k + 1 < w.size(); ++k) {
    const std::string& key = w[k];
    const std::string& value = w[k + 1];
    if (key == "state" && !d.state) {
      for (const auto& [name, code] : kStates) {
        if (value == name) d.state = code;
      }
    } else if (key == "restart-ms" && !d.restart_ms) {
      d.restart_ms = to_u32(value);
    } else if (key == "bitrate" && !d.bitrate) {  // not "dbitrate" (CAN FD data phase)
      const auto b = to_u32(value);
      if (b && *b != 0) d.bitrate = b;
    }
  }
  return d;
}

std::optional<std::string> ip_link_details(const std::string& interface) {
  const std::string ip = ip_program();
  if (ip.empty() || interface.empty()) return std::nullopt;
  std::string out;
  if (run_program({ip, "-details", "link", "show", "dev", interface}, out) != 0) return std::nullopt;
  return out;
}

CanProbe probe_can(const std::string& interface, const CanProbeInputs& in) {
  CanProbe p;
  const int fd = ::socket(PF_CAN, SOCK_RAW, CAN_RAW);
  if (fd < 0) {
    p.af_can_errno = errno;
  } else {
    p.af_can = true;
    ::close(fd);
  }
  p.sysfs = in.sys_class_net + "/" + interface;
  p.exists = !interface.empty() && interface.size() < IFNAMSIZ && interface.find('/') == std::string::npos &&
             is_directory(p.sysfs);
  if (!p.exists) return p;
  const std::string& sys = p.sysfs;
  p.is_can = read_text(sys + "/type").value_or("") == "280";  // ARPHRD_CAN
  const auto flags = read_text(sys + "/flags");
  if (flags) {
    try {
      p.up = (std::stoul(*flags, nullptr, 16) & IFF_UP) != 0;
    } catch (const std::exception&) {
      p.up = false;
    }
  }
  if (const auto q = read_text(sys + "/tx_queue_len")) p.txqueuelen = to_u32(*q);
  if (in.socketcan_lib) {
    const auto& lib = socketcan_lib();
    p.lib = lib.ok();
    if (p.lib && p.is_can) {
      can_bittiming bt{};
      if (lib.get_bittiming(interface.c_str(), &bt) == 0 && bt.bitrate != 0) p.bitrate = bt.bitrate;
      int state = 0;
      if (lib.get_state(interface.c_str(), &state) == 0) p.state = state;
      std::uint32_t ms = 0;
      if (lib.get_restart_ms != nullptr && lib.get_restart_ms(interface.c_str(), &ms) == 0) p.restart_ms = ms;
    }
  }
  if (p.is_can && (!p.lib || !p.restart_ms) && in.ip_details) {
    if (const auto text = in.ip_details(interface)) {
      const IpCanDetails d = parse_ip_can_details(*text);
      p.ip = d.can;
      if (!p.lib) {
        p.bitrate = d.bitrate;
        p.state = d.state;
      }
      if (!p.restart_ms) p.restart_ms = d.restart_ms;
    }
  }
  return p;
}

bool socketcan_lib_loaded() { return socketcan_lib().ok(); }

std::string fix_can(const std::string& interface, const CanFix& fix) {
  std::string why;
  const auto add = [&why](const std::string& w) {
    if (!w.empty()) why += (why.empty() ? "" : "; ") + w;
  };
  const std::string i = interface;
  if (fix.txqueuelen != 0) {
    ifreq ifr{};
    std::strncpy(ifr.ifr_name, i.c_str(), IFNAMSIZ - 1);
    ifr.ifr_qlen = static_cast<int>(fix.txqueuelen);
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0 || ::ioctl(fd, SIOCSIFTXQLEN, &ifr) != 0) {
      add("txqueuelen " + std::to_string(fix.txqueuelen) + " (SIOCSIFTXQLEN " + i + "): " + std::strerror(errno) +
          " (needs root or CAP_NET_ADMIN)");
    }
    if (fd >= 0) ::close(fd);
  }
  if (fix.bitrate == 0 && fix.restart_ms == 0) return why;
  // Bitrate and restart-ms can only be set while the link is down: the bus stops meanwhile.
  const auto& lib = socketcan_lib();
  const std::string b = std::to_string(fix.bitrate);
  const std::string r = std::to_string(fix.restart_ms);
  if (lib.ok()) {
    lib.do_stop(i.c_str());
    if (fix.bitrate != 0 && lib.set_bitrate(i.c_str(), fix.bitrate) != 0) {
      add("can_set_bitrate(" + i + ", " + b + ") failed: " + std::strerror(errno) +
          " (needs root or CAP_NET_ADMIN)");
    }
    if (fix.restart_ms != 0) {
      if (lib.set_restart_ms != nullptr) {
        if (lib.set_restart_ms(i.c_str(), fix.restart_ms) != 0) {
          add("can_set_restart_ms(" + i + ", " + r + ") failed: " + std::strerror(errno) +
              " (needs root or CAP_NET_ADMIN)");
        }
      } else {
        add(run_ip({"link", "set", "dev", i, "type", "can", "restart-ms", r}));
      }
    }
    if (lib.do_start(i.c_str()) != 0) {
      add("can_do_start(" + i + ") failed: " + std::strerror(errno) + " (needs root or CAP_NET_ADMIN)");
    }
    return why;
  }
  std::vector<std::string> set{"link", "set", "dev", i, "type", "can"};
  if (fix.bitrate != 0) set.insert(set.end(), {"bitrate", b});
  if (fix.restart_ms != 0) set.insert(set.end(), {"restart-ms", r});
  if (ip_program().empty()) {
    add("neither libsocketcan.so.2 nor ip found (apt install libsocketcan2 iproute2)");
    return why;
  }
  const std::string down = run_ip({"link", "set", "dev", i, "down"});
  if (!down.empty()) {
    add(down + " (needs root or CAP_NET_ADMIN)");
    return why;
  }
  add(run_ip(set));  // whether or not that worked, the link comes up again
  add(run_ip({"link", "set", "dev", i, "up"}));
  return why;
}

std::string fix_can(const std::string& interface, std::uint32_t bitrate) {
  return fix_can(interface, CanFix{bitrate, 0, 0});
}

SchedFifoProbe probe_sched_fifo(int priority) {
  SchedFifoProbe f;
  f.rtprio = soft_limit(RLIMIT_RTPRIO);
  f.euid = static_cast<std::uint32_t>(geteuid());
  if (priority <= 0) return f;
  f.tried = true;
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
    f.thread_started = false;
    f.thread_error = e.what();
    return f;
  }
  f.error = rc;
  return f;
}

MemlockProbe probe_memlock() {
  MemlockProbe m;
  m.memlock = soft_limit(RLIMIT_MEMLOCK);
  if (m.memlock.unlimited) return m;
  constexpr std::uint64_t kMaxProbe = 256u << 20;
  if (m.memlock.value < kMaxProbe) {
    // More than the limit allows: only CAP_IPC_LOCK (root) can lock it.
    std::vector<unsigned char> probe(static_cast<std::size_t>(m.memlock.value) + (1u << 20), 1);
    if (mlock(probe.data(), probe.size()) == 0) {
      munlock(probe.data(), probe.size());
      m.beyond_limit = true;
    }
  }
  return m;
}

AffinityProbe probe_affinity(int cpu) {
  AffinityProbe a;
  a.online = read_text("/sys/devices/system/cpu/online").value_or("");
  a.cpuset = cgroup_cpuset();
  if (cpu < 0) return a;
  a.tried = true;
  try {
    // A throw-away thread: it starts with the caller's mask, as coweld-fw's RT thread does.
    std::thread t([&a, cpu] {
      std::ifstream status("/proc/thread-self/status");
      for (std::string line; std::getline(status, line);) {
        if (line.rfind("Cpus_allowed_list:", 0) == 0) {
          const auto v = line.find_first_not_of(" \t", 18);
          a.started_on = v == std::string::npos ? "" : line.substr(v);
        }
      }
      if (cpu >= CPU_SETSIZE) {
        a.error = EINVAL;
        return;
      }
      cpu_set_t one;
      CPU_ZERO(&one);
      CPU_SET(cpu, &one);
      a.error = sched_setaffinity(0, sizeof one, &one) == 0 ? 0 : errno;
    });
    t.join();
  } catch (const std::exception& e) {
    a.thread_started = false;
    a.thread_error = e.what();
  }
  return a;
}

CpuIsolationInfo cpu_isolation_info() {
  CpuIsolationInfo i;
  i.cpus_online = static_cast<int>(sysconf(_SC_NPROCESSORS_ONLN));
  i.cmdline = read_text("/proc/cmdline").value_or("");
  i.isolated = read_text("/sys/devices/system/cpu/isolated");
  return i;
}

ClockSourceInfo clocksource_info() {
  return ClockSourceInfo{read_text("/sys/devices/system/clocksource/clocksource0/current_clocksource")};
}

}  // namespace coweld::board
