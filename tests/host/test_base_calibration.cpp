// Relative base calibration from a closed chain (host/calib/base_calibration.hpp): exact on
// synthetic data built from the model C M_k = O_k G, refused when the object turns about one
// axis only, and on the simulated paper cell it finds the base error the plant hides from the
// controller (robot2: 2 mm and 0.2 deg) from nothing but what the controller measures.
#include "common/control/object_pose_estimate.hpp"
#include "host/calib/base_calibration.hpp"
#include "host/calib/chain_record.hpp"
#include "host/sim/sim_runner.hpp"
#include "support/paper_job.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <memory>
#include <random>

namespace coweld::calib {
namespace {

double angle(const Mat3& a, const Mat3& b) { return log_so3(a * b.transpose()).norm(); }

const Vec6 kStiffness = (Vec6() << 5e3, 6e3, 4e3, 50, 40, 60).finished();

// A weld-like object motion: a turn about z with a tilt that changes along it.
Pose object_at(double s) {
  return make_pose(rot_z(2.0 * kPi * s) * rot_x(0.6 * std::sin(2.0 * kPi * s)), Vec3(0.7 + 0.05 * s, -0.9, 0.7));
}

std::vector<ChainSample> synthetic(const Pose& c, const Pose& g, const Pose& grip_ref, bool one_axis, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<ChainSample> out;
  for (int k = 0; k < 400; ++k) {
    const double s = k / 400.0;
    const Pose o = one_axis ? make_pose(rot_z(2.0 * kPi * s), Vec3(0.7, -0.9, 0.7)) : object_at(s);
    ChainSample cs;
    cs.wrench_reference << 15 * u(rng), 3 * u(rng), 3 * u(rng), 0.2 * u(rng), 0.2 * u(rng), 0.2 * u(rng);
    cs.wrench_other << 15 * u(rng), 3 * u(rng), 3 * u(rng), 0.2 * u(rng), 0.2 * u(rng), 0.2 * u(rng);
    // T_w_grip = T_w_tcp * D, so the loaded TCP is the grip times D^-1.
    cs.tcp_reference = o * grip_ref * grasp_deflection(cs.wrench_reference, kStiffness).inverse();
    const Pose m = c.inverse() * o * g;  // the other grip as its (wrong) base says
    cs.tcp_other = m * grasp_deflection(cs.wrench_other, kStiffness).inverse();
    out.push_back(cs);
  }
  return out;
}

TEST(BaseCalibration, ExactOnTheModel) {
  std::mt19937 rng(3);
  const Pose base = make_pose(rot_z(0.3), Vec3(0.0, -1.5, 0.1));
  const Pose e = make_pose(rpy(0.004, -0.002, 0.0035), Vec3(0.002, -0.001, 0.0015));
  const Pose c = base * e * base.inverse();
  const Pose g = make_pose(rpy(0.3, 1.2, -0.4), Vec3(-0.2, 0.01, 0.03));
  const Pose grip_ref = make_pose(rpy(0.0, -1.5, 0.2), Vec3(0.25, 0.0, 0.0));
  const auto samples = synthetic(c, g, grip_ref, false, rng);
  const BaseCalibration cal = calibrate_base(samples, kStiffness, grip_ref, base);
  EXPECT_LT(angle(cal.world_correction.linear(), c.linear()), 1e-10);
  EXPECT_LT((cal.world_correction.translation() - c.translation()).norm(), 1e-10);
  EXPECT_LT(angle(cal.base_error.linear(), e.linear()), 1e-10);
  EXPECT_LT((cal.base_error.translation() - e.translation()).norm(), 1e-10);
  EXPECT_LT(angle(cal.grip_in_object.linear(), g.linear()), 1e-10);
  EXPECT_LT((cal.grip_in_object.translation() - g.translation()).norm(), 1e-10);
  EXPECT_LT(cal.rotation_residual_rms, 1e-10);
  EXPECT_LT(cal.translation_residual_rms, 1e-10);
  EXPECT_EQ(cal.samples, 400u);
  EXPECT_GT(cal.excitation[1], kMinRotationExcitation);
  // Ignoring the deflections (zero stiffness is refused; a huge one means none) is wrong by
  // the wrench over the stiffness.
  const BaseCalibration rigid = calibrate_base(samples, Vec6::Constant(1e12), grip_ref, base);
  EXPECT_GT((rigid.base_error.translation() - e.translation()).norm(), 1e-4);
}

TEST(BaseCalibration, RefusesATurnAboutOneAxis) {
  std::mt19937 rng(4);
  const Pose grip_ref = make_pose(rpy(0.0, -1.5, 0.2), Vec3(0.25, 0.0, 0.0));
  const auto samples = synthetic(make_pose(rot_x(0.003), Vec3::Zero()), Pose::Identity(), grip_ref, true, rng);
  try {
    calibrate_base(samples, kStiffness, grip_ref, Pose::Identity());
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("second direction"), std::string::npos) << e.what();
  }
  EXPECT_THROW(calibrate_base(std::span(samples).first(5), kStiffness, grip_ref, Pose::Identity()), std::invalid_argument);
  EXPECT_THROW(calibrate_base(samples, Vec6::Zero(), grip_ref, Pose::Identity()), std::invalid_argument);
}

// The paper scenario on the simulated cell: sensor noise, bias (tared), quantised encoders,
// the disturbance, and robot2's hidden base error; the calibration sees only the measured
// joints and wrenches, as a recorded run would give them.
class PaperRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    cell_ = &test::paper_cell();
    job_ = &test::paper_job();
    sim::SimOptions so;
    so.keep_series = true;
    run_ = std::make_unique<sim::SimResult>(sim::run_sim(*cell_, *job_, so));
  }
  static void TearDownTestSuite() { run_.reset(); }
  // Loaded and planned at the first test's set-up, not at start-up (listing the tests is quick).
  static inline const CellModel* cell_ = nullptr;
  static inline const Job* job_ = nullptr;
  static std::unique_ptr<sim::SimResult> run_;
};
std::unique_ptr<sim::SimResult> PaperRun::run_;

TEST_F(PaperRun, FindsTheSimulatedCellsHiddenBaseError) {
  const PipelineConfig cfg = sim::pipeline_config(*cell_, *job_, sim::Controller::kAdaptive);
  ASSERT_EQ(job_->robots[0].name, "robot1");
  ASSERT_EQ(job_->robots[1].name, "robot2");
  const auto records = chain_records(*run_);
  const auto samples = chain_samples(records, cfg, 0, 1);
  ASSERT_GT(samples.size(), 5000u);
  const BaseCalibration cal =
      calibrate_base(samples, job_->control.grasp_stiffness, cfg.robots[0].grip_in_object, cfg.robots[1].base);
  ASSERT_EQ(cell_->sim.base_errors.size(), 1u);
  const Pose truth = cell_->sim.base_errors[0].error;
  const double rot_err = angle(cal.base_error.linear(), truth.linear());
  const double pos_err = (cal.base_error.translation() - truth.translation()).norm();
  std::printf("robot2 base error: found [%.3f %.3f %.3f] mm, rot %.4f deg; true [%.3f %.3f %.3f] mm, %.4f deg; "
              "left %.4f deg, %.3f mm; excitation %.1f / %.1f deg; residuals %.4f deg, %.3f mm\n",
              1e3 * cal.base_error.translation().x(), 1e3 * cal.base_error.translation().y(),
              1e3 * cal.base_error.translation().z(), rad2deg(log_so3(cal.base_error.linear()).norm()),
              1e3 * truth.translation().x(), 1e3 * truth.translation().y(), 1e3 * truth.translation().z(),
              rad2deg(log_so3(truth.linear()).norm()), rad2deg(rot_err), 1e3 * pos_err, rad2deg(cal.excitation[0]),
              rad2deg(cal.excitation[1]), rad2deg(cal.rotation_residual_rms), 1e3 * cal.translation_residual_rms);
  EXPECT_LT(rot_err, 0.2 * log_so3(truth.linear()).norm());  // at least 5x better than not calibrating
  EXPECT_LT(pos_err, 0.2 * truth.translation().norm());
  // Samples start once the grasp has settled and stop when the chain opens.
  const auto all = chain_samples(records, cfg, 0, 1, 0.0);
  EXPECT_GT(all.size(), samples.size());
  EXPECT_THROW(chain_samples(records, cfg, 0, 0), std::invalid_argument);
  EXPECT_THROW(chain_samples(records, cfg, 0, 7), std::invalid_argument);
}

// The recorded telemetry carries the same numbers: rows in the job's robot order, the tared
// TCP-frame wrench, the closed-chain flag and the job time.
TEST_F(PaperRun, RecordsFromTheLinksTelemetryMatchTheSimulatorsOwn) {
  link::RunLog log;
  for (const auto& s : run_->series) {
    coweld_lcm::telemetry_t m{};
    m.job_time = s.t;
    m.closed_chain = s.closed_chain ? 1 : 0;
    m.robot_count = static_cast<std::int8_t>(s.q_measured.size());
    for (std::size_t r = 0; r < s.q_measured.size(); ++r) {
      std::vector<double> q(6), w(6);
      for (int j = 0; j < 6; ++j) {
        q[static_cast<std::size_t>(j)] = s.q_measured[r][j];
        w[static_cast<std::size_t>(j)] = s.wrench_measured[r][j];
      }
      m.q.push_back(q);
      m.wrench.push_back(w);
    }
    log.telemetry.push_back(m);
  }
  const auto from_log = chain_records(log);
  const auto from_sim = chain_records(*run_);
  ASSERT_EQ(from_log.size(), from_sim.size());
  for (std::size_t k = 0; k < from_log.size(); k += 97) {
    EXPECT_EQ(from_log[k].t, from_sim[k].t);
    EXPECT_EQ(from_log[k].closed_chain, from_sim[k].closed_chain);
    ASSERT_EQ(from_log[k].q.size(), 3u);
    for (std::size_t r = 0; r < 3; ++r) {
      EXPECT_EQ(from_log[k].q[r], from_sim[k].q[r]);
      EXPECT_EQ(from_log[k].wrench[r], from_sim[k].wrench[r]);
    }
  }
}

}  // namespace
}  // namespace coweld::calib
