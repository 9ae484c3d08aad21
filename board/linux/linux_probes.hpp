#pragma once
// Probes of the Linux board: each asks the operating system one thing and returns what it
// found as plain facts, judging nothing. firmware/app/preflight.{hpp,cpp} turns the facts
// into PASS/WARN/FAIL rows with their fixes; board/linux/rt_setup.hpp kernel_rt_info() is
// the kernel probe.
//
// libsocketcan is loaded at run time (dlopen "libsocketcan.so.2", once, on first use), not
// linked: the programs that link this library do not need it, and a board without it still
// gets every other fact (CanProbe::lib is then false and fix_can says to install it).
//
// Start-up only, never on the RT path: may allocate, block briefly and throw nothing.

#include <cstdint>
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
  bool exists = false;
  bool is_can = false;   // /sys/class/net/<if>/type == ARPHRD_CAN (280)
  bool up = false;       // IFF_UP
  bool lib = false;      // libsocketcan could be loaded
  std::optional<std::uint32_t> bitrate;  // can_get_bittiming (none on vcan)
  std::optional<int> state;              // can_get_state: CAN_STATE_* of linux/can/netlink.h
};

CanProbe probe_can(const std::string& interface);

/// Whether libsocketcan.so.2 loaded with every symbol the probes use.
bool socketcan_lib_loaded();

/// Sets the bitrate and starts the interface (libsocketcan: stop, set bitrate, start; needs
/// CAP_NET_ADMIN); "" on success, else why not.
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
