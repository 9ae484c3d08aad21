#include "board/linux/rt_setup.hpp"

#include <alloca.h>
#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define COWELD_RT_SANITIZED 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define COWELD_RT_SANITIZED 1
#endif
#endif
#ifndef COWELD_RT_SANITIZED
#define COWELD_RT_SANITIZED 0
#endif

namespace coweld::board {

namespace {

constexpr int kCapIpcLock = 14;  // linux/capability.h
constexpr int kCapSysNice = 23;

std::string errno_text(int e) { return std::string(std::strerror(e)) + " (errno " + std::to_string(e) + ")"; }

std::string limit_text(rlim_t v) {
  return v == RLIM_INFINITY ? std::string("unlimited") : std::to_string(static_cast<unsigned long long>(v));
}

std::string rlimit_text(int resource, const char* name, const char* unit) {
  rlimit r{};
  if (getrlimit(resource, &r) != 0) return std::string(name) + " unreadable: " + errno_text(errno);
  return std::string(name) + " soft " + limit_text(r.rlim_cur) + unit + ", hard " + limit_text(r.rlim_max) + unit;
}

// One "Key:\tvalue" field of /proc/self/status ("" when absent).
std::string proc_status_field(const std::string& key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.compare(0, key.size() + 1, key + ":") == 0) {
      const auto pos = line.find_first_not_of(" \t", key.size() + 1);
      return pos == std::string::npos ? std::string() : line.substr(pos);
    }
  }
  return {};
}

// Whether the effective capability set holds capability `bit` (false when unreadable).
bool has_capability(int bit) {
  const std::string eff = proc_status_field("CapEff");
  if (eff.empty()) return false;
  try {
    const unsigned long long mask = std::stoull(eff, nullptr, 16);
    return ((mask >> bit) & 1ull) != 0;
  } catch (const std::exception&) {
    return false;
  }
}

std::string read_first_line(const char* path) {
  std::ifstream in(path);
  std::string line;
  if (!in || !std::getline(in, line)) return {};
  return line;
}

// "0-1,3" from a cpu set.
std::string cpu_list(const cpu_set_t& set) {
  std::string out;
  int start = -1;
  for (int c = 0; c <= CPU_SETSIZE; ++c) {
    const bool in = c < CPU_SETSIZE && CPU_ISSET(c, &set);
    if (in && start < 0) start = c;
    if (!in && start >= 0) {
      if (!out.empty()) out += ',';
      out += std::to_string(start);
      if (c - 1 > start) {
        out += '-';
        out += std::to_string(c - 1);
      }
      start = -1;
    }
  }
  return out.empty() ? std::string("none") : out;
}

// Touches `bytes` of stack just below the caller's frame, one write per page. noinline so
// the alloca'd block is this frame's and is released on return, with its pages kept.
__attribute__((noinline)) void touch_stack(std::size_t bytes) {
  auto* p = static_cast<volatile unsigned char*>(alloca(bytes));
  const auto page = static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
  for (std::size_t i = 0; i < bytes; i += page) p[i] = 0;
  p[bytes - 1] = 0;
}

// The PM QoS request lives as long as the file is open: kept for the process lifetime.
int g_dma_latency_fd = -1;

RtStep step_mlockall(const RtSetupOptions& o, RtSetupReport& rep) {
  RtStep s{"mlockall", RtStepStatus::kSkipped, ""};
  if (!o.lock_memory) {
    s.message = "not requested";
    return s;
  }
  if (COWELD_RT_SANITIZED) {
    s.message = "sanitizer build: locking the shadow memory would fault in its whole reservation";
    return s;
  }
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
    s.status = RtStepStatus::kApplied;
    s.message = "MCL_CURRENT|MCL_FUTURE (VmLck " + proc_status_field("VmLck") + ")";
    rep.memory_locked = true;
    return s;
  }
  const int e = errno;
  s.status = RtStepStatus::kFailed;
  s.message = "mlockall(MCL_CURRENT|MCL_FUTURE): " + errno_text(e) + "; " +
              rlimit_text(RLIMIT_MEMLOCK, "RLIMIT_MEMLOCK", " B") + "; VmSize " +
              proc_status_field("VmSize") + "; CAP_IPC_LOCK " +
              (has_capability(kCapIpcLock) ? "present" : "absent");
  return s;
}

RtStep step_stack(const RtSetupOptions& o, RtSetupReport& rep) {
  RtStep s{"stack_prefault", RtStepStatus::kSkipped, ""};
  if (o.stack_prefault_bytes == 0) {
    s.message = "not requested";
    return s;
  }
  pthread_attr_t attr;
  int rc = pthread_getattr_np(pthread_self(), &attr);
  if (rc != 0) {
    s.status = RtStepStatus::kFailed;
    s.message = "pthread_getattr_np: " + errno_text(rc);
    return s;
  }
  void* base = nullptr;
  std::size_t size = 0;
  rc = pthread_attr_getstack(&attr, &base, &size);
  pthread_attr_destroy(&attr);
  if (rc != 0) {
    s.status = RtStepStatus::kFailed;
    s.message = "pthread_attr_getstack: " + errno_text(rc);
    return s;
  }
  // The stack grows down from base + size; what is left is from here down to base.
  unsigned char here = 0;
  const auto top = reinterpret_cast<std::uintptr_t>(&here);
  const auto low = reinterpret_cast<std::uintptr_t>(base);
  const std::size_t left = top > low ? static_cast<std::size_t>(top - low) : 0;
  if (o.stack_prefault_bytes > left / 4 * 3) {
    s.status = RtStepStatus::kFailed;
    s.message = std::to_string(o.stack_prefault_bytes) + " B requested but only " +
                std::to_string(left) + " B of the thread's " + std::to_string(size) +
                " B stack are left below this frame (at most 3/4 of it may be touched); " +
                rlimit_text(RLIMIT_STACK, "RLIMIT_STACK", " B");
    return s;
  }
  touch_stack(o.stack_prefault_bytes);
  s.status = RtStepStatus::kApplied;
  s.message = std::to_string(o.stack_prefault_bytes) + " B touched of a " + std::to_string(size) +
              " B stack";
  rep.stack_prefaulted = true;
  return s;
}

RtStep step_dma_latency(const RtSetupOptions& o, RtSetupReport& rep) {
  RtStep s{"cpu_dma_latency", RtStepStatus::kSkipped, ""};
  if (o.cpu_dma_latency_us < 0) {
    s.message = "not requested";
    return s;
  }
  if (g_dma_latency_fd < 0) {
    g_dma_latency_fd = open("/dev/cpu_dma_latency", O_RDWR | O_CLOEXEC);
    if (g_dma_latency_fd < 0) {
      const int e = errno;
      s.status = RtStepStatus::kFailed;
      s.message = "open /dev/cpu_dma_latency: " + errno_text(e);
      return s;
    }
  }
  const std::int32_t v = o.cpu_dma_latency_us;
  if (write(g_dma_latency_fd, &v, sizeof v) != static_cast<ssize_t>(sizeof v)) {
    const int e = errno;
    s.status = RtStepStatus::kFailed;
    s.message = "write /dev/cpu_dma_latency: " + errno_text(e);
    return s;
  }
  s.status = RtStepStatus::kApplied;
  s.message = std::to_string(v) + " us, held open for the process lifetime";
  rep.dma_latency_held = true;
  return s;
}

RtStep step_fifo(const RtSetupOptions& o) {
  RtStep s{"sched_fifo", RtStepStatus::kSkipped, ""};
  if (o.priority == 0) {
    s.message = "not requested";
    return s;
  }
  const int lo = sched_get_priority_min(SCHED_FIFO);
  const int hi = sched_get_priority_max(SCHED_FIFO);
  if (o.priority < lo || o.priority > hi) {
    s.status = RtStepStatus::kFailed;
    s.message = "priority " + std::to_string(o.priority) + " outside SCHED_FIFO's " +
                std::to_string(lo) + ".." + std::to_string(hi);
    return s;
  }
  sched_param p{};
  p.sched_priority = o.priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
  const std::string runtime = read_first_line("/proc/sys/kernel/sched_rt_runtime_us");
  const std::string period = read_first_line("/proc/sys/kernel/sched_rt_period_us");
  if (rc != 0) {
    s.status = RtStepStatus::kFailed;
    s.message = "pthread_setschedparam(SCHED_FIFO, " + std::to_string(o.priority) +
                "): " + errno_text(rc) + "; " + rlimit_text(RLIMIT_RTPRIO, "RLIMIT_RTPRIO", "") +
                "; CAP_SYS_NICE " + (has_capability(kCapSysNice) ? "present" : "absent") +
                "; euid " + std::to_string(geteuid()) + "; sched_rt_runtime_us " +
                (runtime.empty() ? "?" : runtime) +
                " (0 or a container cgroup without RT budget refuses SCHED_FIFO even to root)";
    return s;
  }
  s.status = RtStepStatus::kApplied;
  s.message = "priority " + std::to_string(o.priority) + "; RT throttling " +
              (runtime.empty() ? "?" : runtime) + "/" + (period.empty() ? "?" : period) + " us";
  return s;
}

RtStep step_affinity(const RtSetupOptions& o) {
  RtStep s{"affinity", RtStepStatus::kSkipped, ""};
  if (o.cpu < 0) {
    s.message = "not requested";
    return s;
  }
  const long online = sysconf(_SC_NPROCESSORS_ONLN);
  const long configured = sysconf(_SC_NPROCESSORS_CONF);
  const std::string online_list = read_first_line("/sys/devices/system/cpu/online");
  cpu_set_t before;
  CPU_ZERO(&before);
  if (sched_getaffinity(0, sizeof before, &before) != 0) {
    const int e = errno;
    s.status = RtStepStatus::kFailed;
    s.message = "sched_getaffinity: " + errno_text(e);
    return s;
  }
  const std::string cpuset = cgroup_cpuset();
  const std::string counts = std::to_string(online) + " CPUs online" +
                             (online_list.empty() ? std::string() : " (" + online_list + ")") + ", " +
                             std::to_string(configured) + " configured, started on " + cpu_list(before) +
                             ", cgroup cpuset " + (cpuset.empty() ? std::string("unknown") : cpuset);
  const std::string c = std::to_string(o.cpu);
  // The mask the thread started with (systemd CPUAffinity=, taskset) is no limit: the kernel
  // lets a thread move to any online CPU of its cgroup's cpuset. Only a CPU that cannot exist
  // is refused here; anything else is tried, and a refusal reported with the kernel's errno.
  if (o.cpu >= CPU_SETSIZE || (configured > 0 && o.cpu >= configured)) {
    s.status = RtStepStatus::kFailed;
    s.message = "cpu " + c + " does not exist (" + counts + ")";
    return s;
  }
  const std::string cpu_online = read_first_line(("/sys/devices/system/cpu/cpu" + c + "/online").c_str());
  if (cpu_online == "0") {
    s.status = RtStepStatus::kFailed;
    s.message = "cpu " + c + " is offline (/sys/devices/system/cpu/cpu" + c + "/online = 0; " + counts + ")";
    return s;
  }
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(o.cpu, &one);
  // pid 0: the calling thread (Linux affinity is per thread).
  if (sched_setaffinity(0, sizeof one, &one) != 0) {
    const int e = errno;
    s.status = RtStepStatus::kFailed;
    s.message = "sched_setaffinity(cpu " + c + "): " + errno_text(e) + " (" + counts + ")" +
                (e == EINVAL ? "; EINVAL: the cgroup's cpuset (systemd AllowedCPUs=, a container's "
                               "--cpuset-cpus) does not include it, or it is offline"
                             : "");
    return s;
  }
  cpu_set_t now;
  CPU_ZERO(&now);
  if (sched_getaffinity(0, sizeof now, &now) != 0 || CPU_COUNT(&now) != 1 || !CPU_ISSET(o.cpu, &now)) {
    s.status = RtStepStatus::kFailed;
    s.message = "sched_setaffinity(cpu " + c + ") succeeded but the thread's set reads " + cpu_list(now) + " (" +
                counts + ")";
    return s;
  }
  s.status = RtStepStatus::kApplied;
  s.message = "cpu " + c + " (" + counts + ")";
  return s;
}

// Reads the calling thread's policy, priority and affinity back into the report: what the
// report says is what the kernel says, whichever steps ran.
void read_back(RtSetupReport& rep) {
  int policy = 0;
  sched_param p{};
  if (pthread_getschedparam(pthread_self(), &policy, &p) == 0) {
    rep.fifo = policy == SCHED_FIFO;
    rep.priority = p.sched_priority;
  }
  cpu_set_t set;
  CPU_ZERO(&set);
  rep.cpu = -1;
  if (sched_getaffinity(0, sizeof set, &set) == 0 && CPU_COUNT(&set) == 1) {
    for (int c = 0; c < CPU_SETSIZE; ++c) {
      if (CPU_ISSET(c, &set)) rep.cpu = c;
    }
  }
}

}  // namespace

const char* to_string(RtStepStatus s) noexcept {
  switch (s) {
    case RtStepStatus::kApplied: return "applied";
    case RtStepStatus::kSkipped: return "skipped";
    case RtStepStatus::kFailed: return "failed";
  }
  return "?";
}

KernelRtInfo kernel_rt_info() {
  KernelRtInfo k;
  const std::string flag = read_first_line("/sys/kernel/realtime");
  if (flag == "1") {
    k.preempt_rt = true;
    k.evidence = "/sys/kernel/realtime = 1";
    return k;
  }
  utsname u{};
  if (uname(&u) == 0) {
    const std::string version = u.version;
    k.preempt_rt = version.find("PREEMPT_RT") != std::string::npos;
    k.evidence = std::string("uname -v: ") + version + " (release " + u.release + ")";
  } else {
    k.evidence = "uname: " + errno_text(errno);
  }
  if (!k.preempt_rt) {
    k.evidence += flag.empty() ? "; no /sys/kernel/realtime" : "; /sys/kernel/realtime = " + flag;
  }
  return k;
}

std::string cgroup_cpuset() {
  std::ifstream in("/proc/self/cgroup");
  std::string v2;
  std::string v1;
  for (std::string line; std::getline(in, line);) {
    // "0::/system.slice/coweld-fw.service" (v2), "3:cpuset:/docker/..." (v1).
    const auto a = line.find(':');
    const auto b = a == std::string::npos ? a : line.find(':', a + 1);
    if (b == std::string::npos) continue;
    std::string controllers(1, ',');  // built in steps: "," + substr + "," trips GCC 12's -Wrestrict at -O3
    controllers.append(line, a + 1, b - a - 1);
    controllers.push_back(',');
    if (line.compare(0, a, "0") == 0 && controllers == ",,") v2 = line.substr(b + 1);
    if (controllers.find(",cpuset,") != std::string::npos) v1 = line.substr(b + 1);
  }
  const auto up = [](std::string& path) {  // "/a/b" -> "/a" -> "" (the root)
    const auto cut = path.find_last_of('/');
    path.resize(cut == std::string::npos ? 0 : cut);
  };
  if (!v1.empty()) {
    for (std::string p = v1 == "/" ? "" : v1;; up(p)) {
      for (const char* f : {"/cpuset.effective_cpus", "/cpuset.cpus"}) {
        const std::string cpus = read_first_line(("/sys/fs/cgroup/cpuset" + p + f).c_str());
        if (!cpus.empty()) return cpus;
      }
      if (p.empty()) break;
    }
  }
  if (!v2.empty()) {
    // cpuset.cpus.effective exists where the controller is enabled; above that, the parent's.
    for (std::string p = v2 == "/" ? "" : v2;; up(p)) {
      const std::string cpus = read_first_line(("/sys/fs/cgroup" + p + "/cpuset.cpus.effective").c_str());
      if (!cpus.empty()) return cpus;
      if (p.empty()) break;
    }
  }
  return {};
}

const RtStep* RtSetupReport::step(const std::string& name) const noexcept {
  for (const RtStep& s : steps) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

std::vector<std::string> RtSetupReport::warnings() const {
  std::vector<std::string> out;
  for (const RtStep& s : steps) {
    if (s.status == RtStepStatus::kFailed) out.push_back(s.name + ": " + s.message);
  }
  if (!kernel.preempt_rt && step("kernel") != nullptr &&
      step("kernel")->status != RtStepStatus::kFailed) {
    out.push_back("kernel: not PREEMPT_RT (" + kernel.evidence + ")");
  }
  return out;
}

bool RtSetupReport::fully_rt() const noexcept {
  for (const RtStep& s : steps) {
    if (s.status == RtStepStatus::kFailed) return false;
  }
  return kernel.preempt_rt;
}

RtSetupReport setup_rt(const RtSetupOptions& options) {
  RtSetupReport rep;
  // Lock first so the stack pages touched next are locked as they are faulted in.
  rep.steps.push_back(step_mlockall(options, rep));
  rep.steps.push_back(step_stack(options, rep));
  rep.steps.push_back(step_dma_latency(options, rep));
  rep.steps.push_back(step_fifo(options));
  rep.steps.push_back(step_affinity(options));
  rep.kernel = kernel_rt_info();
  RtStep k{"kernel", RtStepStatus::kApplied, rep.kernel.evidence};
  if (!rep.kernel.preempt_rt) {
    k.status = options.require_preempt_rt ? RtStepStatus::kFailed : RtStepStatus::kSkipped;
    k.message = "not PREEMPT_RT: " + rep.kernel.evidence;
  }
  rep.steps.push_back(k);
  read_back(rep);

  if (!options.allow_non_rt) {
    std::string failed;
    for (const RtStep& s : rep.steps) {
      if (s.status != RtStepStatus::kFailed) continue;
      failed += (failed.empty() ? "" : "; ") + s.name + ": " + s.message;
    }
    if (!failed.empty()) {
      throw std::runtime_error("rt setup: " + failed +
                               " (allow_non_rt / --allow-non-rt runs without these)");
    }
  }
  return rep;
}

std::string format_report(const RtSetupReport& report) {
  std::ostringstream out;
  for (const RtStep& s : report.steps) {
    out << "  " << s.name << std::string(s.name.size() < 16 ? 16 - s.name.size() : 1, ' ')
        << to_string(s.status) << "  " << s.message << '\n';
  }
  out << "  thread: " << (report.fifo ? "SCHED_FIFO" : "not SCHED_FIFO") << " priority "
      << report.priority << ", cpu " << (report.cpu < 0 ? std::string("any") : std::to_string(report.cpu))
      << '\n';
  return out.str();
}

}  // namespace coweld::board
