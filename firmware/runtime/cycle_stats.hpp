#pragma once
// Cycle statistics of the executive: fixed-bin histograms of wake-up latency and compute time,
// min/max/mean, percentiles read from the histogram, and overrun counts. Allocation-free: all
// storage is inside the object (about 16 KB), so it lives in the executive, made at start-up.
//
// Percentiles from a histogram are approximate by construction: percentile_ns(q) is the upper
// edge of the bin that holds the ceil(q * count)-th smallest sample, clamped to the largest
// sample seen. So it is never below the true percentile and at most one bin width above it
// (exact max when the sample falls in the overflow bin). Cheap to record (one division and
// one increment), which is what the RT path needs; exact order statistics would need the
// samples stored.

#include <array>
#include <cstdint>

namespace coweld::fw {

class CycleHistogram {
 public:
  static constexpr int kBins = 1000;  // plus one overflow bin

  explicit CycleHistogram(std::int64_t bin_width_ns) noexcept;

  /// Negative samples (a clock that woke early) are clamped to 0 and counted as such.
  void add(std::int64_t ns) noexcept;
  void reset() noexcept;

  std::int64_t bin_width_ns() const noexcept { return bin_width_; }
  /// Samples >= kBins * bin_width_ns land in the overflow bin.
  std::int64_t range_ns() const noexcept { return bin_width_ * kBins; }
  /// Count in bin i (0..kBins-1: [i*w, (i+1)*w); kBins: overflow).
  std::uint64_t bin(int i) const noexcept;
  std::uint64_t overflow() const noexcept { return counts_[kBins]; }
  std::uint64_t count() const noexcept { return count_; }
  std::uint64_t negative_count() const noexcept { return negatives_; }
  std::int64_t min_ns() const noexcept { return count_ ? min_ : 0; }
  std::int64_t max_ns() const noexcept { return count_ ? max_ : 0; }
  double mean_ns() const noexcept;
  /// q in (0, 1]: see the header comment. 0 when empty.
  std::int64_t percentile_ns(double q) const noexcept;

 private:
  std::int64_t bin_width_;
  std::array<std::uint64_t, kBins + 1> counts_{};
  std::uint64_t count_ = 0;
  std::uint64_t negatives_ = 0;
  std::int64_t min_ = 0;
  std::int64_t max_ = 0;
  // Sum in ns: 2^63 ns is 292 years of samples, no overflow in practice.
  std::int64_t sum_ = 0;
};

class CycleStats {
 public:
  // Latency: 1 us bins to 1 ms. Compute time: 10 us bins to 10 ms (covers periods <= 10 ms).
  static constexpr std::int64_t kLatencyBinNs = 1'000;
  static constexpr std::int64_t kComputeBinNs = 10'000;

  CycleStats() noexcept : latency_(kLatencyBinNs), compute_(kComputeBinNs) {}

  /// One executed cycle. `overrun`: it finished after the next deadline. `skipped`: grid
  /// slots it made the executive skip (0 unless overrun).
  void record(std::int64_t latency_ns, std::int64_t compute_ns, bool overrun,
              std::uint64_t skipped) noexcept;
  void reset() noexcept;

  const CycleHistogram& latency() const noexcept { return latency_; }
  const CycleHistogram& compute() const noexcept { return compute_; }
  std::uint64_t cycles() const noexcept { return latency_.count(); }
  std::uint64_t overruns() const noexcept { return overruns_; }
  std::uint64_t skipped_cycles() const noexcept { return skipped_; }
  std::uint32_t overrun_streak() const noexcept { return streak_; }
  std::uint32_t longest_overrun_streak() const noexcept { return longest_streak_; }

 private:
  CycleHistogram latency_;
  CycleHistogram compute_;
  std::uint64_t overruns_ = 0;
  std::uint64_t skipped_ = 0;
  std::uint32_t streak_ = 0;
  std::uint32_t longest_streak_ = 0;
};

}  // namespace coweld::fw
