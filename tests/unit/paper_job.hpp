#pragma once
// The paper cell, its planned job (the GA's, without collision terms, as `coweld plan paper
// --no-check`) and the job's file bytes: loaded and planned once per test executable.
#include "common/cell_file.hpp"
#include "common/data_paths.hpp"
#include "common/job_format.hpp"
#include "host/plan/planner.hpp"

#include <cstdint>
#include <vector>

namespace coweld::test {

inline const CellModel& paper_cell() {
  static const CellModel cell = load_cell_file(resolve_cell_file("paper"));
  return cell;
}

inline const Job& paper_job() {
  static const Job job = [] {
    plan::PlanReport rep;
    return plan::plan_job(paper_cell(), plan::PlanOptions{}, rep);
  }();
  return job;
}

inline const std::vector<std::uint8_t>& paper_job_bytes() {
  static const std::vector<std::uint8_t> bytes = encode_job(paper_job());
  return bytes;
}

}  // namespace coweld::test
