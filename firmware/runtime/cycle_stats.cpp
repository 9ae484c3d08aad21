#include "firmware/runtime/cycle_stats.hpp"

#include <cmath>

namespace coweld::fw {

CycleHistogram::CycleHistogram(std::int64_t bin_width_ns) noexcept
    : bin_width_(bin_width_ns > 0 ? bin_width_ns : 1) {}

void CycleHistogram::add(std::int64_t ns) noexcept {
  if (ns < 0) {
    ++negatives_;
    ns = 0;
  }
  const std::int64_t i = ns / bin_width_;
  ++counts_[static_cast<std::size_t>(i < kBins ? i : kBins)];
  if (count_ == 0 || ns < min_) min_ = ns;
  if (count_ == 0 || ns > max_) max_ = ns;
  sum_ += ns;
  ++count_;
}

void CycleHistogram::reset() noexcept {
  counts_.fill(0);
  count_ = 0;
  negatives_ = 0;
  min_ = 0;
  max_ = 0;
  sum_ = 0;
}

std::uint64_t CycleHistogram::bin(int i) const noexcept {
  return (i >= 0 && i <= kBins) ? counts_[static_cast<std::size_t>(i)] : 0;
}

double CycleHistogram::mean_ns() const noexcept {
  return count_ ? static_cast<double>(sum_) / static_cast<double>(count_) : 0.0;
}

std::int64_t CycleHistogram::percentile_ns(double q) const noexcept {
  if (count_ == 0) return 0;
  if (!(q > 0.0)) return min_;  // also NaN
  if (q >= 1.0) return max_;
  // Rank of the sample (1-based). The small epsilon keeps q * count exact-integer products
  // (0.999 * 1000) from rounding up to the next rank.
  const double n = static_cast<double>(count_);
  std::uint64_t rank = static_cast<std::uint64_t>(std::ceil(q * n - 1e-6));
  if (rank < 1) rank = 1;
  if (rank > count_) rank = count_;
  std::uint64_t cumulative = 0;
  for (int i = 0; i < kBins; ++i) {
    cumulative += counts_[static_cast<std::size_t>(i)];
    if (cumulative >= rank) {
      const std::int64_t upper = (static_cast<std::int64_t>(i) + 1) * bin_width_;
      return upper < max_ ? upper : max_;
    }
  }
  return max_;  // in the overflow bin: the only value known there is the maximum
}

void CycleStats::record(std::int64_t latency_ns, std::int64_t compute_ns, bool overrun,
                        std::uint64_t skipped) noexcept {
  latency_.add(latency_ns);
  compute_.add(compute_ns);
  skipped_ += skipped;
  if (overrun) {
    ++overruns_;
    ++streak_;
    if (streak_ > longest_streak_) longest_streak_ = streak_;
  } else {
    streak_ = 0;
  }
}

void CycleStats::reset() noexcept {
  latency_.reset();
  compute_.reset();
  overruns_ = 0;
  skipped_ = 0;
  streak_ = 0;
  longest_streak_ = 0;
}

}  // namespace coweld::fw
