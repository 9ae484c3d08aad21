#pragma once
// What was measured while a job ran, as `coweld view` shows it at the timeline's sample: a
// simulated run's report (`coweld sim --report DIR` writes DIR/series.csv, host/sim/sim_report.cpp)
// or a recorded run of the controller (run.lcmlog, host/link/run_report.hpp). Per transfer
// robot the internal force and its error; from a recording also every robot's measured
// joints. Points closer in time than `min_spacing` to the last one kept are dropped.
//
// Host side: throws std::runtime_error naming the file, and the line or event, of what is
// missing or wrong.

#include "common/job/job.hpp"

#include <array>
#include <filesystem>
#include <string>
#include <vector>

namespace coweld::view {

struct Trace {
  std::string source;  // the file read
  std::string kind;    // "sim report" or "run log"
  std::vector<double> t;  // s along the job
  /// Transfer robots with force series, by name; force[i][k], force_error[i][k] in N.
  std::vector<std::string> force_robots;
  /// Sim: |true internal force| (world); run log: |measured TCP force| (tared sensor).
  std::vector<std::vector<double>> force;
  /// |h_I - h_Id| (force part).
  std::vector<std::vector<double>> force_error;
  /// Run log only: measured joints joints[robot][k] of every job robot (empty for a sim report).
  std::vector<std::vector<std::array<double, 6>>> joints;
  std::string note;  // what the force columns are, for the page
};

/// DIR/series.csv of `coweld sim --report DIR`; its force columns are named after the transfer
/// robots (NAME_fint_x, ..., NAME_fint_err), which must be the job's.
Trace read_sim_report(const std::filesystem::path& dir, const Job& job, double min_spacing = 0.02);

/// A recorded run (COWELD_TELEMETRY events); its robot count must be the job's.
Trace read_run_log_trace(const std::filesystem::path& file, const Job& job, double min_spacing = 0.02);

}  // namespace coweld::view
