// The executive latency probe: on the virtual clock every figure is known exactly (zero
// latency, injected latencies, simulated compute time); on the Linux clock only counts and
// invariants are checked, never a duration (shared, noisy machine).
#include "firmware/runtime/latency_probe.hpp"

#include "support/alloc_counter.hpp"
#include "board/linux/linux_clock.hpp"
#include "board/sim/virtual_clock.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <vector>

namespace {

using namespace coweld;
using fw::CycleFunction;
using fw::CycleInfo;
using fw::LatencyProbe;
using fw::LatencyProbeConfig;
using fw::LatencyReport;

constexpr std::int64_t kMs = 1'000'000;

// Simulated compute time: the work moves the virtual clock on by a fixed amount.
struct AdvanceWork {
  sim::VirtualClock* clock;
  std::int64_t dt;
  std::uint64_t calls = 0;
  void operator()(const CycleInfo&) noexcept {
    clock->advance_ns(dt);
    ++calls;
  }
};

TEST(NearestRank, MatchesHandCountedRanks) {
  std::vector<std::int64_t> v(1000);
  std::iota(v.begin(), v.end(), 1);  // 1..1000
  std::reverse(v.begin(), v.end());  // distribution_of must sort
  const fw::SampleDistribution d = fw::distribution_of(v);
  EXPECT_EQ(d.count, 1000u);
  EXPECT_EQ(d.min_ns, 1);
  EXPECT_EQ(d.p50_ns, 500);   // 500th smallest
  EXPECT_EQ(d.p99_ns, 990);
  EXPECT_EQ(d.p999_ns, 999);
  EXPECT_EQ(d.max_ns, 1000);
  EXPECT_DOUBLE_EQ(d.mean_ns, 500.5);

  const std::vector<std::int64_t> ten{1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
  EXPECT_EQ(fw::nearest_rank(ten, 0.5), 5);
  EXPECT_EQ(fw::nearest_rank(ten, 0.99), 10);  // ceil(9.9) = 10th
  EXPECT_EQ(fw::nearest_rank(ten, 0.999), 10);
  EXPECT_EQ(fw::nearest_rank({}, 0.5), 0);
  EXPECT_EQ(fw::distribution_of({}).count, 0u);
}

TEST(LatencyProbe, VirtualClockGivesZeroLatencyAndTheExactCycleCount) {
  sim::VirtualClock clock(0);
  LatencyProbe probe(2000);
  fw::SpinWork work{500};
  LatencyProbeConfig c;
  c.period_ns = 2 * kMs;
  c.cycles = 1500;
  const LatencyReport r = probe.run(clock, c, CycleFunction::bind(work));
  EXPECT_EQ(r.status, fw::ExecStatus::kOk);
  EXPECT_EQ(r.cycles, 1500u);
  EXPECT_EQ(r.latency.count, 1500u);
  EXPECT_EQ(r.compute.count, 1500u);
  EXPECT_EQ(r.latency.max_ns, 0);
  EXPECT_EQ(r.latency.p999_ns, 0);
  EXPECT_EQ(r.latency.min_ns, 0);
  EXPECT_EQ(r.compute.max_ns, 0);  // time only moves when the clock is told to
  EXPECT_EQ(r.overruns, 0u);
  EXPECT_EQ(r.skipped_cycles, 0u);
  EXPECT_EQ(r.histogram_latency_max_ns, 0);
  EXPECT_EQ(clock.sleeps(), 1500u);
  EXPECT_EQ(r.wall_ns, 1499 * 2 * kMs);  // first due to the last wake
  EXPECT_EQ(probe.latencies().size(), 1500u);
}

TEST(LatencyProbe, InjectedLatenciesComeOutExactly) {
  sim::VirtualClock clock(5 * kMs);
  sim::VirtualClockNoise noise;
  noise.max_jitter_ns = 80'000;  // below the period: no overrun
  noise.seed = 7;
  clock.set_noise(noise);
  LatencyProbe probe(4000);
  AdvanceWork work{&clock, 123'456};
  LatencyProbeConfig c;
  c.period_ns = 1 * kMs;
  c.cycles = 4000;
  const LatencyReport r = probe.run(clock, c, CycleFunction::bind(work));
  ASSERT_EQ(r.cycles, 4000u);
  EXPECT_EQ(r.overruns, 0u);
  // Every injected nanosecond is one of latency, and each compute time is exactly dt.
  const auto lat = probe.latencies();
  EXPECT_EQ(std::accumulate(lat.begin(), lat.end(), std::int64_t{0}), clock.injected_ns());
  EXPECT_TRUE(std::is_sorted(lat.begin(), lat.end()));
  EXPECT_LE(r.latency.max_ns, noise.max_jitter_ns);
  EXPECT_EQ(r.compute.min_ns, 123'456);
  EXPECT_EQ(r.compute.max_ns, 123'456);
  EXPECT_EQ(work.calls, 4000u);
  // The percentiles are order statistics of the stored samples, and the executive's
  // histogram agrees to within its 1 us bin.
  EXPECT_EQ(r.latency.p999_ns, lat[3995]);  // ceil(0.999 * 4000) = 3996th
  EXPECT_EQ(r.latency.p50_ns, lat[1999]);
  EXPECT_GE(r.histogram_latency_p999_ns, r.latency.p999_ns);
  EXPECT_LE(r.histogram_latency_p999_ns, r.latency.p999_ns + 1'000);
  EXPECT_EQ(r.histogram_latency_max_ns, r.latency.max_ns);
}

TEST(LatencyProbe, OneLateWakeIsTheMaximumAndNothingElse) {
  sim::VirtualClock clock(0);
  clock.delay_next_wake_ns(300'000);
  LatencyProbe probe(100);
  fw::SpinWork work{10};
  LatencyProbeConfig c;
  c.period_ns = 2 * kMs;
  c.cycles = 100;
  const LatencyReport r = probe.run(clock, c, CycleFunction::bind(work));
  EXPECT_EQ(r.latency.max_ns, 300'000);
  EXPECT_EQ(r.latency.p99_ns, 0);   // 99th of 100: the late one is the 100th
  EXPECT_EQ(r.latency.p999_ns, 300'000);
  EXPECT_DOUBLE_EQ(r.latency.mean_ns, 3'000.0);
}

TEST(LatencyProbe, OverrunsAreCountedAndSkippedSlotsNotRun) {
  sim::VirtualClock clock(0);
  LatencyProbe probe(50);
  AdvanceWork work{&clock, 2 * kMs + kMs / 2};  // 2.5 periods of 1 ms: next free slot is k + 3
  LatencyProbeConfig c;
  c.period_ns = 1 * kMs;
  c.cycles = 50;
  c.overrun_limit = 3;
  const LatencyReport r = probe.run(clock, c, CycleFunction::bind(work));
  EXPECT_EQ(r.cycles, 50u);
  EXPECT_EQ(r.overruns, 50u);
  EXPECT_EQ(r.skipped_cycles, 100u);
  EXPECT_EQ(r.longest_overrun_streak, 50u);
  EXPECT_EQ(r.status, fw::ExecStatus::kFault);
  EXPECT_EQ(r.latency.max_ns, 0);  // skipping re-aligns onto the grid
  EXPECT_EQ(r.compute.p50_ns, 2 * kMs + kMs / 2);
}

TEST(LatencyProbe, RejectsWhatCannotRunWithoutTouchingTheClock) {
  sim::VirtualClock clock(0);
  LatencyProbe probe(10);
  fw::SpinWork work{1};
  LatencyProbeConfig c;
  c.period_ns = kMs;
  c.cycles = 11;  // above capacity
  EXPECT_EQ(probe.run(clock, c, CycleFunction::bind(work)).status, fw::ExecStatus::kInvalidConfig);
  c.cycles = 0;
  EXPECT_EQ(probe.run(clock, c, CycleFunction::bind(work)).status, fw::ExecStatus::kInvalidConfig);
  c.cycles = 5;
  c.period_ns = 0;
  EXPECT_EQ(probe.run(clock, c, CycleFunction::bind(work)).status, fw::ExecStatus::kInvalidConfig);
  c.period_ns = kMs;
  EXPECT_EQ(probe.run(clock, c, CycleFunction{}).status, fw::ExecStatus::kInvalidConfig);
  EXPECT_EQ(clock.sleeps(), 0u);
  EXPECT_EQ(probe.latencies().size(), 0u);
  EXPECT_EQ(probe.run(clock, c, CycleFunction::bind(work)).cycles, 5u);  // and still usable
}

TEST(LatencyProbe, RunDoesNotAllocate) {
  sim::VirtualClock clock(0);
  LatencyProbe probe(1000);
  fw::SpinWork work{100};
  LatencyProbeConfig c;
  c.period_ns = 2 * kMs;
  c.cycles = 1000;
  const CycleFunction fn = CycleFunction::bind(work);
  test::AllocCounter counter;
  const LatencyReport r = probe.run(clock, c, fn);
  EXPECT_EQ(counter.count(), 0);
  EXPECT_EQ(r.cycles, 1000u);
}

TEST(LatencyProbe, LinuxClockCountsAreConsistent) {
  board::LinuxClock clock;
  LatencyProbe probe(300);
  fw::SpinWork work{1000};
  LatencyProbeConfig c;
  c.period_ns = 2 * kMs;
  c.cycles = 300;
  c.overrun_limit = 1'000;  // a loaded machine may overrun; that is counted, not failed
  const LatencyReport r = probe.run(clock, c, CycleFunction::bind(work));
  EXPECT_NE(r.status, fw::ExecStatus::kInvalidConfig);
  EXPECT_EQ(r.cycles, 300u);
  EXPECT_EQ(r.latency.count, 300u);
  EXPECT_EQ(r.compute.count, 300u);
  // An absolute clock_nanosleep never returns early.
  EXPECT_GE(r.latency.min_ns, 0);
  EXPECT_GE(r.compute.min_ns, 0);
  EXPECT_LE(r.latency.p50_ns, r.latency.p99_ns);
  EXPECT_LE(r.latency.p99_ns, r.latency.p999_ns);
  EXPECT_LE(r.latency.p999_ns, r.latency.max_ns);
  EXPECT_GE(r.skipped_cycles, r.overruns);
  // The last cycle is due (299 + skipped) periods after the first, and ends after its due time.
  EXPECT_GE(r.wall_ns, static_cast<std::int64_t>(299 + r.skipped_cycles) * c.period_ns);
  // Histogram and exact figures describe the same samples.
  EXPECT_GE(r.histogram_latency_p999_ns, r.latency.p999_ns);
  EXPECT_EQ(r.histogram_latency_max_ns, r.latency.max_ns);
}

}  // namespace
