#pragma once
// Probes of the Linux board: each asks the operating system one thing and returns what it
// found as plain facts, judging nothing. firmware/app/preflight.{hpp,cpp} turns the facts
// into PASS/WARN/FAIL rows with their fixes; board/linux/rt_setup.hpp kernel_rt_info() is
// the kernel probe.
//
// libsocketcan is loaded at run time (dlopen "libsocketcan.so.2", once, on first use), not
// linked: the programs that link this library do not need it, and a board without it still
// gets every other fact (CanProbe::lib is then false; bitrate, state and restart-ms come from
// `ip -details link show` instead, and fix_can runs `ip link set`).
//
// Start-up only, never on the RT path: may allocate, block briefly and throw nothing.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>

namespace coweld::board {

/// The text of a /proc or /sys file with trailing newlines and spaces removed; std::nullopt
/// when it cannot be opened.
std::optional<std::string> read_text(const std::string& path);

/// A soft resource limit (getrlimit's rlim_cur). An unreadable limit reads as 0.
struct SoftLimit {
  bool unlimited = false;   // RLIM_INFINITY
  std::uint64_t value = 0;  // when not unlimited
};

// --- SocketCAN ------------------------------------------------------------------------------

/// What was found about one SocketCAN interface.
struct CanProbe {
  bool af_can = false;   // socket(PF_CAN, SOCK_RAW, CAN_RAW) works
  int af_can_errno = 0;
  bool exists = false;   // <sysfs> is there
  bool is_can = false;   // <sysfs>/type == ARPHRD_CAN (280)
  bool up = false;       // IFF_UP in <sysfs>/flags
  bool lib = false;      // libsocketcan could be loaded
  bool ip = false;       // `ip -details link show` gave the CAN details (used for what lib did not give)
  std::optional<std::uint32_t> bitrate;     // can_get_bittiming, else ip's "bitrate N" (none on vcan)
  std::optional<int> state;                 // can_get_state, else ip's "can state X": CAN_STATE_* of
                                            // linux/can/netlink.h
  std::optional<std::uint32_t> restart_ms;  // can_get_restart_ms, else ip's "restart-ms N" (0: no
                                            // automatic bus-off recovery)
  std::optional<std::uint32_t> txqueuelen;  // <sysfs>/tx_queue_len
  std::string sysfs;                        // where: "/sys/class/net/can0"
};

/// The CAN part of `ip -details link show <if>`: "can [<CTRLMODE>] state ERROR-ACTIVE (berr-counter
/// tx 0 rx 0) restart-ms 100" and "bitrate 1000000 sample-point 0.875". Nothing (can false) for
/// another kind of link (vcan has no such line).
struct IpCanDetails {
  bool can = false;
  std::optional<std::uint32_t> bitrate;
  std::optional<int> state;  // CAN_STATE_*
  std::optional<std::uint32_t> restart_ms;
};
IpCanDetails parse_ip_can_details(const std::string& text);

/// The output of `ip -details link show dev <if>` (iproute2: /usr/sbin/ip, /sbin/ip, /usr/bin/ip or
/// /bin/ip), std::nullopt when there is no ip or it fails.
std::optional<std::string> ip_link_details(const std::string& interface);

/// Where probe_can reads from; the defaults are this machine. Tests give a made-up
/// /sys/class/net tree and ip output.
struct CanProbeInputs {
  std::string sys_class_net = "/sys/class/net";
  std::function<std::optional<std::string>(const std::string& interface)> ip_details = ip_link_details;
  bool socketcan_lib = true;  // false: libsocketcan is not asked (lib stays false)
};

CanProbe probe_can(const std::string& interface, const CanProbeInputs& inputs = {});

/// Whether libsocketcan.so.2 loaded with every symbol the probes use.
bool socketcan_lib_loaded();

/// What fix_can changes on one interface (0: leave as it is).
struct CanFix {
  std::uint32_t bitrate = 0;     // needs the link down
  std::uint32_t restart_ms = 0;  // needs the link down
  std::uint32_t txqueuelen = 0;  // up or down
};

/// Applies `fix` (needs root or CAP_NET_ADMIN): txqueuelen by SIOCSIFTXQLEN; then, when a
/// bitrate or restart-ms is asked, the link goes down, both are set and it comes up again
/// (libsocketcan; without it, or for restart-ms with a libsocketcan that lacks
/// can_set_restart_ms, `ip link set <if> down`, `ip link set <if> type can bitrate B
/// restart-ms R`, `ip link set <if> up`). "" on success, else what failed and why.
std::string fix_can(const std::string& interface, const CanFix& fix);
/// The bitrate only, the link restarted (as before restart-ms and txqueuelen were fixed too).
std::string fix_can(const std::string& interface, std::uint32_t bitrate);

// --- scheduling and memory ------------------------------------------------------------------

/// Whether SCHED_FIFO at a priority is permitted, tried on a short-lived thread (the policy
/// dies with it, the calling thread is left as it was).
struct SchedFifoProbe {
  SoftLimit rtprio;            // RLIMIT_RTPRIO
  bool tried = false;          // false for a priority <= 0 (nothing is tried)
  bool thread_started = true;  // false: the probe thread could not be started
  std::string thread_error;    // why not (the exception's text)
  int error = 0;               // pthread_setschedparam's result: 0 permitted, else an errno
  std::uint32_t euid = 0;      // geteuid()
};

SchedFifoProbe probe_sched_fifo(int priority);

/// Whether memory locking is permitted.
struct MemlockProbe {
  SoftLimit memlock;  // RLIMIT_MEMLOCK, bytes
  /// A buffer of the limit + 1 MiB could be mlock'ed (then unlocked): CAP_IPC_LOCK / root.
  /// Tried only when the limit is finite and below 256 MiB (the buffer is allocated).
  bool beyond_limit = false;
};

MemlockProbe probe_memlock();

// --- CPUs and clock -------------------------------------------------------------------------

/// Whether a thread can pin itself to one CPU, tried on a short-lived thread started from the
/// calling one (as coweld-fw's RT thread is, with its mask); the caller is left as it was.
struct AffinityProbe {
  bool tried = false;          // false for a cpu < 0 (nothing is tried)
  bool thread_started = true;  // false: the probe thread could not be started
  std::string thread_error;    // why not (the exception's text)
  int error = 0;               // sched_setaffinity's errno: 0 pinned
  std::string started_on;      // the probe thread's Cpus_allowed_list before ("0", "0-3")
  std::string online;          // /sys/devices/system/cpu/online ("" unreadable)
  std::string cpuset;          // board::cgroup_cpuset() ("" unknown)
};

AffinityProbe probe_affinity(int cpu);

struct CpuIsolationInfo {
  std::string cmdline;                  // /proc/cmdline ("" when unreadable)
  std::optional<std::string> isolated;  // /sys/devices/system/cpu/isolated (nullopt: unreadable)
  int cpus_online = 0;                  // sysconf(_SC_NPROCESSORS_ONLN)
};

CpuIsolationInfo cpu_isolation_info();

struct ClockSourceInfo {
  /// /sys/devices/system/clocksource/clocksource0/current_clocksource (nullopt: unreadable).
  std::optional<std::string> current;
};

ClockSourceInfo clocksource_info();

}  // namespace coweld::board
