// The desired internal force's scale over a job: ramps, the faded wave, zero outside.
#include "common/control/internal_force_profile.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace coweld {
namespace {

const InternalForceProfile kP{/*grasp*/ 1.0, /*release*/ 20.0, /*weld_start*/ 3.0, /*weld_end*/ 18.0,
                              /*ramp*/ 1.0, /*wave_fraction*/ 1.0 / 3.0, /*wave_frequency*/ 0.2};

TEST(InternalForceProfile, ZeroOutsideTheGrasp) {
  EXPECT_EQ(internal_force_scale(kP, 0.99), 0.0);
  EXPECT_EQ(internal_force_scale(kP, 20.0), 0.0);
  EXPECT_EQ(internal_force_scale(kP, 25.0), 0.0);
}

TEST(InternalForceProfile, LinearRampsUpAndDown) {
  EXPECT_NEAR(internal_force_scale(kP, 1.25), 0.25, 1e-12);
  EXPECT_NEAR(internal_force_scale(kP, 2.5), 1.0, 1e-12);
  EXPECT_NEAR(internal_force_scale(kP, 19.5), 0.5, 1e-12);
}

TEST(InternalForceProfile, WaveFullInsideFadedAtTheEnds) {
  // Inside the weld, one ramp time from both ends: 1 + (1/3) sin(2 pi 0.2 (t - 3)).
  const double t = 3.0 + 1.25 + 2.5;  // sin(2 pi 0.2 * 3.75) = sin(1.5 pi) = -1
  EXPECT_NEAR(internal_force_scale(kP, t), 1.0 - 1.0 / 3.0, 1e-12);
  // Continuous at the weld ends (no step in the desired force).
  for (const double te : {3.0, 18.0}) {
    EXPECT_NEAR(internal_force_scale(kP, te - 1e-6), internal_force_scale(kP, te + 1e-6), 1e-5);
  }
  // The largest step between 5 ms samples stays small everywhere.
  double worst = 0.0;
  for (double x = 0.0; x < 22.0; x += 0.005) {
    worst = std::max(worst, std::abs(internal_force_scale(kP, x + 0.005) - internal_force_scale(kP, x)));
  }
  EXPECT_LE(worst, 0.0051 + 1e-9);  // the ramps' own slope: 1 per second
}

}  // namespace
}  // namespace coweld
