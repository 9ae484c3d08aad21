#pragma once
// The paper cell's planned job as file bytes, planned once per test executable.
#include "common/cell_file.hpp"
#include "common/data_paths.hpp"
#include "common/job_format.hpp"
#include "host/plan/planner.hpp"

#include <cstdint>
#include <vector>

namespace coweld::test {

inline const std::vector<std::uint8_t>& paper_job_bytes() {
  static const std::vector<std::uint8_t> bytes = [] {
    const CellModel cell = load_cell_file(resolve_cell_file("paper"));
    plan::PlanReport rep;
    return encode_job(plan::plan_job(cell, plan::PlanOptions{}, rep));
  }();
  return bytes;
}

}  // namespace coweld::test
