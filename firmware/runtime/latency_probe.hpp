#pragma once
// The executive's own latency measurement: runs the cyclic executive (firmware/runtime/executive.hpp)
// on a board clock for N cycles at period P around a given cycle function (the work), and
// returns the exact wake-up latency distribution (p50, p99, p99.9, max) and the compute
// time distribution, with the executive's overrun counts. It is what cyclictest measures
// (wake - due of an absolute clock_nanosleep), plus the executive's own bookkeeping and a
// real cycle's work, so the two can be compared (tools/latency).
//
// Exact percentiles: CycleHistogram's are one bin (1 us) coarse and saturate at 1 ms, so the
// probe keeps every latency and compute time in arrays allocated and touched at
// construction (start-up); the cycle itself only stores two integers. The sort for the
// percentiles runs after the last cycle.
// Percentile convention (as CycleHistogram and tools/latency): nearest rank, the
// ceil(q * n)-th smallest sample.
//
// Threads: a probe belongs to the thread that calls run() (the RT thread).

#include "board/port.hpp"
#include "firmware/runtime/executive.hpp"

#include <cstdint>
#include <span>
#include <vector>

namespace coweld::fw {

struct LatencyProbeConfig {
  std::int64_t period_ns = 1'000'000;
  std::uint64_t cycles = 20'000;
  std::uint32_t overrun_limit = 3;  // the executive's fault streak (the run goes on after it)
};

/// Exact order statistics of a sample, ns.
struct SampleDistribution {
  std::uint64_t count = 0;
  std::int64_t min_ns = 0;
  std::int64_t p50_ns = 0;
  std::int64_t p99_ns = 0;
  std::int64_t p999_ns = 0;
  std::int64_t max_ns = 0;
  double mean_ns = 0.0;
};

/// Sorts `samples` in place and reads the distribution off it (all zero when empty).
SampleDistribution distribution_of(std::span<std::int64_t> samples) noexcept;
/// Nearest rank on sorted samples: the ceil(q * n)-th smallest, q in (0, 1]. 0 when empty.
std::int64_t nearest_rank(std::span<const std::int64_t> sorted, double q) noexcept;

struct LatencyReport {
  ExecStatus status = ExecStatus::kOk;  // invalid_config: nothing ran (see LatencyProbe::run)
  std::uint64_t cycles = 0;            // executed cycles
  std::uint64_t overruns = 0;
  std::uint64_t skipped_cycles = 0;
  std::uint32_t longest_overrun_streak = 0;
  SampleDistribution latency;  // wake - due
  SampleDistribution compute;  // end of the work - wake
  /// The executive's own histogram figures (1 us latency bins, 10 us compute bins), a
  /// cross-check of the exact ones: never below them, at most one bin above.
  std::int64_t histogram_latency_p999_ns = 0;
  std::int64_t histogram_latency_max_ns = 0;
  std::int64_t wall_ns = 0;  // clock time from the first due time to the end of the last cycle
};

class LatencyProbe {
 public:
  /// Start-up: allocates and touches storage for `capacity` cycles (throws std::bad_alloc).
  explicit LatencyProbe(std::uint64_t capacity);

  std::uint64_t capacity() const noexcept { return latency_.size(); }

  /// Runs config.cycles cycles of `work` under a fresh executive on `clock` (the first cycle
  /// is due one period after the call). status invalid_config and nothing run when cycles
  /// is 0 or above capacity(), the period is not positive, overrun_limit is 0 or work is
  /// empty. No allocation.
  LatencyReport run(board::BoardClock& clock, const LatencyProbeConfig& config,
                    CycleFunction work) noexcept;

  /// The raw samples of the last run, in cycle order until run() sorts them: valid
  /// (sorted) after run() returned.
  std::span<const std::int64_t> latencies() const noexcept { return {latency_.data(), static_cast<std::size_t>(used_)}; }
  std::span<const std::int64_t> compute_times() const noexcept { return {compute_.data(), static_cast<std::size_t>(used_)}; }

 private:
  struct Recorder;

  std::vector<std::int64_t> latency_;
  std::vector<std::int64_t> compute_;
  std::uint64_t used_ = 0;
};

/// A fixed amount of integer work that no optimiser can drop (splitmix64 steps), for a
/// probe independent of the controller: the same iterations take the same time on a
/// given CPU, whatever the clock (a spin on the clock would never end on a virtual one).
struct SpinWork {
  std::uint32_t iterations = 0;
  std::uint64_t state = 0x9e3779b97f4a7c15ull;
  void operator()(const CycleInfo& info) noexcept;
};

}  // namespace coweld::fw
