#pragma once
// `coweld demo`: the product end to end in one process. Plans the paper cell, starts the
// controller firmware on the simulated board (its RT thread and comms thread, as coweld-fw
// runs them), uploads the job signed with a fresh host key over LCM in acknowledged chunks,
// starts it, records every status and telemetry message into an LCM log file while the cell
// welds under adaptive force control, then reports from that log (metrics and plots) exactly
// as `coweld report LOG` would.
//
// Transport: udpm inside a private network namespace (link/private_netns.hpp) unless an
// LCM URL is given (a real network). memq:// cannot work here: it delivers only within one
// LCM instance, and host and controller each own theirs, as two programs would.

#include "host/link/job_uploader.hpp"
#include "host/link/run_report.hpp"

#include <filesystem>
#include <iosfwd>
#include <string>
#include <vector>

namespace coweld::demo {

struct DemoOptions {
  std::filesystem::path out = "coweld-demo";
  std::string cell = "paper";
  std::string job_file;           // set: run this job (its cell by name) instead of planning `cell`
  std::string controller_config;  // default: data/controllers/paper-sim.yaml
  std::string lcm_url;            // empty: udpm in a private network namespace
  double sim_speed = 10.0;        // simulated / wall time; 0 = as fast as possible
  std::uint32_t telemetry_decimation = 2;
  double timeout = 600.0;         // s of wall time for the whole run
};

struct DemoResult {
  link::UploadResult upload;
  link::RunMetrics metrics;
  std::vector<std::filesystem::path> files;
  std::filesystem::path log;
  double plan_seconds = 0.0;
  double run_seconds = 0.0;
  std::size_t job_bytes = 0;
  std::string lcm_url;
};

/// Throws std::runtime_error when a step fails (with the step and the reason).
DemoResult run_demo(const DemoOptions& options, std::ostream& progress);

}  // namespace coweld::demo
