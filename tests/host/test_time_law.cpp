// Jerk-limited S-curve time law: bounds by finite differences, closed-form durations, exact
// end point, the short-path and low-acceleration cases, duration fitting and stretching.
#include "host/plan/time_law.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace coweld {
namespace {

// Dense numerical check of a curve against its limits, using only s(t) (finite differences)
// and the reported derivatives.
void check_curve(const SCurve& c, const SCurveLimits& lim) {
  const double t_end = c.duration();
  ASSERT_GT(t_end, 0.0);
  EXPECT_EQ(c.at(t_end).s, c.length());
  EXPECT_EQ(c.at(0.0).s, 0.0);
  EXPECT_EQ(c.at(t_end + 1.0).s, c.length());  // clamped
  for (double t : {0.0, t_end}) {
    EXPECT_NEAR(c.at(t).ds, 0.0, 1e-15);
    EXPECT_NEAR(c.at(t).dds, 0.0, 1e-12);
  }
  const int n = 20000;
  const double h = t_end / n;
  double max_v = 0.0;
  double max_a = 0.0;
  double max_j = 0.0;
  double prev_s = 0.0;
  for (int k = 1; k < n; ++k) {
    const double t = k * h;
    const PathState p = c.at(t);
    EXPECT_GE(p.s, prev_s - 1e-15);  // monotone
    prev_s = p.s;
    const double e = 1e-4 * h;  // small step for derivative checks of the reported state
    const PathState pp = c.at(t + e);
    const PathState pm = c.at(t - e);
    EXPECT_NEAR(p.ds, (pp.s - pm.s) / (2.0 * e), 1e-6 * lim.v_max + 1e-9);
    EXPECT_NEAR(p.dds, (pp.ds - pm.ds) / (2.0 * e), 1e-6 * lim.a_max);
    // Jerk purely from s(t): third central difference on the coarse grid.
    const double s_m2 = c.at(t - 2 * h).s, s_m1 = c.at(t - h).s, s_p1 = c.at(t + h).s, s_p2 = c.at(t + 2 * h).s;
    if (k >= 2 && k <= n - 2) {
      max_j = std::max(max_j, std::abs((s_p2 - 2.0 * s_p1 + 2.0 * s_m1 - s_m2) / (2.0 * h * h * h)));
    }
    max_v = std::max(max_v, std::abs((s_p1 - p.s) / h));
    max_a = std::max(max_a, std::abs((s_p1 - 2.0 * p.s + s_m1) / (h * h)));
    EXPECT_LE(std::abs(p.ds), lim.v_max * (1.0 + 1e-12));
    EXPECT_LE(std::abs(p.dds), lim.a_max * (1.0 + 1e-12));
    EXPECT_LE(std::abs(p.ddds), lim.j_max * (1.0 + 1e-12));
  }
  EXPECT_LE(max_v, lim.v_max * (1.0 + 1e-9));
  EXPECT_LE(max_a, lim.a_max * (1.0 + 1e-6));
  EXPECT_LE(max_j, lim.j_max * (1.0 + 1e-3));  // FD of a piecewise-cubic: bounded by j
  EXPECT_GT(max_j, 0.5 * lim.j_max);            // and the jerk is actually used
}

TEST(TimeLaw, Names) {
  EXPECT_EQ(parse_time_law("uniform-theta"), TimeLawKind::kUniformTheta);
  EXPECT_EQ(parse_time_law("constant-travel-speed"), TimeLawKind::kConstantTravelSpeed);
  EXPECT_EQ(to_string(TimeLawKind::kConstantTravelSpeed), "constant-travel-speed");
  EXPECT_THROW(parse_time_law("fast"), std::invalid_argument);
}

TEST(TimeLaw, RejectsBadInput) {
  EXPECT_THROW(SCurve(-1.0, {1, 1, 1}), std::invalid_argument);
  EXPECT_THROW(SCurve(1.0, {0, 1, 1}), std::invalid_argument);
  EXPECT_THROW(SCurve(1.0, {1, -1, 1}), std::invalid_argument);
  EXPECT_THROW(SCurve(1.0, {1, 1, std::nan("")}), std::invalid_argument);
  EXPECT_THROW(SCurve(std::nan(""), {1, 1, 1}), std::invalid_argument);
}

TEST(TimeLaw, ZeroLength) {
  const SCurve c(0.0, {1, 1, 1});
  EXPECT_EQ(c.duration(), 0.0);
  EXPECT_EQ(c.at(0.3).s, 0.0);
  EXPECT_EQ(c.at(0.3).ds, 0.0);
}

TEST(TimeLaw, FullProfileWeldTravel) {
  // 8 mm/s along a 0.3 m seam, 50 mm/s^2, 1 m/s^3: v and a both reached.
  const SCurveLimits lim{0.008, 0.05, 1.0};
  const SCurve c(0.3, lim);
  // T = L / v + v / a + a / j for the trapezoidal-acceleration profile.
  EXPECT_NEAR(c.duration(), 0.3 / 0.008 + 0.008 / 0.05 + 0.05 / 1.0, 1e-12);
  EXPECT_NEAR(c.peak_speed(), lim.v_max, 1e-15);
  EXPECT_NEAR(c.peak_accel(), lim.a_max, 1e-15);
  EXPECT_NEAR(c.at(0.02).s, 1.0 * 0.02 * 0.02 * 0.02 / 6.0, 1e-18);  // first phase j t^3 / 6
  EXPECT_NEAR(c.at(0.5 * c.duration()).s, 0.15, 1e-15);
  check_curve(c, lim);
}

TEST(TimeLaw, AccelerationNotReached) {
  // v j < a^2: triangular acceleration, peak accel sqrt(v j) < a_max.
  const SCurveLimits lim{0.01, 0.5, 1.0};
  const SCurve c(0.2, lim);
  EXPECT_NEAR(c.peak_speed(), 0.01, 1e-15);
  EXPECT_NEAR(c.peak_accel(), 0.1, 1e-15);
  EXPECT_NEAR(c.duration(), 0.2 / 0.01 + 2.0 * std::sqrt(0.01 / 1.0), 1e-12);
  check_curve(c, lim);
}

TEST(TimeLaw, ShortPathNeverReachesVmax) {
  // a reached, v not: v_p^2 / a + v_p a / j = L.
  {
    const SCurveLimits lim{1.0, 0.05, 1.0};
    const double len = 0.01;
    const SCurve c(len, lim);
    EXPECT_LT(c.peak_speed(), lim.v_max);
    const double vp = c.peak_speed();
    EXPECT_NEAR(vp * vp / lim.a_max + vp * lim.a_max / lim.j_max, len, 1e-15);
    EXPECT_NEAR(c.peak_accel(), lim.a_max, 1e-15);
    EXPECT_NEAR(c.at(0.5 * c.duration()).ds, vp, 1e-15);
    check_curve(c, lim);
  }
  // Neither a nor v reached: 2 v_p sqrt(v_p / j) = L.
  {
    const SCurveLimits lim{1.0, 0.5, 1.0};
    const double len = 1e-3;
    const SCurve c(len, lim);
    const double vp = c.peak_speed();
    EXPECT_LT(c.peak_accel(), lim.a_max);
    EXPECT_NEAR(2.0 * vp * std::sqrt(vp / lim.j_max), len, 1e-15);
    EXPECT_NEAR(c.duration(), 4.0 * std::sqrt(vp / lim.j_max), 1e-12);
    check_curve(c, lim);
  }
}

TEST(TimeLaw, UniformThetaFullTurnWithDuration) {
  // Paper: one turn in a given weld time (here 60 s), with smooth start and stop.
  const double len = 2.0 * 3.14159265358979323846;
  const SCurve c = SCurve::with_duration(len, 60.0, 0.2, 2.0);
  EXPECT_NEAR(c.duration(), 60.0, 1e-9);
  EXPECT_EQ(c.at(60.0).s, len);
  EXPECT_GT(c.peak_speed(), len / 60.0);
  check_curve(c, {c.peak_speed() * (1.0 + 1e-12), 0.2, 2.0});
  // Shorter than the limits allow.
  const SCurve fastest(len, {1e9, 0.2, 2.0});
  EXPECT_THROW(SCurve::with_duration(len, 0.9 * fastest.duration(), 0.2, 2.0), std::invalid_argument);
  EXPECT_NEAR(SCurve::with_duration(len, fastest.duration(), 0.2, 2.0).duration(), fastest.duration(), 1e-12);
}

TEST(TimeLaw, StretchOnlyShrinksRates) {
  const SCurveLimits lim{0.008, 0.05, 1.0};
  const SCurve c(0.3, lim);
  const double t_new = std::ceil(c.duration() / 0.005) * 0.005 + 0.5;
  const SCurve s = c.stretched(t_new);
  EXPECT_NEAR(s.duration(), t_new, 1e-12);
  EXPECT_EQ(s.at(t_new).s, 0.3);
  const double f = t_new / c.duration();
  EXPECT_NEAR(s.at(0.4 * t_new).s, c.at(0.4 * c.duration()).s, 1e-15);
  EXPECT_NEAR(s.at(0.4 * t_new).ds, c.at(0.4 * c.duration()).ds / f, 1e-15);
  EXPECT_NEAR(s.peak_speed(), lim.v_max / f, 1e-15);
  check_curve(s, lim);
  EXPECT_THROW(c.stretched(0.5 * c.duration()), std::invalid_argument);
}

}  // namespace
}  // namespace coweld
