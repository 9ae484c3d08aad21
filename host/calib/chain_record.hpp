#pragma once
// What a closed-chain calibration reads from a run: per controller cycle the measured joints
// and tared TCP-frame wrenches of every robot and whether the chain was closed, from a recorded
// run on a real or simulated controller (the link's telemetry) or from `coweld sim`'s series;
// and the samples base_calibration.hpp takes, once the grasp has settled.

#include "common/control/control_pipeline.hpp"
#include "host/calib/base_calibration.hpp"
#include "host/link/run_report.hpp"
#include "host/sim/sim_runner.hpp"

#include <span>
#include <vector>

namespace coweld::calib {

struct ChainRecord {
  double t = 0.0;  // s, job time
  bool closed_chain = false;
  std::vector<Joints> q;      // per robot (job order)
  std::vector<Vec6> wrench;   // per robot, TCP frame, what the robot applies to the object
};

/// From a recorded run's telemetry (rows in the job's robot order).
std::vector<ChainRecord> chain_records(const link::RunLog& log);

/// From `coweld sim`'s series (run with keep_series).
std::vector<ChainRecord> chain_records(const sim::SimResult& result);

/// Time after the chain closes before samples are used: the grasp ramp (1 s in the paper
/// scenario) and its transient.
inline constexpr double kCalibrationSettleTime = 1.5;  // s

/// The samples of robots `reference` and `other` (job indices) while the chain is closed and
/// has been for `settle` seconds, their TCPs from the controller's configuration (calibrated
/// bases, models with tools). Throws std::invalid_argument for a bad index or records with
/// fewer robots than the configuration.
std::vector<ChainSample> chain_samples(std::span<const ChainRecord> records, const PipelineConfig& config, int reference,
                                       int other, double settle = kCalibrationSettleTime);

}  // namespace coweld::calib
