#pragma once
// `coweld sim --breakdown`: what limits a cell's accuracy. Runs constant impedance and the
// adaptive law on the plant as it is, then with each of its unknowns taken away in turn, then
// with all of them away, and keeps the figures of each run.
//
// Read it like this: an unknown whose removal lowers both controllers' error alike limits the
// plant (sensor, calibration); the error left when everything is removed is the law's own
// (the lag of constant impedance, B v and B r / k (impedance.hpp), that the adaptive term
// integrates away). The paper's ordering constant > adaptive shows where that part is not drowned.

#include "common/model/cell_model.hpp"
#include "common/job/job.hpp"
#include "host/sim/plant_unknowns.hpp"
#include "host/sim/sim_runner.hpp"

#include <vector>

namespace coweld::sim {

struct BreakdownRow {
  std::vector<PlantUnknown> removed;  // taken away from the plant for this row
  bool ideal = false;                 // every unknown the plant had is taken away
  SimMetrics constant;
  SimMetrics adaptive;
};

/// The unknowns the cell's plant actually has (nonzero noise, bias, base offsets, base
/// rotations, disturbance, encoder resolution).
std::vector<PlantUnknown> present_unknowns(const CellModel& cell);

/// Rows: `removed` (the baseline), then `removed` plus each other present unknown alone, then
/// every unknown removed (when that differs from the rows before). Runs on up to `threads`
/// threads (0: the machine's cores); every run is deterministic, so the rows do not depend on
/// it. options.controller is ignored; options.keep_series is forced off.
std::vector<BreakdownRow> error_breakdown(const CellModel& cell, const Job& job, const SimOptions& options,
                                          const std::vector<PlantUnknown>& removed, unsigned threads = 0);

}  // namespace coweld::sim
