#include "host/sim/error_breakdown.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>

namespace coweld::sim {

std::vector<PlantUnknown> present_unknowns(const CellModel& cell) {
  const SimSettings& s = cell.sim;
  std::vector<PlantUnknown> out;
  if (!s.ft.noise.isZero(0.0)) out.push_back(PlantUnknown::kSensorNoise);
  if (!s.ft.bias.isZero(0.0)) out.push_back(PlantUnknown::kSensorBias);
  const auto any_base = [&](auto pred) { return std::any_of(s.base_errors.begin(), s.base_errors.end(), pred); };
  if (any_base([](const BaseError& e) { return !e.error.translation().isZero(0.0); })) out.push_back(PlantUnknown::kBaseOffset);
  if (any_base([](const BaseError& e) { return !e.error.linear().isIdentity(0.0); })) out.push_back(PlantUnknown::kBaseRotation);
  const Disturbance& d = s.disturbance;
  if (!d.step_force.isZero(0.0) || !d.wave_amplitude.isZero(0.0)) out.push_back(PlantUnknown::kDisturbance);
  if (s.encoder_resolution > 0.0) out.push_back(PlantUnknown::kQuantisation);
  return out;
}

std::vector<BreakdownRow> error_breakdown(const CellModel& cell, const Job& job, const SimOptions& options,
                                          const std::vector<PlantUnknown>& removed, unsigned threads) {
  const auto has = [](const std::vector<PlantUnknown>& v, PlantUnknown u) { return std::find(v.begin(), v.end(), u) != v.end(); };
  std::vector<BreakdownRow> rows;
  const std::vector<PlantUnknown> present = present_unknowns(cell);
  const bool baseline_ideal =
      std::all_of(present.begin(), present.end(), [&](PlantUnknown u) { return has(removed, u); });
  rows.push_back({removed, baseline_ideal, {}, {}});
  std::vector<PlantUnknown> everything = removed;
  for (const PlantUnknown u : present) {
    if (has(removed, u)) continue;
    BreakdownRow r{removed, false, {}, {}};
    r.removed.push_back(u);
    rows.push_back(r);
    everything.push_back(u);
  }
  if (rows.size() == 2) rows.back().ideal = true;
  if (rows.size() > 2) rows.push_back({everything, true, {}, {}});

  // One task per (row, controller); each run owns its plant, pipeline and noise generator.
  const std::size_t tasks = 2 * rows.size();
  std::atomic<std::size_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  const auto work = [&] {
    for (std::size_t k = next++; k < tasks; k = next++) {
      try {
        BreakdownRow& row = rows[k / 2];
        SimOptions o = options;
        o.keep_series = false;
        o.controller = (k % 2 == 0) ? Controller::kConstant : Controller::kAdaptive;
        const SimMetrics m = run_sim(without_unknowns(cell, row.removed), job, o).metrics;
        (k % 2 == 0 ? row.constant : row.adaptive) = m;
      } catch (...) {
        const std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
      }
    }
  };
  unsigned n = threads != 0 ? threads : std::max(1u, std::thread::hardware_concurrency());
  n = static_cast<unsigned>(std::min<std::size_t>(n, tasks));
  std::vector<std::thread> pool;
  for (unsigned i = 1; i < n; ++i) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
  return rows;
}

}  // namespace coweld::sim
