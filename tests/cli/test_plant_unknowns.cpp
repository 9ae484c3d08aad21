// The plant's unknowns by name (host/sim/plant_unknowns.hpp): parsing with errors that name the
// bad item, and a cell without them that changes exactly those settings and nothing else.
#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "host/sim/error_breakdown.hpp"
#include "host/sim/plant_unknowns.hpp"
#include "support/shell_run.hpp"

#include <gtest/gtest.h>

#include <string>

namespace coweld::sim {
namespace {

TEST(PlantUnknowns, NamesRoundTrip) {
  for (const PlantUnknown u : all_plant_unknowns()) EXPECT_EQ(parse_plant_unknown(to_string(u)), u);
  EXPECT_EQ(all_plant_unknowns().size(), 6u);
}

TEST(PlantUnknowns, ListsParseAndRefuseWithTheItem) {
  EXPECT_EQ(parse_plant_unknowns("noise,base-rotation"),
            (std::vector<PlantUnknown>{PlantUnknown::kSensorNoise, PlantUnknown::kBaseRotation}));
  EXPECT_EQ(parse_plant_unknowns("noise,noise"), std::vector<PlantUnknown>{PlantUnknown::kSensorNoise});
  EXPECT_EQ(parse_plant_unknowns("all"), all_plant_unknowns());
  EXPECT_EQ(describe(parse_plant_unknowns("bias,disturbance")), "bias+disturbance");
  EXPECT_EQ(describe({}), "nothing");
  try {
    parse_plant_unknowns("noise,gravity");
    FAIL() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'gravity'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("base-rotation"), std::string::npos) << e.what();  // what it accepts
  }
  EXPECT_THROW(parse_plant_unknowns("noise,"), std::invalid_argument);
  EXPECT_THROW(parse_plant_unknowns(""), std::invalid_argument);
}

TEST(PlantUnknowns, WithoutChangesOnlyWhatItNames) {
  const CellModel paper = load_cell_file(resolve_cell_file("paper"));
  // The reference scenario has every unknown the plant knows (all_plant_unknowns()).
  EXPECT_EQ(present_unknowns(paper), all_plant_unknowns());
  ASSERT_EQ(paper.sim.base_errors.size(), 1u);
  const Pose e0 = paper.sim.base_errors[0].error;
  ASSERT_GT(e0.translation().norm(), 0.0);
  ASSERT_FALSE(e0.linear().isIdentity(0.0));

  const CellModel no_rot = without_unknowns(paper, {PlantUnknown::kBaseRotation});
  EXPECT_TRUE(no_rot.sim.base_errors[0].error.linear().isIdentity(0.0));
  EXPECT_EQ(no_rot.sim.base_errors[0].error.translation(), e0.translation());
  EXPECT_EQ(no_rot.sim.ft.noise, paper.sim.ft.noise);
  EXPECT_EQ(present_unknowns(no_rot).size(), 5u);

  const CellModel no_off = without_unknowns(paper, {PlantUnknown::kBaseOffset});
  EXPECT_TRUE(no_off.sim.base_errors[0].error.translation().isZero(0.0));
  EXPECT_EQ(no_off.sim.base_errors[0].error.linear(), e0.linear());

  const CellModel ideal = without_unknowns(paper, all_plant_unknowns());
  EXPECT_TRUE(present_unknowns(ideal).empty());
  EXPECT_TRUE(ideal.sim.ft.noise.isZero(0.0));
  EXPECT_TRUE(ideal.sim.ft.bias.isZero(0.0));
  EXPECT_EQ(ideal.sim.encoder_resolution, 0.0);
  EXPECT_TRUE(ideal.sim.disturbance.step_force.isZero(0.0));
  EXPECT_TRUE(ideal.sim.disturbance.wave_amplitude.isZero(0.0));
  // The controller's side and the plant's physics stay.
  EXPECT_EQ(ideal.control.B_I, paper.control.B_I);
  EXPECT_EQ(ideal.control.grasp_stiffness, paper.control.grasp_stiffness);
  EXPECT_EQ(ideal.sim.grasp.stiffness, paper.sim.grasp.stiffness);
  EXPECT_EQ(ideal.sim.ft.rate, paper.sim.ft.rate);
}

TEST(PlantUnknowns, CliRefusesABadNameBeforeReadingTheJob) {
  const std::string coweld = std::string(COWELD_BIN_DIR) + "/coweld";
  const auto r = test::sh(coweld + " sim /nonexistent.job --without noise,wind");
  EXPECT_EQ(r.exit_code, 2) << r.out;
  EXPECT_NE(r.out.find("--without"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("'wind'"), std::string::npos) << r.out;
  const auto b = test::sh(coweld + " sim /nonexistent.job --breakdown --controller adaptive");
  EXPECT_EQ(b.exit_code, 2) << b.out;
  EXPECT_NE(b.out.find("--breakdown"), std::string::npos) << b.out;
}

}  // namespace
}  // namespace coweld::sim
