#include "board/linux/linux_probes.hpp"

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

#include <cerrno>
#include <cstring>
#include <exception>
#include <fstream>
#include <sstream>
#include <thread>
#include <vector>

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

SoftLimit soft_limit(int resource) {
  rlimit rl{};
  getrlimit(resource, &rl);  // unreadable: stays 0
  SoftLimit l;
  l.unlimited = rl.rlim_cur == RLIM_INFINITY;
  if (!l.unlimited) l.value = static_cast<std::uint64_t>(rl.rlim_cur);
  return l;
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

bool socketcan_lib_loaded() { return socketcan_lib().ok(); }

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
