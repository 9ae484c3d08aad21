#pragma once
// The paper cell, its planned job and the job's file bytes. The job is planned once per build,
// not per test process: tests/CMakeLists.txt runs `coweld plan paper --no-check` (the GA's
// placement without collision terms) into COWELD_PAPER_JOB before any test that needs it is
// built, and each test executable reads that file once.
#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "host/job/job_codec.hpp"

#include <cstdint>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <vector>

#ifndef COWELD_PAPER_JOB
#error "COWELD_PAPER_JOB (the job planned at build time) is defined by tests/CMakeLists.txt"
#endif

namespace coweld::test {

inline const CellModel& paper_cell() {
  static const CellModel cell = load_cell_file(resolve_cell_file("paper"));
  return cell;
}

inline const std::vector<std::uint8_t>& paper_job_bytes() {
  static const std::vector<std::uint8_t> bytes = [] {
    std::ifstream in(COWELD_PAPER_JOB, std::ios::binary);
    if (!in) throw std::runtime_error(std::string(COWELD_PAPER_JOB) + ": cannot read the build's paper job");
    return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }();
  return bytes;
}

inline const Job& paper_job() {
  static const Job job = decode_job(paper_job_bytes());
  return job;
}

}  // namespace coweld::test
