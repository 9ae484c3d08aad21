// Saddle seam geometry against closed forms, finite differences and second quadratures.
#include "host/plan/seam.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <stdexcept>

namespace coweld {
namespace {

constexpr double kR = 0.051;   // paper: lower pipe Ra
constexpr double kr = 0.0445;  // paper: upper pipe Rb

std::vector<double> thetas() {
  std::vector<double> t;
  for (int k = 0; k < 97; ++k) t.push_back(-0.3 + 2.0 * kPi * k / 96.0 * 1.07);
  return t;
}

TEST(Seam, RejectsBadRadii) {
  EXPECT_THROW(Seam(0.05, 0.06), std::invalid_argument);
  EXPECT_THROW(Seam(0.05, 0.0), std::invalid_argument);
  EXPECT_THROW(Seam(0.05, -0.01), std::invalid_argument);
  EXPECT_THROW(Seam(std::nan(""), 0.01), std::invalid_argument);
  EXPECT_NO_THROW(Seam(0.05, 0.05));
}

TEST(Seam, PointLiesOnBothCylinders) {
  const Seam s(kR, kr);
  for (double th : thetas()) {
    const Vec3 c = s.point(th);
    EXPECT_NEAR(c.x() * c.x() + c.y() * c.y(), kr * kr, 1e-16);  // upper pipe, axis z_o
    EXPECT_NEAR(c.y() * c.y() + c.z() * c.z(), kR * kR, 1e-16);  // lower pipe, axis x_o
    EXPECT_GT(c.z(), 0.0);
  }
}

TEST(Seam, NormalsAreUnitCylinderGradients) {
  const Seam s(kR, kr);
  for (double th : thetas()) {
    const Vec3 c = s.point(th);
    EXPECT_NEAR(s.normal_upper(th).norm(), 1.0, 1e-15);
    EXPECT_NEAR(s.normal_lower(th).norm(), 1.0, 1e-15);
    // Gradients of x^2 + y^2 and y^2 + z^2 at C.
    EXPECT_LT((s.normal_upper(th) - Vec3(c.x(), c.y(), 0.0).normalized()).norm(), 1e-15);
    EXPECT_LT((s.normal_lower(th) - Vec3(0.0, c.y(), c.z()).normalized()).norm(), 1e-15);
  }
}

TEST(Seam, BisectorNormAndEq4Alpha) {
  for (double r : {kr, 0.01, 0.05}) {
    const Seam s(kR, r);
    for (double th : thetas()) {
      const Vec3 b = s.bisector(th);
      const double sn = std::sin(th);
      EXPECT_NEAR(b.norm(), std::sqrt(2.0 + 2.0 * (r / kR) * sn * sn), 1e-14);
      EXPECT_NEAR(std::cos(s.eq4_alpha(th)), b.z() / b.norm(), 1e-14);
      // Eq. 4 is the angle between b and z_o (computed without acos).
      EXPECT_NEAR(s.eq4_alpha(th), std::atan2(b.cross(Vec3::UnitZ()).norm(), b.z()), 1e-12);
      EXPECT_NEAR(s.unit_bisector(th).norm(), 1.0, 1e-15);
    }
  }
  const Seam s(kR, kr);
  EXPECT_NEAR(s.eq4_alpha(0.0), kPi / 4.0, 1e-15);  // b = (1, 0, 1) at theta = 0
}

TEST(Seam, TangentOrthogonalToNormalsAndMatchesPrintedForm) {
  const Seam s(kR, kr);
  for (double th : thetas()) {
    const Vec3 t = s.tangent(th);
    EXPECT_LT(std::abs(t.dot(s.normal_upper(th))), 1e-16);
    EXPECT_LT(std::abs(t.dot(s.normal_lower(th))), 1e-16);
    EXPECT_LT(std::abs(t.dot(s.bisector(th))), 1e-16);
    const double sn = std::sin(th);
    const double cs = std::cos(th);
    const Vec3 printed(-kr * sn, kr * cs, -kr * kr * sn * cs / std::sqrt(kR * kR - kr * kr * sn * sn));
    EXPECT_LT((t - printed).norm(), 1e-17);
    EXPECT_NEAR(s.speed(th), t.norm(), 1e-16);
    EXPECT_NEAR(s.unit_tangent(th).norm(), 1.0, 1e-15);
  }
}

TEST(Seam, DerivativesMatchFiniteDifferences) {
  for (double r : {kr, 0.02}) {
    const Seam s(kR, r);
    const double h = 1e-5;
    for (double th : thetas()) {
      const SeamJet j = s.jet(th);
      const SeamJet jp = s.jet(th + h);
      const SeamJet jm = s.jet(th - h);
      const Vec3 fd1 = (s.point(th + h) - s.point(th - h)) / (2.0 * h);
      // Central differences: truncation ~h^2/6 |next derivative|, rounding ~1e-16 r / h.
      EXPECT_LT((j.d1 - fd1).norm(), 1e-9 * r) << th;
      EXPECT_LT((j.d2 - (jp.d1 - jm.d1) / (2.0 * h)).norm(), 1e-9 * r) << th;
      EXPECT_LT((j.d3 - (jp.d2 - jm.d2) / (2.0 * h)).norm(), 1e-8 * r) << th;
      EXPECT_LT((j.c - s.point(th)).norm(), 1e-17);
    }
  }
}

TEST(Seam, FrameJetIsRotationAndMatchesFiniteDifferences) {
  const Seam s(kR, kr);
  const double h = 1e-5;
  for (double th : thetas()) {
    const SeamFrameJet f = s.frame_jet(th);
    EXPECT_LT((f.f.transpose() * f.f - Mat3::Identity()).norm(), 1e-14);
    EXPECT_NEAR(f.f.determinant(), 1.0, 1e-14);
    EXPECT_LT((f.f.col(0) - s.unit_tangent(th)).norm(), 1e-15);
    EXPECT_LT((f.f.col(2) - s.unit_bisector(th)).norm(), 1e-15);
    EXPECT_LT((f.f.col(1) - s.unit_bisector(th).cross(s.unit_tangent(th))).norm(), 1e-15);
    const SeamFrameJet fp = s.frame_jet(th + h);
    const SeamFrameJet fm = s.frame_jet(th - h);
    EXPECT_LT((f.df - (fp.f - fm.f) / (2.0 * h)).norm(), 1e-8) << th;
    EXPECT_LT((f.ddf - (fp.df - fm.df) / (2.0 * h)).norm(), 1e-7) << th;
    EXPECT_LT((f.ddf - (fp.f - 2.0 * f.f + fm.f) / (h * h)).norm(), 1e-4) << th;
  }
}

// Composite Simpson with many panels: an independent (slow, simple) reference quadrature.
double simpson_length(const Seam& s, double a, double b, int n) {
  const double h = (b - a) / n;
  double sum = s.speed(a) + s.speed(b);
  for (int k = 1; k < n; ++k) sum += (k % 2 ? 4.0 : 2.0) * s.speed(a + k * h);
  return sum * h / 3.0;
}

TEST(Seam, ArcLengthMatchesIndependentQuadratures) {
  const Seam s(kR, kr);
  // Trapezoid over a full period is spectrally accurate for a smooth periodic integrand.
  const int n = 4096;
  double trap = 0.0;
  for (int k = 0; k < n; ++k) trap += s.speed(2.0 * kPi * k / n);
  trap *= 2.0 * kPi / n;
  EXPECT_NEAR(s.turn_length(), trap, 1e-14 * trap);
  EXPECT_NEAR(s.arc_length(0.0, 2.0 * kPi), trap, 1e-14 * trap);
  EXPECT_NEAR(s.arc_length(0.3, 2.1), simpson_length(s, 0.3, 2.1, 20000), 1e-13);
  EXPECT_NEAR(s.arc_length(-1.0, 0.4), simpson_length(s, -1.0, 0.4, 20000), 1e-13);
  // Additivity, sign and whole turns.
  EXPECT_NEAR(s.arc_length(0.2, 1.1) + s.arc_length(1.1, 5.0), s.arc_length(0.2, 5.0), 1e-15);
  EXPECT_NEAR(s.arc_length(1.1, 0.2), -s.arc_length(0.2, 1.1), 1e-17);
  EXPECT_NEAR(s.arc_length(0.2, 0.2 + 4.0 * kPi + 1.0), 2.0 * trap + s.arc_length(0.2, 1.2), 4e-15);
  EXPECT_EQ(s.arc_length(0.7, 0.7), 0.0);
  // Paper workpiece: a bit longer than the upper pipe's circumference.
  EXPECT_GT(s.turn_length(), 2.0 * kPi * kr);
  EXPECT_LT(s.turn_length(), 2.0 * kPi * kr * 1.2);
}

TEST(Seam, ArcLengthLimits) {
  // r << R: nearly a circle of radius r; |C'|^2 = r^2 (1 + (r/R)^2 s^2 c^2 / (1 - (r/R)^2 s^2))
  // gives 2 pi r (1 + (r/R)^2 / 16 + O((r/R)^4)).
  for (double ratio : {1e-3, 1e-2, 5e-2}) {
    const double r = ratio * kR;
    const Seam s(kR, r);
    const double expected = 2.0 * kPi * r * (1.0 + ratio * ratio / 16.0);
    EXPECT_NEAR(s.turn_length(), expected, 2.0 * kPi * r * ratio * ratio * ratio * ratio);
  }
  // r = R: |C'| = R sqrt(1 + sin^2), length 4 sqrt(2) E(1/2) R with E(m = 1/2) = 1.3506438810476755.
  const Seam eq(kR, kR);
  const double e_half = 1.3506438810476755025;
  EXPECT_NEAR(eq.turn_length(), 4.0 * std::sqrt(2.0) * e_half * kR, 1e-13 * kR);
  EXPECT_NEAR(eq.arc_length(0.0, kPi / 2.0), std::sqrt(2.0) * e_half * kR, 1e-13 * kR);
  // r -> R from below: the sharp feature near pi/2 (width ~ sqrt(2 eps) rad) must be resolved
  // by the adaptive quadrature; the length tends to the r = R one like sqrt(eps).
  for (double eps : {1e-3, 1e-6}) {
    const Seam near(kR, kR * (1.0 - eps));
    const double ref = simpson_length(near, 0.0, 2.0 * kPi, 4000000);
    EXPECT_NEAR(near.turn_length(), ref, 1e-11 * ref) << eps;
    EXPECT_NEAR(near.turn_length(), eq.turn_length(), 4.0 * std::sqrt(eps) * kR) << eps;  // measured ~3.4
  }
}

TEST(Seam, InverseArcLength) {
  const Seam s(kR, kr);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  std::uniform_real_distribution<double> span(0.0, 15.0);
  for (int k = 0; k < 200; ++k) {
    const double a = u(rng);
    const double b = a + span(rng);
    const double len = s.arc_length(a, b);
    const double back = s.theta_at_arc_length(a, len);
    EXPECT_NEAR(back, b, 1e-12) << a << " " << b;
    EXPECT_NEAR(s.arc_length(a, back), len, 4e-15 * (1.0 + len));
  }
  EXPECT_EQ(s.theta_at_arc_length(0.4, 0.0), 0.4);
  EXPECT_EQ(s.theta_at_arc_length(0.4, -1.0), 0.4);
  EXPECT_NEAR(s.theta_at_arc_length(0.4, s.turn_length()), 0.4 + 2.0 * kPi, 1e-12);
}

}  // namespace
}  // namespace coweld
