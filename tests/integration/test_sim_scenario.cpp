// End to end on the paper scenario: plan the paper cell, run the job closed-loop on the
// simulated cell with each controller on the same disturbances, compare (paper Section 5.2).
#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "host/plan/planner.hpp"
#include "host/sim/error_breakdown.hpp"
#include "host/sim/sim_runner.hpp"
#include "support/paper_job.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

namespace coweld::sim {
namespace {

class PaperScenario : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    cell_ = &test::paper_cell();
    job_ = &test::paper_job();
  }
  static SimMetrics run(Controller c) {
    SimOptions o;
    o.controller = c;
    const SimMetrics m = run_sim(*cell_, *job_, o).metrics;
    std::printf("%-8s internal rms %.3f / %.3f N, max %.3f N; external rms %.3f N; object dev max %.2f mm; torch max %.3f mm; %.0fx real time\n",
                to_string(c), m.internal_rms[0], m.internal_rms[1], m.internal_max[0], m.external_rms,
                m.object_deviation_max * 1e3, m.torch_seam_error_max * 1e3, m.realtime_factor);
    return m;
  }
  // Loaded and planned at the first test's set-up, not at start-up (listing the tests is quick).
  static inline const CellModel* cell_ = nullptr;
  static inline const Job* job_ = nullptr;
};

TEST_F(PaperScenario, ForceControlBeatsPositionControlByFar) {
  const SimMetrics none = run(Controller::kNone);
  const SimMetrics constant = run(Controller::kConstant);
  const SimMetrics adaptive = run(Controller::kAdaptive);
  for (std::size_t a = 0; a < 2; ++a) {
    // Without force control the 15 N internal force is simply missing, plus what the
    // calibration error of robot2 adds.
    EXPECT_GT(none.internal_rms[a], 10.0);
    EXPECT_GT(none.internal_rms[a], 10.0 * adaptive.internal_rms[a]);
    EXPECT_GT(none.internal_rms[a], 10.0 * constant.internal_rms[a]);
    EXPECT_LE(adaptive.internal_rms[a], 0.5);  // 3 % of the 15 N target
    // Where adaptive must win: the grasp ramp (15 N/s), where damping-only
    // constant impedance lags by about B_I r / k = 90 * 15 / 5000 = 0.27 N.
    EXPECT_NEAR(constant.internal_ramp_rms[a], 90.0 * 15.0 / 5000.0, 0.1);
    EXPECT_GT(constant.internal_ramp_rms[a], 1.5 * adaptive.internal_ramp_rms[a]);
  }
  EXPECT_EQ(adaptive.ik_failures, 0);
}

TEST_F(PaperScenario, DeterministicForASeed) {
  SimOptions o;
  o.controller = Controller::kAdaptive;
  o.seed = 5;
  const SimMetrics a = run_sim(*cell_, *job_, o).metrics;
  const SimMetrics b = run_sim(*cell_, *job_, o).metrics;
  EXPECT_EQ(a.internal_rms, b.internal_rms);
  EXPECT_EQ(a.torch_seam_error_max, b.torch_seam_error_max);
  o.seed = 6;
  const SimMetrics c = run_sim(*cell_, *job_, o).metrics;
  EXPECT_NE(a.internal_rms, c.internal_rms);  // the noise is seeded
}

// What limits the weld window (host/sim/error_breakdown.hpp). Over the weld the paper
// scenario's deviations move slowly (constant impedance's lag B_I v is ~0.02-0.03 N), below
// the floor every force law shares: sensor noise through the same loop bandwidth (~0.05 N),
// and robot2's 0.2 deg base rotation, which turns its 15 N reading into a wrong world frame.
// With the plant's unknowns taken away the law's own error shows, and adaptive must win it.
TEST_F(PaperScenario, BreakdownShowsTheLawWinningWhereThePlantLetsIt) {
  const std::vector<PlantUnknown> removed{PlantUnknown::kSensorBias, PlantUnknown::kBaseOffset,
                                          PlantUnknown::kDisturbance, PlantUnknown::kQuantisation};
  const std::vector<BreakdownRow> rows = error_breakdown(*cell_, *job_, SimOptions{}, removed, 2);
  ASSERT_EQ(rows.size(), 4u);  // baseline, + noise, + base-rotation, all
  EXPECT_EQ(rows[0].removed, removed);
  EXPECT_EQ(rows[1].removed.back(), PlantUnknown::kSensorNoise);
  EXPECT_EQ(rows[2].removed.back(), PlantUnknown::kBaseRotation);
  EXPECT_FALSE(rows[0].ideal);
  EXPECT_TRUE(rows[3].ideal);
  EXPECT_EQ(rows[3].removed.size(), 6u);
  for (const auto& r : rows) {
    std::printf("without %-70s constant %.4f adaptive %.4f N (ramp %.3f / %.3f N)\n", describe(r.removed).c_str(),
                r.constant.internal_rms[0], r.adaptive.internal_rms[0], r.constant.internal_ramp_rms[0],
                r.adaptive.internal_ramp_rms[0]);
    EXPECT_EQ(r.constant.controller, Controller::kConstant);
    EXPECT_EQ(r.adaptive.controller, Controller::kAdaptive);
  }
  // The rows are plain runs on the reduced cell (deterministic, whatever the threads).
  SimOptions o;
  o.controller = Controller::kAdaptive;
  const SimMetrics direct = run_sim(without_unknowns(*cell_, removed), *job_, o).metrics;
  EXPECT_EQ(direct.internal_rms, rows[0].adaptive.internal_rms);
  for (std::size_t a = 0; a < 2; ++a) {
    // Noise is a floor for both laws: without it both improve.
    EXPECT_LT(rows[1].constant.internal_rms[a], rows[0].constant.internal_rms[a]);
    EXPECT_LT(rows[1].adaptive.internal_rms[a], rows[0].adaptive.internal_rms[a]);
    // The ideal plant: the lag is all there is, and the adaptive term integrates it away.
    EXPECT_GT(rows[3].constant.internal_rms[a], 1.5 * rows[3].adaptive.internal_rms[a]);
    EXPECT_GT(rows[3].constant.internal_ramp_rms[a], 1.5 * rows[3].adaptive.internal_ramp_rms[a]);
  }
}

}  // namespace
}  // namespace coweld::sim

namespace coweld::sim {
namespace {

// The second reference case (paper-wave.yaml): the desired internal force varies while welding
// (15 N +- 5 N at 0.2 Hz). Constant impedance lags it by about B_I r / k; the adaptive term
// integrates that error away, so adaptive must come out ahead here (measured: 0.073 N vs
// 0.093 N RMS with the cell's seed; the static case is limited by the plant: see
// BreakdownShowsTheLawWinningWhereThePlantLetsIt).
TEST(PaperWaveScenario, AdaptiveTracksAVaryingInternalForceBetterThanConstant) {
  const CellModel cell = load_cell_file(resolve_cell_file("paper-wave"));
  plan::PlanReport rep;
  plan::PlanOptions po;
  po.position = Vec3(0.6822, -0.9996, 0.6480);  // the paper cell's GA result
  const Job job = plan::plan_job(cell, po, rep);
  SimOptions o;
  o.controller = Controller::kConstant;
  const SimMetrics constant = run_sim(cell, job, o).metrics;
  o.controller = Controller::kAdaptive;
  const SimMetrics adaptive = run_sim(cell, job, o).metrics;
  std::printf("wave case: constant %.4f N, adaptive %.4f N RMS\n", constant.internal_rms[0], adaptive.internal_rms[0]);
  for (std::size_t a = 0; a < 2; ++a) {
    EXPECT_LT(adaptive.internal_rms[a], constant.internal_rms[a]);
    EXPECT_LE(adaptive.internal_rms[a], 0.5);
  }
}

}  // namespace
}  // namespace coweld::sim
