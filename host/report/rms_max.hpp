#pragma once
// Running RMS and maximum of a non-negative quantity (force and pose error magnitudes in the
// reports of `coweld sim` and `coweld report`).
#include <algorithm>
#include <cmath>

namespace coweld::report {

struct RmsMax {
  double sum2 = 0.0;
  double max = 0.0;
  long n = 0;
  void add(double v) {
    sum2 += v * v;
    max = std::max(max, v);
    ++n;
  }
  double rms() const { return n > 0 ? std::sqrt(sum2 / static_cast<double>(n)) : 0.0; }
};

}  // namespace coweld::report
