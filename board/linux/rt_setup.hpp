#pragma once
// Start-up real-time measures of the Linux board, applied once by the thread that will run
// the cyclic executive, before the first cycle (no page faults, no preemption by others):
//   1. mlockall(MCL_CURRENT | MCL_FUTURE): no page of the process is ever paged out, and
//      pages mapped later are locked as they are faulted in;
//   2. pre-fault a fixed amount of the calling thread's stack, so the first deep call chain
//      in a cycle does not take page faults;
//   3. PM QoS: hold /dev/cpu_dma_latency open at a latency target (0 us: no deep C-states),
//      as cyclictest does by default; the file stays open for the life of the process;
//   4. SCHED_FIFO at a priority for the calling thread;
//   5. CPU affinity of the calling thread to one CPU. The CPU need not be in the mask the
//      process started with (systemd CPUAffinity=, taskset -c): that mask is set at exec and
//      is no limit, the kernel lets a thread move to any online CPU its cgroup's cpuset allows
//      (systemd AllowedCPUs=, a container's --cpuset-cpus). So only a CPU that does not exist
//      or is offline is refused up front; the move is tried, and a refusal reported with the
//      errno, the starting mask, the online CPUs and the cgroup's cpuset. This is what lets
//      coweld-fw.service keep its non-RT threads on CPU 0 (CPUAffinity=0) with rt.cpu 1.
// Steps 4 and 5 concern the calling thread only; threads it creates afterwards INHERIT
// both (pthread default), so create the non-RT threads (comms, logging) before calling
// setup_rt, or reset their policy to SCHED_OTHER when they start.
//
// Errors (choice: host-style, start-up only, never on the RT path): every step reports
// applied / skipped / failed with a precise message (the errno text and the limit that
// matters: RLIMIT_MEMLOCK, RLIMIT_RTPRIO, the CPU count and allowed set, the stack size).
//  - strict mode (allow_non_rt = false): every step is attempted, then, if any failed,
//    std::runtime_error is thrown whose message lists each failed step;
//  - allow_non_rt = true: applies what it can and returns the report; the failures are
//    warnings (report.warnings()), never an exception.
// A kernel without PREEMPT_RT is a warning in both modes unless require_preempt_rt is set
// (then it is a failure like any other step).
//
// Sanitizer builds (ASan, TSan) skip mlockall: locking the sanitizer's shadow memory would
// fault in terabytes of reserved address space.

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace coweld::board {

inline constexpr std::size_t kDefaultStackPrefaultBytes = 512u * 1024u;

struct RtSetupOptions {
  bool lock_memory = true;
  /// Bytes of the calling thread's stack to touch; 0 skips the step. Must leave a quarter
  /// of the thread's stack untouched (checked).
  std::size_t stack_prefault_bytes = kDefaultStackPrefaultBytes;
  /// PM QoS CPU latency target in us written to /dev/cpu_dma_latency; < 0 skips the step.
  int cpu_dma_latency_us = 0;
  /// SCHED_FIFO priority (1..99 on Linux); 0 skips the step (the thread keeps its policy).
  int priority = 80;
  /// CPU to pin the calling thread to; -1 skips the step.
  int cpu = -1;
  bool allow_non_rt = false;
  bool require_preempt_rt = false;
};

enum class RtStepStatus : std::uint8_t { kApplied, kSkipped, kFailed };
const char* to_string(RtStepStatus s) noexcept;

struct RtStep {
  std::string name;  // "mlockall", "stack_prefault", "cpu_dma_latency", "sched_fifo", "affinity", "kernel"
  RtStepStatus status = RtStepStatus::kSkipped;
  std::string message;  // what was done, or why not (errno text, limits)
};

struct KernelRtInfo {
  bool preempt_rt = false;
  std::string evidence;  // "/sys/kernel/realtime = 1" or "uname -v: ..."
};

/// Whether the running kernel is PREEMPT_RT: /sys/kernel/realtime reads 1, or uname -v
/// contains "PREEMPT_RT". Never throws.
KernelRtInfo kernel_rt_info();

struct RtSetupReport {
  std::vector<RtStep> steps;  // in the order applied (the 5 steps above, then "kernel")
  KernelRtInfo kernel;
  bool memory_locked = false;
  bool stack_prefaulted = false;
  bool dma_latency_held = false;
  bool fifo = false;       // the calling thread runs SCHED_FIFO at `priority` (read back)
  int priority = 0;        // read back after the step (0 under SCHED_OTHER)
  int cpu = -1;            // the one CPU the thread is pinned to (read back), -1: not pinned

  /// The step named so, nullptr if absent.
  const RtStep* step(const std::string& name) const noexcept;
  /// One line per failed step, plus the non-RT kernel.
  std::vector<std::string> warnings() const;
  /// No step failed and the kernel is PREEMPT_RT.
  bool fully_rt() const noexcept;
};

/// The effective cpuset of this process's cgroup ("0-3"; v2 cpuset.cpus.effective, v1
/// cpuset.effective_cpus, of the nearest cgroup that has one), "" when unknown. The CPUs a
/// thread can be pinned to, whatever mask it started with.
std::string cgroup_cpuset();

/// Applies the measures in order (see the header comment for the error policy). Strict mode
/// throws std::runtime_error("rt setup: <step>: <message>; ...") when any step failed.
RtSetupReport setup_rt(const RtSetupOptions& options);

/// Multi-line human-readable report ("  mlockall   applied  ...").
std::string format_report(const RtSetupReport& report);

}  // namespace coweld::board
