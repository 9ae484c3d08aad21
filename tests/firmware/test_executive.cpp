// Cyclic executive, cycle statistics and the two board clocks. Everything timing-related runs
// on the virtual clock, where the expected wake-up times are exact; the Linux clock test only
// checks invariants that hold on any machine (never early, on the grid, monotonic).

#include "board/linux/linux_clock.hpp"
#include "board/sim/virtual_clock.hpp"
#include "firmware/runtime/cycle_stats.hpp"
#include "firmware/runtime/executive.hpp"
#include "support/alloc_counter.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <cstdint>
#include <random>
#include <thread>
#include <vector>

namespace coweld::fw {
namespace {

constexpr std::int64_t kUs = 1'000;
constexpr std::int64_t kMs = 1'000'000;

// A cycle function that records what it saw and "computes" for a scripted time on the
// virtual clock. Fixed-size storage so it can run under the allocation counter.
struct Recorder {
  static constexpr std::size_t kMax = 20'000;
  sim::VirtualClock* clock = nullptr;
  std::int64_t compute_ns = 0;
  std::array<std::int64_t, 64> compute_override{};  // by execution index, if > 0
  std::array<CycleInfo, kMax> seen{};
  std::array<std::int64_t, kMax> end{};
  std::size_t n = 0;
  std::uint64_t stop_at = ~0ull;
  Executive* exec = nullptr;

  void operator()(const CycleInfo& info) noexcept {
    std::int64_t c = compute_ns;
    if (n < compute_override.size() && compute_override[n] > 0) c = compute_override[n];
    clock->advance_ns(c);
    if (n < kMax) {
      seen[n] = info;
      end[n] = clock->now_ns();
    }
    ++n;
    if (exec != nullptr && info.executed == stop_at) exec->request_stop();
  }
};

// ---- CycleHistogram ------------------------------------------------------------------------

TEST(CycleHistogram, BinsOverflowAndPercentilesByHand) {
  CycleHistogram h(1000);
  for (std::int64_t v : {500, 1500, 1500, 2999, 5'000'000}) h.add(v);
  EXPECT_EQ(h.count(), 5u);
  EXPECT_EQ(h.bin(0), 1u);
  EXPECT_EQ(h.bin(1), 2u);
  EXPECT_EQ(h.bin(2), 1u);
  EXPECT_EQ(h.overflow(), 1u);
  EXPECT_EQ(h.min_ns(), 500);
  EXPECT_EQ(h.max_ns(), 5'000'000);
  EXPECT_DOUBLE_EQ(h.mean_ns(), (500.0 + 1500.0 + 1500.0 + 2999.0 + 5e6) / 5.0);
  // rank = ceil(q * 5): the upper edge of the bin holding that sample.
  EXPECT_EQ(h.percentile_ns(0.2), 1000);       // rank 1 -> bin 0
  EXPECT_EQ(h.percentile_ns(0.5), 2000);       // rank 3 -> bin 1
  EXPECT_EQ(h.percentile_ns(0.8), 3000);       // rank 4 -> bin 2
  EXPECT_EQ(h.percentile_ns(0.99), 5'000'000); // rank 5 -> overflow: the max
  EXPECT_EQ(h.percentile_ns(1.0), 5'000'000);
  h.add(-7);  // a clock that woke early: clamped to 0, counted
  EXPECT_EQ(h.negative_count(), 1u);
  EXPECT_EQ(h.min_ns(), 0);
  EXPECT_EQ(h.bin(0), 2u);
  h.reset();
  EXPECT_EQ(h.count(), 0u);
  EXPECT_EQ(h.percentile_ns(0.5), 0);
  EXPECT_EQ(h.max_ns(), 0);
}

TEST(CycleHistogram, PercentileBracketsExactOrderStatistic) {
  // Independent reference: the exact order statistic of the sorted samples. The histogram
  // value must be >= it and less than one bin width above it (or the max, in overflow).
  std::mt19937_64 rng(42);
  std::exponential_distribution<double> d(1.0 / 80'000.0);  // mean 80 us, tail past 1 ms
  CycleHistogram h(1000);
  std::vector<std::int64_t> v;
  for (int i = 0; i < 20'000; ++i) {
    const auto x = static_cast<std::int64_t>(d(rng));
    v.push_back(x);
    h.add(x);
  }
  std::sort(v.begin(), v.end());
  for (double q : {0.01, 0.1, 0.5, 0.9, 0.99, 0.999, 0.9999}) {
    const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size()) - 1e-6));
    const std::int64_t exact = v[rank - 1];
    const std::int64_t got = h.percentile_ns(q);
    EXPECT_GE(got, exact) << q;
    if (exact < h.range_ns()) {
      EXPECT_LT(got - exact, 1000) << q;
    } else {
      EXPECT_EQ(got, v.back()) << q;
    }
  }
  EXPECT_EQ(h.max_ns(), v.back());
  EXPECT_EQ(h.min_ns(), v.front());
}

TEST(CycleStats, OverrunStreaks) {
  CycleStats s;
  const bool pattern[] = {false, true, true, false, true, true, true, false, true};
  for (bool o : pattern) s.record(0, 0, o, o ? 1 : 0);
  EXPECT_EQ(s.cycles(), 9u);
  EXPECT_EQ(s.overruns(), 6u);
  EXPECT_EQ(s.skipped_cycles(), 6u);
  EXPECT_EQ(s.longest_overrun_streak(), 3u);
  EXPECT_EQ(s.overrun_streak(), 1u);
}

// ---- VirtualClock --------------------------------------------------------------------------

TEST(VirtualClock, SleepJumpsAndNoiseIsSeededAndBounded) {
  sim::VirtualClock c(100);
  c.sleep_until_ns(50);  // in the past: no jump back
  EXPECT_EQ(c.now_ns(), 100);
  c.sleep_until_ns(1000);
  EXPECT_EQ(c.now_ns(), 1000);
  c.advance_ns(-5);
  EXPECT_EQ(c.now_ns(), 1000);
  c.delay_next_wake_ns(30);
  c.sleep_until_ns(2000);
  EXPECT_EQ(c.now_ns(), 2030);
  c.sleep_until_ns(3000);
  EXPECT_EQ(c.now_ns(), 3000);  // one-shot only

  sim::VirtualClockNoise noise;
  noise.max_jitter_ns = 10 * kUs;
  noise.late_probability = 0.1;
  noise.late_ns = 5 * kMs;
  noise.seed = 7;
  sim::VirtualClock a, b;
  a.set_noise(noise);
  b.set_noise(noise);
  int late = 0;
  for (int i = 1; i <= 5000; ++i) {
    const std::int64_t t = i * 10 * kMs;
    a.sleep_until_ns(t);
    b.sleep_until_ns(t);
    ASSERT_EQ(a.now_ns(), b.now_ns());
    const std::int64_t extra = a.now_ns() - t;
    ASSERT_GE(extra, 0);
    const bool is_late = extra >= noise.late_ns;
    late += is_late ? 1 : 0;
    ASSERT_LE(extra - (is_late ? noise.late_ns : 0), noise.max_jitter_ns);
  }
  EXPECT_GT(late, 350);  // 500 expected; binomial sd ~21
  EXPECT_LT(late, 650);
}

// ---- Executive on the virtual clock --------------------------------------------------------

TEST(Executive, WakesExactlyOnTheAbsoluteGrid) {
  sim::VirtualClock clock(123);
  Recorder rec;
  rec.clock = &clock;
  rec.compute_ns = 300 * kUs;
  Executive ex(clock, {2 * kMs, 3}, CycleFunction::bind(rec));
  const RunResult r = ex.run_cycles(100);
  EXPECT_EQ(r.status, ExecStatus::kOk);
  EXPECT_EQ(r.executed, 100u);
  ASSERT_EQ(rec.n, 100u);
  const std::int64_t origin = 123 + 2 * kMs;  // default origin: now + period
  for (std::size_t k = 0; k < 100; ++k) {
    EXPECT_EQ(rec.seen[k].cycle, k);
    EXPECT_EQ(rec.seen[k].due_ns, origin + static_cast<std::int64_t>(k) * 2 * kMs);
    EXPECT_EQ(rec.seen[k].wake_ns, rec.seen[k].due_ns);
    EXPECT_EQ(rec.seen[k].latency_ns, 0);
  }
  EXPECT_EQ(ex.stats().cycles(), 100u);
  EXPECT_EQ(ex.stats().latency().bin(0), 100u);
  EXPECT_EQ(ex.stats().compute().bin(30), 100u);  // 300 us in 10 us bins
  EXPECT_EQ(ex.stats().compute().min_ns(), 300 * kUs);
  EXPECT_EQ(ex.stats().compute().max_ns(), 300 * kUs);
  EXPECT_EQ(ex.stats().overruns(), 0u);
  EXPECT_EQ(clock.sleeps(), 100u);
  EXPECT_EQ(ex.next_cycle(), 100u);
}

TEST(Executive, StartAtAndContinuingRuns) {
  sim::VirtualClock clock(0);
  Recorder rec;
  rec.clock = &clock;
  Executive ex(clock, {5 * kMs, 3}, CycleFunction::bind(rec));
  ex.start_at(0);
  ex.run_cycles(3);
  ex.run_cycles(2);  // continues the same grid, no resync
  ASSERT_EQ(rec.n, 5u);
  for (std::size_t k = 0; k < 5; ++k) {
    EXPECT_EQ(rec.seen[k].wake_ns, static_cast<std::int64_t>(k) * 5 * kMs);
  }
  EXPECT_EQ(ex.resyncs(), 0u);
  // Time spent outside run_cycles is not an overrun: re-align to the grid, count a resync.
  clock.advance_ns(101 * kMs);  // now = 20 ms + 101 ms
  ex.run_cycles(2);
  ASSERT_EQ(rec.n, 7u);
  EXPECT_EQ(ex.resyncs(), 1u);
  EXPECT_EQ(rec.seen[5].wake_ns, 125 * kMs);
  EXPECT_EQ(rec.seen[5].cycle, 25u);
  EXPECT_EQ(rec.seen[6].wake_ns, 130 * kMs);
  EXPECT_EQ(ex.stats().overruns(), 0u);
}

class ExecutivePeriod : public ::testing::TestWithParam<std::int64_t> {};

TEST_P(ExecutivePeriod, ThousandCyclesNoDrift) {
  const std::int64_t period = GetParam();
  sim::VirtualClock clock(0);
  sim::VirtualClockNoise noise;
  noise.max_jitter_ns = period / 10;  // latency + compute stay below the period
  noise.seed = static_cast<std::uint64_t>(period);
  clock.set_noise(noise);
  Recorder rec;
  rec.clock = &clock;
  rec.compute_ns = period * 8 / 10;
  Executive ex(clock, {period, 3}, CycleFunction::bind(rec));
  ex.start_at(0);
  ASSERT_EQ(ex.run_cycles(1000).executed, 1000u);
  for (std::size_t k = 0; k < 1000; ++k) {
    ASSERT_EQ(rec.seen[k].due_ns, static_cast<std::int64_t>(k) * period);
    ASSERT_GE(rec.seen[k].latency_ns, 0);
    ASSERT_LE(rec.seen[k].latency_ns, period / 10);
  }
  EXPECT_EQ(ex.stats().overruns(), 0u);
  EXPECT_EQ(ex.stats().skipped_cycles(), 0u);
  EXPECT_EQ(ex.next_due_ns(), 1000 * period);  // no drift after 1000 jittered cycles
  EXPECT_LE(ex.stats().latency().max_ns(), period / 10);
}

INSTANTIATE_TEST_SUITE_P(Periods, ExecutivePeriod, ::testing::Values(2 * kMs, 4 * kMs, 5 * kMs));

TEST(Executive, LatencyHistogramAndPercentilesByHand) {
  sim::VirtualClock clock(0);
  Recorder rec;
  rec.clock = &clock;
  rec.compute_ns = 20 * kUs;
  Executive ex(clock, {2 * kMs, 3}, CycleFunction::bind(rec));
  ex.start_at(0);
  // Latencies 0, 1, ..., 99 us, one cycle each, in a shuffled order (order must not matter).
  std::array<int, 100> order{};
  for (int i = 0; i < 100; ++i) order[static_cast<std::size_t>(i)] = (i * 37) % 100;
  for (int d : order) {
    clock.delay_next_wake_ns(d * kUs);
    ASSERT_EQ(ex.run_cycles(1).executed, 1u);
  }
  const CycleHistogram& lat = ex.stats().latency();
  ASSERT_EQ(lat.count(), 100u);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(lat.bin(i), 1u) << i;
  EXPECT_EQ(lat.min_ns(), 0);
  EXPECT_EQ(lat.max_ns(), 99 * kUs);
  EXPECT_DOUBLE_EQ(lat.mean_ns(), 49.5 * 1000.0);
  EXPECT_EQ(lat.percentile_ns(0.50), 50 * kUs);   // rank 50 = 49 us, bin [49, 50) us
  EXPECT_EQ(lat.percentile_ns(0.99), 99 * kUs);   // rank 99 = 98 us -> 99 us edge
  EXPECT_EQ(lat.percentile_ns(0.999), 99 * kUs);  // rank 100 = 99 us, edge clamped to max
  EXPECT_EQ(ex.stats().compute().bin(2), 100u);
  EXPECT_EQ(ex.stats().overruns(), 0u);
  EXPECT_EQ(ex.resyncs(), 0u);
}

TEST(Executive, OverrunsAreCountedAndRealignedWithoutBurst) {
  sim::VirtualClock clock(0);
  Recorder rec;
  rec.clock = &clock;
  rec.compute_ns = 1 * kMs;
  rec.compute_override[3] = 5 * kMs;  // compute beyond the 4 ms period: one slot missed
  rec.compute_override[6] = 9 * kMs;  // two slots missed
  Executive ex(clock, {4 * kMs, 3}, CycleFunction::bind(rec));
  ex.start_at(0);
  ex.run_cycles(5);
  clock.delay_next_wake_ns(4500 * kUs);  // wake-up past the next deadline (execution 5)
  ex.run_cycles(10);
  ASSERT_EQ(rec.n, 15u);
  // Hand-computed grid indices: 0 1 2 3 | 5 (after 5 ms compute at k=3, slot 4 skipped)
  // -> execution 5 at k=6 wakes 4.5 ms late, ends at 6*4+5.5 ms: slot 7 skipped -> k=8;
  // execution 6 at k=8 computes 9 ms: slots 9, 10 skipped -> k=11, 12, ...
  const std::uint64_t expect_k[15] = {0, 1, 2, 3, 5, 6, 8, 11, 12, 13, 14, 15, 16, 17, 18};
  for (std::size_t i = 0; i < 15; ++i) {
    EXPECT_EQ(rec.seen[i].cycle, expect_k[i]) << i;
    EXPECT_EQ(rec.seen[i].due_ns, static_cast<std::int64_t>(expect_k[i]) * 4 * kMs) << i;
    if (i != 5) {
      EXPECT_EQ(rec.seen[i].latency_ns, 0) << i;  // no burst: every wake on time
    }
  }
  EXPECT_EQ(rec.seen[5].latency_ns, 4500 * kUs);
  EXPECT_EQ(ex.stats().overruns(), 3u);
  EXPECT_EQ(ex.stats().skipped_cycles(), 4u);
  EXPECT_EQ(ex.stats().longest_overrun_streak(), 2u);  // executions 5 and 6
  EXPECT_EQ(ex.stats().overrun_streak(), 0u);
  EXPECT_EQ(ex.status(), ExecStatus::kOk);
  EXPECT_EQ(ex.stats().latency().overflow(), 1u);  // 4.5 ms > 1 ms range
  EXPECT_EQ(ex.stats().compute().max_ns(), 9 * kMs);
}

TEST(Executive, FinishingExactlyAtTheNextDeadlineIsNoOverrun) {
  sim::VirtualClock clock(0);
  Recorder rec;
  rec.clock = &clock;
  rec.compute_ns = 2 * kMs;
  Executive ex(clock, {2 * kMs, 1}, CycleFunction::bind(rec));
  ex.start_at(0);
  ex.run_cycles(10);
  EXPECT_EQ(ex.stats().overruns(), 0u);
  EXPECT_EQ(rec.seen[9].due_ns, 18 * kMs);
  EXPECT_EQ(ex.status(), ExecStatus::kOk);
}

TEST(Executive, OverrunsInARowLatchACycleOverrunFault) {
  sim::VirtualClock clock(0);
  Recorder rec;
  rec.clock = &clock;
  rec.compute_ns = 1 * kMs;
  // Two in a row (below the limit), one good, then three in a row.
  for (std::size_t i : {2u, 3u, 5u, 6u, 7u}) rec.compute_override[i] = 5 * kMs;
  Executive ex(clock, {4 * kMs, 3}, CycleFunction::bind(rec));
  ex.start_at(0);
  const RunResult r = ex.run_cycles(12);
  EXPECT_EQ(r.status, ExecStatus::kFault);
  EXPECT_EQ(r.executed, 12u);  // the executive keeps cycling: the E-stop must be commanded
  // k: 0 1 2 4 6 7 9 11 13 14 ...: the third overrun in a row is execution 7 at k = 11.
  const FaultCause& f = ex.fault();
  EXPECT_EQ(f.kind, FaultKind::kCycleOverrun);
  EXPECT_EQ(f.cycle, 11u);
  EXPECT_EQ(rec.seen[7].cycle, 11u);
  EXPECT_DOUBLE_EQ(f.measured, 3.0);
  EXPECT_DOUBLE_EQ(f.limit, 3.0);
  EXPECT_EQ(f.robot, kNoIndex);
  EXPECT_EQ(f.axis, kNoIndex);
  EXPECT_EQ(f.sensor, kNoIndex);
  EXPECT_EQ(reaction_for(f.kind), Reaction::kEstop);
  EXPECT_EQ(ex.stats().overruns(), 5u);
  EXPECT_EQ(ex.stats().longest_overrun_streak(), 3u);
  // The cycle function sees the streak and the latch.
  EXPECT_EQ(rec.seen[7].overrun_streak, 2u);
  EXPECT_FALSE(rec.seen[7].fault_latched);
  EXPECT_TRUE(rec.seen[8].fault_latched);
  EXPECT_EQ(ex.status(), ExecStatus::kFault);
  ex.clear_fault();
  EXPECT_EQ(ex.status(), ExecStatus::kOk);
  EXPECT_EQ(ex.run_cycles(3).status, ExecStatus::kOk);
}

// One stall as long as overrun_limit periods leaves the drives as long without a setpoint as
// overrun_limit overruns in a row: the same fault. One slot fewer is counted, not latched.
TEST(Executive, OneOverrunThatSkipsTheLimitsSlotsLatchesTheFault) {
  sim::VirtualClock clock(0);
  Recorder rec;
  rec.clock = &clock;
  rec.compute_ns = 1 * kMs;
  rec.compute_override[2] = 4 * kMs * 2 + 2 * kMs;  // ends at 8 + 10 ms: slots 3, 4 skipped (2 < 3)
  rec.compute_override[4] = 4 * kMs * 3 + 1 * kMs;  // 13 ms: slots skipped 3 = the limit
  Executive ex(clock, {4 * kMs, 3}, CycleFunction::bind(rec));
  ex.start_at(0);
  ex.run_cycles(4);
  EXPECT_EQ(ex.status(), ExecStatus::kOk) << "two slots skipped by one overrun is below the limit";
  EXPECT_EQ(ex.stats().skipped_cycles(), 2u);
  ex.run_cycles(2);
  ASSERT_EQ(ex.status(), ExecStatus::kFault);
  const FaultCause& f = ex.fault();
  EXPECT_EQ(f.kind, FaultKind::kCycleOverrun);
  EXPECT_EQ(f.cycle, rec.seen[4].cycle);
  EXPECT_DOUBLE_EQ(f.measured, 3.0);  // slots skipped
  EXPECT_DOUBLE_EQ(f.limit, 3.0);
  EXPECT_EQ(ex.stats().longest_overrun_streak(), 1u);
}

TEST(Executive, RandomOverrunsMatchAnIndependentRecount) {
  sim::VirtualClock clock(0);
  sim::VirtualClockNoise noise;
  noise.max_jitter_ns = 300 * kUs;
  noise.late_probability = 0.03;
  noise.late_ns = 3 * kMs;
  noise.seed = 2024;
  clock.set_noise(noise);
  Recorder rec;
  rec.clock = &clock;
  rec.compute_ns = 1200 * kUs;
  const std::int64_t period = 2 * kMs;
  Executive ex(clock, {period, 1000}, CycleFunction::bind(rec));
  ex.start_at(0);
  ex.run_cycles(5000);
  ASSERT_EQ(rec.n, 5000u);
  std::uint64_t overruns = 0, skipped = 0;
  for (std::size_t i = 0; i < rec.n; ++i) {
    const CycleInfo& c = rec.seen[i];
    ASSERT_EQ(c.due_ns % period, 0);
    ASSERT_GE(c.wake_ns, c.due_ns);
    const bool over = rec.end[i] > c.due_ns + period;
    overruns += over ? 1 : 0;
    if (i + 1 < rec.n) {
      const CycleInfo& d = rec.seen[i + 1];
      // Next slot: the first on the grid at or after the end; never before it (no burst).
      ASSERT_GE(d.due_ns, rec.end[i]);
      ASSERT_LT(d.due_ns - rec.end[i], period);
      ASSERT_EQ(d.due_ns, static_cast<std::int64_t>(d.cycle) * period);
      ASSERT_EQ(over, d.cycle > c.cycle + 1);
      skipped += d.cycle - c.cycle - 1;
    }
  }
  skipped += ex.next_cycle() - rec.seen[rec.n - 1].cycle - 1;
  EXPECT_GT(overruns, 50u);
  EXPECT_EQ(ex.stats().overruns(), overruns);
  EXPECT_EQ(ex.stats().skipped_cycles(), skipped);
  EXPECT_EQ(ex.next_cycle(), 5000u + skipped);
  EXPECT_EQ(ex.status(), ExecStatus::kOk);  // limit 1000 never reached
}

TEST(Executive, RequestStopAndInvalidConfig) {
  sim::VirtualClock clock(0);
  Recorder rec;
  rec.clock = &clock;
  Executive ex(clock, {2 * kMs, 3}, CycleFunction::bind(rec));
  rec.exec = &ex;
  rec.stop_at = 10;
  const RunResult r = ex.run();
  EXPECT_EQ(r.status, ExecStatus::kStopped);
  EXPECT_EQ(r.executed, 11u);
  EXPECT_EQ(ex.run_cycles(4).executed, 4u);  // the request was consumed

  Executive no_fn(clock, {2 * kMs, 3}, CycleFunction{});
  EXPECT_EQ(no_fn.run_cycles(1).status, ExecStatus::kInvalidConfig);
  Executive bad_period(clock, {0, 3}, CycleFunction::bind(rec));
  EXPECT_EQ(bad_period.run_cycles(1).status, ExecStatus::kInvalidConfig);
  Executive bad_limit(clock, {2 * kMs, 0}, CycleFunction::bind(rec));
  EXPECT_EQ(bad_limit.run_cycles(1).status, ExecStatus::kInvalidConfig);
}

void plain_cycle(void* context, const CycleInfo& info) noexcept {
  *static_cast<std::uint64_t*>(context) += info.cycle;
}

TEST(Executive, PlainFunctionPointer) {
  sim::VirtualClock clock(0);
  std::uint64_t sum = 0;
  Executive ex(clock, {4 * kMs, 3}, CycleFunction(&plain_cycle, &sum));
  ex.run_cycles(10);
  EXPECT_EQ(sum, 45u);
}

TEST(Executive, AllocFreeOverThousandsOfCycles) {
  sim::VirtualClock clock(0);
  sim::VirtualClockNoise noise;
  noise.max_jitter_ns = 200 * kUs;
  noise.late_probability = 0.01;
  noise.late_ns = 6 * kMs;
  noise.seed = 99;
  clock.set_noise(noise);
  auto rec = std::make_unique<Recorder>();  // large: off the stack, before arming
  rec->clock = &clock;
  rec->compute_ns = 1 * kMs;
  Executive ex(clock, {2 * kMs, 3}, CycleFunction::bind(*rec));
  RunResult r;
  long allocations = 0;
  {
    test::AllocCounter counter;
    r = ex.run_cycles(10'000);
    ex.request_stop();
    ex.run();
    (void)ex.stats().latency().percentile_ns(0.999);
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(r.executed, 10'000u);
  EXPECT_GT(ex.stats().overruns(), 0u);  // the noise did exercise the overrun path
}

// ---- Linux clock (real time; invariants only, no thresholds) -------------------------------

TEST(LinuxClock, FiftyCyclesAtTwoMillisecondsAreSane) {
  board::LinuxClock clock;
  const std::int64_t a = clock.now_ns();
  const std::int64_t b = clock.now_ns();
  EXPECT_GE(b, a);
  clock.sleep_until_ns(a - 10 * kMs);  // in the past: returns
  clock.sleep_until_ns(-1);

  struct Log {
    board::LinuxClock* clock;
    std::array<CycleInfo, 50> seen{};
    std::size_t n = 0;
    void operator()(const CycleInfo& info) noexcept {
      if (n < seen.size()) seen[n++] = info;
    }
  } log{&clock};
  const std::int64_t period = 2 * kMs;
  Executive ex(clock, {period, 1'000'000}, CycleFunction::bind(log));
  const std::int64_t t0 = clock.now_ns();
  const RunResult r = ex.run_cycles(50);
  const std::int64_t t1 = clock.now_ns();
  ASSERT_EQ(r.executed, 50u);
  ASSERT_EQ(log.n, 50u);
  const std::int64_t origin = log.seen[0].due_ns;
  EXPECT_GE(origin, t0);
  for (std::size_t i = 0; i < log.n; ++i) {
    const CycleInfo& c = log.seen[i];
    EXPECT_GE(c.wake_ns, c.due_ns) << i;  // absolute sleep never wakes early
    EXPECT_EQ((c.due_ns - origin) % period, 0) << i;
    if (i > 0) {
      EXPECT_GT(c.cycle, log.seen[i - 1].cycle);
      EXPECT_GT(c.wake_ns, log.seen[i - 1].wake_ns);
    }
  }
  EXPECT_GE(t1 - t0, 49 * period);  // at least the grid span (lower bound only)
  EXPECT_EQ(ex.stats().cycles(), 50u);
  EXPECT_EQ(ex.next_cycle(), 50u + ex.stats().skipped_cycles());
  std::printf("[ linux ] 50 x 2 ms: latency p50 %lld us, p99 %lld us, max %lld us, overruns %llu\n",
              static_cast<long long>(ex.stats().latency().percentile_ns(0.5) / kUs),
              static_cast<long long>(ex.stats().latency().percentile_ns(0.99) / kUs),
              static_cast<long long>(ex.stats().latency().max_ns() / kUs),
              static_cast<unsigned long long>(ex.stats().overruns()));
}

TEST(LinuxClock, RequestStopFromAnotherThread) {
  board::LinuxClock clock;
  std::atomic<std::uint64_t> cycles{0};
  struct Count {
    std::atomic<std::uint64_t>* n;
    void operator()(const CycleInfo&) noexcept { n->fetch_add(1, std::memory_order_relaxed); }
  } count{&cycles};
  Executive ex(clock, {2 * kMs, 1'000'000}, CycleFunction::bind(count));
  std::thread stopper([&] {
    while (cycles.load(std::memory_order_relaxed) < 5) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    ex.request_stop();
  });
  const RunResult r = ex.run();
  stopper.join();
  EXPECT_EQ(r.status, ExecStatus::kStopped);
  EXPECT_GE(r.executed, 5u);
}

}  // namespace
}  // namespace coweld::fw
