// The Linux board's start-up RT measures. The machine decides whether SCHED_FIFO, mlockall,
// the PM QoS device or a given CPU are available; the tests never assume either outcome,
// they check that the report says what the kernel says afterwards (read back independently)
// and that a failure names its cause. Each setup runs on a thread of its own so the policy
// and affinity of gtest's thread stay untouched (both are per thread on Linux).
#include "board/linux/rt_setup.hpp"

#include <gtest/gtest.h>

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <functional>
#include <stdexcept>
#include <string>
#include <thread>

namespace {

using namespace coweld::board;

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

void on_own_thread(const std::function<void()>& f) {
  std::thread t(f);
  t.join();
}

// Every option off: only the kernel check runs.
RtSetupOptions nothing() {
  RtSetupOptions o;
  o.lock_memory = false;
  o.stack_prefault_bytes = 0;
  o.cpu_dma_latency_us = -1;
  o.priority = 0;
  o.cpu = -1;
  return o;
}

long vm_locked_kb() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmLck:", 0) == 0) return std::stol(line.substr(6));
  }
  return -1;
}

TEST(RtSetup, KernelCheckAgreesWithSysfsAndUname) {
  const KernelRtInfo k = kernel_rt_info();
  std::string flag;
  std::ifstream in("/sys/kernel/realtime");
  if (in) std::getline(in, flag);
  utsname u{};
  ASSERT_EQ(uname(&u), 0);
  const bool expected = flag == "1" || std::string(u.version).find("PREEMPT_RT") != std::string::npos;
  EXPECT_EQ(k.preempt_rt, expected) << k.evidence;
  EXPECT_FALSE(k.evidence.empty());
}

TEST(RtSetup, AllowNonRtReportMatchesTheThreadAfterwards) {
  // A low priority: the thread ends right after, but a busy test machine shares the CPU.
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  ASSERT_EQ(sched_getaffinity(0, sizeof allowed, &allowed), 0);
  int cpu = 0;
  while (cpu < CPU_SETSIZE && !CPU_ISSET(cpu, &allowed)) ++cpu;
  ASSERT_LT(cpu, CPU_SETSIZE);

  on_own_thread([cpu] {
    RtSetupOptions o;
    o.priority = 10;
    o.cpu = cpu;
    o.stack_prefault_bytes = 256 * 1024;
    o.allow_non_rt = true;
    RtSetupReport rep;
    ASSERT_NO_THROW(rep = setup_rt(o));

    ASSERT_EQ(rep.steps.size(), 6u);
    for (const char* name : {"mlockall", "stack_prefault", "cpu_dma_latency", "sched_fifo",
                             "affinity", "kernel"}) {
      ASSERT_NE(rep.step(name), nullptr) << name;
      EXPECT_FALSE(rep.step(name)->message.empty()) << name;
    }

    // Scheduling: what the kernel says now, read two ways.
    int policy = -1;
    sched_param p{};
    ASSERT_EQ(pthread_getschedparam(pthread_self(), &policy, &p), 0);
    EXPECT_EQ(sched_getscheduler(0), policy);
    EXPECT_EQ(rep.fifo, policy == SCHED_FIFO);
    EXPECT_EQ(rep.priority, p.sched_priority);
    const RtStep& fifo = *rep.step("sched_fifo");
    if (fifo.status == RtStepStatus::kApplied) {
      EXPECT_EQ(policy, SCHED_FIFO);
      EXPECT_EQ(p.sched_priority, 10);
    } else {
      EXPECT_EQ(fifo.status, RtStepStatus::kFailed);
      EXPECT_NE(policy, SCHED_FIFO);
      EXPECT_TRUE(contains(fifo.message, "RLIMIT_RTPRIO")) << fifo.message;
    }

    // Affinity.
    cpu_set_t now;
    CPU_ZERO(&now);
    ASSERT_EQ(sched_getaffinity(0, sizeof now, &now), 0);
    const RtStep& aff = *rep.step("affinity");
    if (aff.status == RtStepStatus::kApplied) {
      EXPECT_EQ(CPU_COUNT(&now), 1);
      EXPECT_TRUE(CPU_ISSET(cpu, &now));
      EXPECT_EQ(rep.cpu, cpu);
    } else {
      EXPECT_EQ(aff.status, RtStepStatus::kFailed);
      EXPECT_TRUE(contains(aff.message, "CPUs online")) << aff.message;
    }

    // Memory: locked means the kernel counts locked pages.
    const RtStep& lock = *rep.step("mlockall");
    EXPECT_EQ(rep.memory_locked, lock.status == RtStepStatus::kApplied);
    if (lock.status == RtStepStatus::kApplied) {
      EXPECT_GT(vm_locked_kb(), 0);
    } else if (lock.status == RtStepStatus::kFailed) {
      EXPECT_TRUE(contains(lock.message, "RLIMIT_MEMLOCK")) << lock.message;
    }
    EXPECT_EQ(rep.stack_prefaulted, rep.step("stack_prefault")->status == RtStepStatus::kApplied);

    // Warnings: exactly the failed steps, plus the kernel when it is not PREEMPT_RT.
    std::size_t failed = 0;
    for (const RtStep& s : rep.steps) failed += s.status == RtStepStatus::kFailed ? 1 : 0;
    EXPECT_EQ(rep.warnings().size(), failed + (rep.kernel.preempt_rt ? 0 : 1));
    EXPECT_EQ(rep.fully_rt(), failed == 0 && rep.kernel.preempt_rt);
    EXPECT_FALSE(format_report(rep).empty());
  });
  munlockall();  // the rest of the test process need not stay locked
}

TEST(RtSetup, NothingRequestedChangesNothing) {
  on_own_thread([] {
    int before = -1;
    sched_param pb{};
    ASSERT_EQ(pthread_getschedparam(pthread_self(), &before, &pb), 0);
    RtSetupOptions o = nothing();
    const RtSetupReport rep = setup_rt(o);  // strict: must not throw, nothing can fail
    for (const RtStep& s : rep.steps) {
      if (s.name != "kernel") {
        EXPECT_EQ(s.status, RtStepStatus::kSkipped) << s.name;
      }
    }
    int after = -1;
    sched_param pa{};
    ASSERT_EQ(pthread_getschedparam(pthread_self(), &after, &pa), 0);
    EXPECT_EQ(after, before);
    EXPECT_EQ(rep.fifo, after == SCHED_FIFO);
    EXPECT_FALSE(rep.memory_locked);
  });
}

TEST(RtSetup, StrictModeThrowsNamingEveryFailedStep) {
  on_own_thread([] {
    RtSetupOptions o = nothing();
    o.cpu = CPU_SETSIZE + 7;  // no machine has it
    o.priority = 150;         // outside SCHED_FIFO's range on every Linux
    try {
      setup_rt(o);
      FAIL() << "expected std::runtime_error";
    } catch (const std::runtime_error& e) {
      const std::string m = e.what();
      EXPECT_TRUE(contains(m, "affinity: cpu " + std::to_string(CPU_SETSIZE + 7))) << m;
      EXPECT_TRUE(contains(m, "CPUs online")) << m;
      EXPECT_TRUE(contains(m, "sched_fifo: priority 150 outside SCHED_FIFO's 1..99")) << m;
    }
    int policy = -1;
    sched_param p{};
    ASSERT_EQ(pthread_getschedparam(pthread_self(), &policy, &p), 0);
    EXPECT_NE(policy, SCHED_FIFO);
  });
}

TEST(RtSetup, AllowNonRtTurnsTheSameFailuresIntoWarnings) {
  on_own_thread([] {
    RtSetupOptions o = nothing();
    o.cpu = CPU_SETSIZE + 7;
    o.stack_prefault_bytes = std::size_t{1} << 32;  // more than any thread stack
    o.allow_non_rt = true;
    RtSetupReport rep;
    ASSERT_NO_THROW(rep = setup_rt(o));
    EXPECT_EQ(rep.step("affinity")->status, RtStepStatus::kFailed);
    EXPECT_EQ(rep.step("stack_prefault")->status, RtStepStatus::kFailed);
    EXPECT_TRUE(contains(rep.step("stack_prefault")->message, "stack")) << rep.step("stack_prefault")->message;
    EXPECT_FALSE(rep.stack_prefaulted);
    EXPECT_FALSE(rep.fully_rt());
    const auto w = rep.warnings();
    ASSERT_GE(w.size(), 2u);
    EXPECT_TRUE(contains(w[0], "stack_prefault")) << w[0];
    EXPECT_TRUE(contains(w[1], "affinity")) << w[1];
  });
}

// coweld-fw.service starts the process narrowed to CPU 0 (CPUAffinity=0; or taskset -c 0) and
// the shipped config says rt.cpu 1: the RT thread, created on {0}, must still pin itself to 1
// (the start mask is no limit, only the cgroup's cpuset is). The test narrows its own thread,
// starts the RT thread from it as coweld-fw does, and restores its mask afterwards.
TEST(RtSetup, PinsToACpuOutsideTheMaskItStartedWith) {
  if (sysconf(_SC_NPROCESSORS_ONLN) < 2) GTEST_SKIP() << "only one CPU online";
  cpu_set_t saved;
  CPU_ZERO(&saved);
  ASSERT_EQ(sched_getaffinity(0, sizeof saved, &saved), 0);
  // Whether this machine lets a thread onto CPU 1 at all (cgroup cpuset), asked directly.
  int cpu1 = -1;
  on_own_thread([&cpu1] {
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(1, &one);
    cpu1 = sched_setaffinity(0, sizeof one, &one) == 0 ? 0 : errno;
  });
  if (cpu1 != 0) GTEST_SKIP() << "CPU 1 is not allowed here: " << std::strerror(cpu1);
  cpu_set_t zero;
  CPU_ZERO(&zero);
  CPU_SET(0, &zero);
  if (sched_setaffinity(0, sizeof zero, &zero) != 0)
    GTEST_SKIP() << "cannot narrow to CPU 0: " << std::strerror(errno);
  struct Restore {
    cpu_set_t set;
    ~Restore() { sched_setaffinity(0, sizeof set, &set); }
  } restore{saved};

  RtSetupReport rep;
  cpu_set_t started;
  cpu_set_t after;
  CPU_ZERO(&started);
  CPU_ZERO(&after);
  on_own_thread([&] {
    ASSERT_EQ(sched_getaffinity(0, sizeof started, &started), 0);
    RtSetupOptions o = nothing();
    o.cpu = 1;
    ASSERT_NO_THROW(rep = setup_rt(o));  // strict mode: nothing may fail
    ASSERT_EQ(sched_getaffinity(0, sizeof after, &after), 0);
  });
  EXPECT_EQ(CPU_COUNT(&started), 1);  // the thread really started narrowed
  EXPECT_TRUE(CPU_ISSET(0, &started));
  ASSERT_NE(rep.step("affinity"), nullptr);
  EXPECT_EQ(rep.step("affinity")->status, RtStepStatus::kApplied) << rep.step("affinity")->message;
  EXPECT_TRUE(contains(rep.step("affinity")->message, "started on 0")) << rep.step("affinity")->message;
  EXPECT_EQ(rep.cpu, 1);
  EXPECT_EQ(CPU_COUNT(&after), 1);
  EXPECT_TRUE(CPU_ISSET(1, &after));

  ASSERT_EQ(sched_setaffinity(0, sizeof saved, &saved), 0);
  cpu_set_t now;
  CPU_ZERO(&now);
  ASSERT_EQ(sched_getaffinity(0, sizeof now, &now), 0);
  EXPECT_TRUE(CPU_EQUAL(&now, &saved));
}

// A CPU the machine does not have is refused before anything is tried, naming what it has.
TEST(RtSetup, RefusesACpuThatDoesNotExist) {
  const int cpus = static_cast<int>(sysconf(_SC_NPROCESSORS_CONF));
  ASSERT_GT(cpus, 0);
  on_own_thread([cpus] {
    cpu_set_t before;
    CPU_ZERO(&before);
    ASSERT_EQ(sched_getaffinity(0, sizeof before, &before), 0);
    RtSetupOptions o = nothing();
    o.cpu = cpus;
    o.allow_non_rt = true;
    const RtSetupReport rep = setup_rt(o);
    const RtStep& aff = *rep.step("affinity");
    EXPECT_EQ(aff.status, RtStepStatus::kFailed);
    EXPECT_TRUE(contains(aff.message, "cpu " + std::to_string(cpus) + " does not exist")) << aff.message;
    EXPECT_TRUE(contains(aff.message, std::to_string(cpus) + " configured")) << aff.message;
    EXPECT_TRUE(contains(aff.message, "cgroup cpuset")) << aff.message;
    cpu_set_t now;  // left as it was
    CPU_ZERO(&now);
    ASSERT_EQ(sched_getaffinity(0, sizeof now, &now), 0);
    EXPECT_TRUE(CPU_EQUAL(&now, &before));
  });
}

TEST(RtSetup, RequirePreemptRtFailsExactlyOnANonRtKernel) {
  on_own_thread([] {
    RtSetupOptions o = nothing();
    o.require_preempt_rt = true;
    const bool rt = kernel_rt_info().preempt_rt;
    if (rt) {
      EXPECT_NO_THROW(setup_rt(o));
    } else {
      EXPECT_THROW(setup_rt(o), std::runtime_error);
      o.allow_non_rt = true;
      const RtSetupReport rep = setup_rt(o);
      EXPECT_EQ(rep.step("kernel")->status, RtStepStatus::kFailed);
      EXPECT_EQ(rep.warnings().size(), 1u);  // the kernel once, not twice
    }
  });
}

}  // namespace
