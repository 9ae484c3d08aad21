#include "firmware/runtime/latency_probe.hpp"

#include <algorithm>
#include <cmath>

namespace coweld::fw {

std::int64_t nearest_rank(std::span<const std::int64_t> sorted, double q) noexcept {
  if (sorted.empty()) return 0;
  const double n = static_cast<double>(sorted.size());
  auto rank = static_cast<std::size_t>(std::ceil(q * n));
  rank = std::clamp<std::size_t>(rank, 1, sorted.size());
  return sorted[rank - 1];
}

SampleDistribution distribution_of(std::span<std::int64_t> samples) noexcept {
  SampleDistribution d;
  if (samples.empty()) return d;
  std::sort(samples.begin(), samples.end());
  d.count = samples.size();
  d.min_ns = samples.front();
  d.max_ns = samples.back();
  d.p50_ns = nearest_rank(samples, 0.5);
  d.p99_ns = nearest_rank(samples, 0.99);
  d.p999_ns = nearest_rank(samples, 0.999);
  double sum = 0.0;
  for (const std::int64_t s : samples) sum += static_cast<double>(s);
  d.mean_ns = sum / static_cast<double>(samples.size());
  return d;
}

// The executive's cycle function: the work, then one clock read for its end, then two
// stores. The latency is the executive's own (info.latency_ns), so the figures are the
// executive's view of its wake-ups, exactly what it records in CycleStats.
struct LatencyProbe::Recorder {
  board::BoardClock* clock;
  CycleFunction work;
  std::int64_t* latency;
  std::int64_t* compute;
  std::uint64_t capacity;
  std::uint64_t used = 0;
  std::int64_t first_due = 0;
  std::int64_t last_end = 0;

  void operator()(const CycleInfo& info) noexcept {
    work(info);
    const std::int64_t end = clock->now_ns();
    if (used == 0) first_due = info.due_ns;
    last_end = end;
    if (used < capacity) {
      latency[used] = info.latency_ns;
      compute[used] = end - info.wake_ns;
      ++used;
    }
  }
};

LatencyProbe::LatencyProbe(std::uint64_t capacity)
    : latency_(static_cast<std::size_t>(capacity), 0), compute_(static_cast<std::size_t>(capacity), 0) {
  // The zero fill above wrote every page: no first-touch page fault inside a cycle.
}

LatencyReport LatencyProbe::run(board::BoardClock& clock, const LatencyProbeConfig& config,
                                CycleFunction work) noexcept {
  LatencyReport rep;
  used_ = 0;
  if (config.cycles == 0 || config.cycles > capacity() || config.period_ns <= 0 ||
      config.overrun_limit == 0 || !work) {
    rep.status = ExecStatus::kInvalidConfig;
    return rep;
  }
  Recorder rec{&clock, work, latency_.data(), compute_.data(), capacity()};
  ExecutiveConfig ec;
  ec.period_ns = config.period_ns;
  ec.overrun_limit = config.overrun_limit;
  Executive exec(clock, ec, CycleFunction::bind(rec));
  const RunResult r = exec.run_cycles(config.cycles);

  used_ = rec.used;
  const CycleStats& st = exec.stats();
  rep.status = r.status;
  rep.cycles = r.executed;
  rep.overruns = st.overruns();
  rep.skipped_cycles = st.skipped_cycles();
  rep.longest_overrun_streak = st.longest_overrun_streak();
  rep.histogram_latency_p999_ns = st.latency().percentile_ns(0.999);
  rep.histogram_latency_max_ns = st.latency().max_ns();
  rep.wall_ns = used_ > 0 ? rec.last_end - rec.first_due : 0;
  rep.latency = distribution_of({latency_.data(), static_cast<std::size_t>(used_)});
  rep.compute = distribution_of({compute_.data(), static_cast<std::size_t>(used_)});
  return rep;
}

void SpinWork::operator()(const CycleInfo& /*info*/) noexcept {
  std::uint64_t x = state;
  for (std::uint32_t i = 0; i < iterations; ++i) {
    x += 0x9e3779b97f4a7c15ull;
    std::uint64_t z = x;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    x ^= z ^ (z >> 31);
  }
  // Stored back: the result is observable, so the loop cannot be removed.
  state = x;
}

}  // namespace coweld::fw
