#include "host/cli/calibrate_commands.hpp"

#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "host/job/job_codec.hpp"
#include "common/math/rpy_angles.hpp"
#include "host/calib/base_calibration.hpp"
#include "host/calib/chain_record.hpp"
#include "host/cli/cli_util.hpp"
#include "host/link/run_report.hpp"
#include "host/sim/sim_runner.hpp"

#include <iostream>
#include <memory>
#include <sstream>

namespace coweld::cli {
namespace {

struct CalibrateOpts {
  std::string log;
  std::string job;
  std::string cell;
  std::string robot;
  bool json = false;
};

std::string vec(const Vec3& v, double scale, int decimals) {
  return "[" + fixed(scale * v.x(), decimals) + ", " + fixed(scale * v.y(), decimals) + ", " + fixed(scale * v.z(), decimals) + "]";
}

nlohmann::json pose_json(const Pose& p) {
  const Vec3 a = rpy_angles(p.linear());
  return {{"position_m", {p.translation().x(), p.translation().y(), p.translation().z()}},
          {"rpy_deg", {rad2deg(a.x()), rad2deg(a.y()), rad2deg(a.z())}},
          {"angle_deg", rad2deg(log_so3(p.linear()).norm())}};
}

void run(const CalibrateOpts& o) {
  const Job job = read_job_file(o.job);
  const CellModel cell = load_cell_file(resolve_cell_file(o.cell.empty() ? job.header.cell_name : o.cell));
  if (job.control.grasp_stiffness.isZero(0.0)) {
    throw std::runtime_error(o.job + ": the job has no grasp stiffness (cell key control.grasp_stiffness, job format 2)");
  }
  const PipelineConfig cfg = sim::pipeline_config(cell, job, sim::Controller::kAdaptive);
  int reference = -1;
  std::vector<int> others;
  for (int i = 0; i < cfg.robot_count; ++i) {
    const PipelineRobot& r = cfg.robots[static_cast<std::size_t>(i)];
    if (!r.transfer) continue;
    if (r.transfer_index == 0) {
      reference = i;
    } else if (o.robot.empty() || job.robots[static_cast<std::size_t>(i)].name == o.robot) {
      others.push_back(i);
    }
  }
  if (reference < 0) throw std::runtime_error(o.job + ": the job has no transfer robot");
  if (others.empty()) {
    throw UsageError(o.robot.empty() ? "the job has one transfer robot: nothing to calibrate against it"
                                     : "--robot " + o.robot + ": not a transfer robot of the job other than the reference " +
                                           job.robots[static_cast<std::size_t>(reference)].name);
  }
  const link::RunLog log = link::read_run_log(o.log);
  if (log.telemetry.empty()) throw std::runtime_error(o.log + ": no telemetry in the log");
  const std::vector<calib::ChainRecord> records = calib::chain_records(log);
  const std::string ref_name = job.robots[static_cast<std::size_t>(reference)].name;
  nlohmann::json out = nlohmann::json::array();
  std::ostringstream text;
  for (const int other : others) {
    const std::string name = job.robots[static_cast<std::size_t>(other)].name;
    const PipelineRobot& pr = cfg.robots[static_cast<std::size_t>(other)];
    const auto samples = calib::chain_samples(records, cfg, reference, other);
    calib::BaseCalibration cal;
    try {
      cal = calib::calibrate_base(samples, job.control.grasp_stiffness, cfg.robots[static_cast<std::size_t>(reference)].grip_in_object,
                                  pr.base);
    } catch (const std::invalid_argument& e) {
      throw std::runtime_error(o.log + ": " + name + ": " + e.what());
    }
    const Pose corrected = pr.base * cal.base_error;
    if (o.json) {
      out.push_back({{"robot", name},
                     {"reference", ref_name},
                     {"samples", cal.samples},
                     {"pairs", cal.pairs},
                     {"excitation_deg", {rad2deg(cal.excitation[0]), rad2deg(cal.excitation[1]), rad2deg(cal.excitation[2])}},
                     {"rotation_residual_rms_deg", rad2deg(cal.rotation_residual_rms)},
                     {"translation_residual_rms_m", cal.translation_residual_rms},
                     {"base_error", pose_json(cal.base_error)},
                     {"base_in_cell", pose_json(pr.base)},
                     {"base_calibrated", pose_json(corrected)}});
      continue;
    }
    const Vec3 e_rpy = rpy_angles(cal.base_error.linear());
    const Vec3 c_rpy = rpy_angles(corrected.linear());
    text << name << " against " << ref_name << " (its base is the world): " << cal.samples << " closed-chain samples, "
         << cal.pairs << " pairs\n"
         << "  object turned (RMS of the pairs' rotation, by direction): " << vec(cal.excitation, 180.0 / kPi, 1)
         << " deg (need " << fixed(rad2deg(calib::kMinRotationExcitation), 1) << " about two)\n"
         << "  residuals: rotation " << fixed(rad2deg(cal.rotation_residual_rms), 4) << " deg, position "
         << fixed(cal.translation_residual_rms * 1e3, 3) << " mm RMS\n"
         << "  base error (real base = base * E): position " << vec(cal.base_error.translation(), 1e3, 3)
         << " mm, rpy " << vec(e_rpy, 180.0 / kPi, 4) << " deg (" << fixed(rad2deg(log_so3(cal.base_error.linear()).norm()), 4)
         << " deg)\n"
         << "  calibrated base for the cell file: base: {position: " << vec(corrected.translation(), 1.0, 6)
         << ", rpy_deg: " << vec(c_rpy, 180.0 / kPi, 5) << "}\n";
  }
  if (o.json) {
    std::cout << nlohmann::json{{"calibrations", out}}.dump() << "\n";
  } else {
    std::cout << text.str();
  }
}

}  // namespace

void add_calibrate_commands(CLI::App& app) {
  auto o = std::make_shared<CalibrateOpts>();
  CLI::App* c = app.add_subcommand(
      "calibrate", "Base error of each transfer robot against the first, from a recorded closed-chain run (LCM log)");
  c->add_option("log", o->log, "LCM log of a run (coweld log record, coweld demo's run.lcmlog)")->required();
  c->add_option("--job", o->job, "The job that ran (robot order, grips, grasp stiffness)")->required();
  c->add_option("--cell", o->cell, "Cell (default: the job's cell by name)");
  c->add_option("--robot", o->robot, "Only this transfer robot");
  c->add_flag("--json", o->json, "Print the result as JSON");
  c->callback([o] { run(*o); });
}

}  // namespace coweld::cli
