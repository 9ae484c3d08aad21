// The bare-metal image's run (firmware/image/image_run.cpp with the data the build generated
// from data/controllers/paper-sim.yaml and the paper job), natively: the same code the ARM
// image links, with this process's allocation counter in place of the image's trap. Built
// twice: as test_rt_image (the run must reach the approach with no allocation after start-up)
// and as test_rt_image_inject_alloc, with one deliberate allocation in the cycle, which must
// be caught: the proof that the check can fail.

#include "firmware/image/image_cell.hpp"
#include "support/alloc_counter.hpp"

#include <gtest/gtest.h>

#include <optional>

namespace coweld::fw {
namespace {

std::optional<test::AllocCounter> g_counter;
void arm() { g_counter.emplace(); }
long allocations() { return g_counter ? g_counter->count() : 0; }

TEST(RtImage, RunsThePaperCellsApproachOnTheNullBoard) {
  const ImageResult r = run_image(300, ImageHooks{&arm, &allocations});
  g_counter.reset();
#ifdef COWELD_IMAGE_INJECT_ALLOC
  EXPECT_FALSE(r.ok);
  EXPECT_GT(r.allocations, 0) << "the injected allocation went unseen";
  EXPECT_STREQ(r.what, "an allocation in the cycle");
#else
  EXPECT_TRUE(r.ok) << r.what << " (state " << to_string(r.state) << ": " << r.fault << ")";
  EXPECT_EQ(r.allocations, 0);
  EXPECT_EQ(r.state, State::kApproach);
  EXPECT_GE(r.cycles, 300u);
  EXPECT_EQ(r.overruns, 0u);
#endif
}

}  // namespace
}  // namespace coweld::fw
