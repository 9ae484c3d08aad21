// Adaptive variable impedance (Eq. 23-24, cancelled form) against closed forms, a 1-DOF
// spring loop, the discrete loop's eigenvalues, a fine-step reference, and an allocation
// counter around one full control-law cycle.
#include "common/control/impedance.hpp"

#include "support/alloc_counter.hpp"

#include <Eigen/Eigenvalues>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <random>
#include <vector>

namespace coweld {
namespace {

// ---- 1-DOF spring loop ----------------------------------------------------------------------
// A position-controlled robot at x = correction_offset (x_d = 0) pushes on a spring whose far
// end is at x_env(t): applied force h = k (x - x_env), force error F = h - h_d. Axis 0 only.
struct SpringLoop {
  double k = 5e3;
  std::function<double(double)> x_env;
  std::function<double(double)> h_d;
};

struct Trace {
  std::vector<double> t;
  std::vector<double> f;  // force error at t
  std::vector<double> e;
  std::vector<double> phi;
};

Trace simulate(const ImpedanceGains& g, const ImpedanceLimits& l, const SpringLoop& loop,
               double dt, double t_end, double sample_every) {
  Trace tr;
  ImpedanceState s;
  const long steps = std::lround(t_end / dt);
  const long every = std::max(1L, std::lround(sample_every / dt));
  for (long n = 0; n <= steps; ++n) {
    const double t = static_cast<double>(n) * dt;
    const double x = correction_offset(s)[0];
    const double f = loop.k * (x - loop.x_env(t)) - loop.h_d(t);
    if (n % every == 0) {
      tr.t.push_back(t);
      tr.f.push_back(f);
      tr.e.push_back(s.e[0]);
      tr.phi.push_back(s.phi[0]);
    }
    Vec6 err = Vec6::Zero();
    err[0] = f;
    s = impedance_step(g, l, s, err, dt);
  }
  return tr;
}

// An environment moving at v from the equilibrium of a constant desired force h_d.
SpringLoop moving_environment(double k, double v, double h_d) {
  SpringLoop loop;
  loop.k = k;
  loop.x_env = [=](double t) { return -h_d / k + v * t; };
  loop.h_d = [=](double) { return h_d; };
  return loop;
}

// ---- closed forms -----------------------------------------------------------------------------

TEST(Impedance, StepResponseMatchesClosedFormWithinDiscretisationError) {
  // M e_ddot + B e_dot = F from rest: e(t) = F/B (t - M/B (1 - exp(-B t / M))). Semi-implicit
  // Euler is ahead of it by an amount that grows monotonically to exactly (F/B) dt:
  // e_n = F/B (t_n - tau (1-b)(1 - (1-b)^n)), tau = M/B, b = B dt / M.
  ImpedanceGains g;
  g.m << 1.0, 2.0, 0.5, 0.0, 0.0, 0.0;
  g.b << 65.0, 30.0, 90.0, 0.0, 0.0, 0.0;
  g.sigma = 0.0;
  Vec6 f;
  f << 10.0, -4.0, 2.5, 0.0, 0.0, 0.0;
  for (const double dt : {0.001, 0.002, 0.005}) {
    ImpedanceState s;
    for (int n = 1; n <= 1000; ++n) {
      s = impedance_step(g, s, f, dt);
      const double t = n * dt;
      for (int j = 0; j < 3; ++j) {
        const double tau = g.m[j] / g.b[j];
        const double vel = f[j] / g.b[j];
        const double cont = vel * (t - tau * (1.0 - std::exp(-t / tau)));
        const double lead = (s.e[j] - cont) / vel;  // in seconds of steady motion
        ASSERT_GE(lead, -1e-12) << "axis " << j << " dt " << dt << " n " << n;
        ASSERT_LE(lead, dt * (1.0 + 1e-9)) << "axis " << j << " dt " << dt << " n " << n;
        const double b = g.b[j] * dt / g.m[j];
        const double disc = vel * (t - tau * (1.0 - b) * (1.0 - std::pow(1.0 - b, n)));
        ASSERT_NEAR(s.e[j], disc, 1e-9 * std::abs(vel) * t + 1e-15);
      }
      EXPECT_EQ(s.phi, Vec6::Zero());
    }
    for (int j = 0; j < 3; ++j) {
      const double b = g.b[j] * dt / g.m[j];
      EXPECT_NEAR(s.e_dot[j], f[j] / g.b[j] * (1.0 - std::pow(1.0 - b, 1000)), 1e-12);
    }
  }
}

TEST(Impedance, FirstOrderAxisWithoutMass) {
  ImpedanceGains g;
  g.b[2] = 50.0;  // M = 0, B > 0: B e_dot = F
  Vec6 f = Vec6::Zero();
  f[2] = 5.0;
  ImpedanceState s;
  for (int n = 0; n < 10; ++n) s = impedance_step(g, s, f, 0.002);
  EXPECT_NEAR(s.e_dot[2], 0.1, 1e-15);
  EXPECT_NEAR(s.e[2], 10 * 0.002 * 0.1, 1e-15);
}

TEST(Impedance, SigmaScalesWithPeriod) {
  const ImpedanceGains g = paper_outer_gains();
  EXPECT_DOUBLE_EQ(effective_sigma(g, 0.005), 0.01);
  EXPECT_DOUBLE_EQ(effective_sigma(g, 0.001), 0.002);
  // One step: Phi gains -sigma_eff F / B (the paper's sigma (h_d - h) / B).
  Vec6 f = Vec6::Zero();
  f[0] = 13.0;
  const ImpedanceState s = impedance_step(g, ImpedanceState{}, f, 0.002);
  EXPECT_NEAR(s.phi[0], -0.01 * 0.002 / 0.005 * 13.0 / 65.0, 1e-17);
}

// ---- sign convention and steady states against a spring ---------------------------------------

TEST(Impedance, SignConventionRelievesExcessForce) {
  // More force than desired: the correction must move away from the spring (x decreases).
  SpringLoop loop;
  loop.k = 2e4;
  loop.x_env = [](double) { return -0.001; };  // h = 20 N at x = 0
  loop.h_d = [](double) { return 15.0; };
  const Trace tr = simulate(paper_outer_gains(), ImpedanceLimits{}, loop, 0.001, 2.0, 0.001);
  EXPECT_NEAR(tr.f.front(), 5.0, 1e-12);
  EXPECT_GT(tr.e[10], 0.0);  // e (relieving) grows, the offset -e pulls back
  EXPECT_LT(std::abs(tr.f.back()), 1e-3);
  // Equilibrium: x = x_env + h_d / k = -0.00025 m, so e = 0.00025 m.
  EXPECT_NEAR(tr.e.back(), 0.00025, 1e-7);
}

TEST(Impedance, ConstantSettlesAtBvAdaptiveGoesToZero) {
  const double v = 0.01;  // m/s
  for (const double k : {2e3, 5e3, 1e5}) {
    for (const double dt : {0.001, 0.005}) {
      const SpringLoop loop = moving_environment(k, v, 15.0);
      const ImpedanceGains adaptive = paper_outer_gains();
      const ImpedanceGains constant = gains_for_mode(adaptive, ImpedanceMode::kConstant);
      const Trace c = simulate(constant, ImpedanceLimits{}, loop, dt, 10.0, 0.1);
      const Trace a = simulate(adaptive, ImpedanceLimits{}, loop, dt, 10.0, 0.1);
      const double bv = adaptive.b[0] * v;  // 0.65 N
      // Constant: the analytic steady state F = -B v (exactly, also in discrete time).
      EXPECT_NEAR(c.f.back(), -bv, 1e-6 * bv) << "k " << k << " dt " << dt;
      // Adaptive: the integral removes it; slow pole ~ -sigma/lambda = -2/s, e^-20 after 10 s.
      EXPECT_LT(std::abs(a.f.back()), 1e-5 * bv) << "k " << k << " dt " << dt;
      // And it is already much better than constant after 2 s (e^-4).
      EXPECT_LT(std::abs(a.f[20]), 0.05 * bv) << "k " << k << " dt " << dt;
    }
  }
}

TEST(Impedance, DesiredForceRampSettlesAtBrOverK) {
  const double k = 5e3, r = 5.0;  // N/s
  SpringLoop loop;
  loop.k = k;
  loop.x_env = [](double) { return 0.0; };
  loop.h_d = [=](double t) { return r * t; };
  const ImpedanceGains adaptive = paper_inner_gains();
  const Trace c = simulate(gains_for_mode(adaptive, ImpedanceMode::kConstant), ImpedanceLimits{},
                           loop, 0.002, 10.0, 0.1);
  const Trace a = simulate(adaptive, ImpedanceLimits{}, loop, 0.002, 10.0, 0.1);
  const double brk = adaptive.b[0] * r / k;  // 0.09 N
  EXPECT_NEAR(c.f.back(), -brk, 1e-6 * brk);
  EXPECT_LT(std::abs(a.f.back()), 1e-5 * brk);
}

// ---- stability of the discrete loop ---------------------------------------------------------

// Spectral radius of the linear map (e, e_dot, Phi) -> next for the spring loop F = -k e,
// written out by hand from the law (independent of impedance_step).
double spectral_radius(double m, double b, double k, double sigma_eff, double dt) {
  Eigen::Matrix3d a;
  a << 1.0 - dt * dt * k / m, dt * (1.0 - dt * b / m), -dt * dt * b / m,  //
      -dt * k / m, 1.0 - dt * b / m, -dt * b / m,                        //
      sigma_eff * k / b, 0.0, 1.0;
  return a.eigenvalues().cwiseAbs().maxCoeff();
}

TEST(Impedance, DiscreteLoopStableAtPaperGains) {
  for (const ImpedanceGains& g : {paper_outer_gains(), paper_inner_gains()}) {
    for (const double k : {2e3, 5e3, 1e4, 2e4, 5e4, 1e5}) {
      for (const double dt : {0.001, 0.002, 0.003, 0.004, 0.005}) {
        const double rho = spectral_radius(g.m[0], g.b[0], k, effective_sigma(g, dt), dt);
        EXPECT_LT(rho, 1.0) << "B " << g.b[0] << " k " << k << " dt " << dt;
        // Simulated: a 1 mm step of the environment decays (slow pole ~ -2/s) and stays bounded.
        SpringLoop loop;
        loop.k = k;
        loop.x_env = [](double) { return -0.001; };
        loop.h_d = [](double) { return 0.0; };
        const Trace tr = simulate(g, ImpedanceLimits{}, loop, dt, 8.0, dt);
        const double f0 = std::abs(tr.f.front());
        double peak = 0.0;
        for (const double f : tr.f) {
          ASSERT_TRUE(std::isfinite(f));
          peak = std::max(peak, std::abs(f));
        }
        EXPECT_LE(peak, 2.0 * f0) << "k " << k << " dt " << dt;
        EXPECT_LT(std::abs(tr.f.back()), 1e-4 * f0) << "B " << g.b[0] << " k " << k << " dt " << dt;
      }
    }
  }
}

TEST(Impedance, DiscreteLoopUnstableBeyondItsLimit) {
  // The check above can fail: semi-implicit Euler needs k dt^2 / M < 4 - 2 B dt / M.
  // k = 1e6 at 5 ms gives 25 > 3.35 and must diverge.
  const ImpedanceGains g = paper_outer_gains();
  EXPECT_GT(spectral_radius(g.m[0], g.b[0], 1e6, effective_sigma(g, 0.005), 0.005), 1.0);
  SpringLoop loop;
  loop.k = 1e6;
  loop.x_env = [](double) { return -0.001; };
  loop.h_d = [](double) { return 0.0; };
  const Trace tr = simulate(g, ImpedanceLimits{}, loop, 0.005, 0.5, 0.005);
  EXPECT_GT(std::abs(tr.f.back()), 1e3 * std::abs(tr.f.front()));
}

// ---- same continuous behaviour at 1, 2, 4, 5 ms ----------------------------------------------

double max_abs(const std::vector<double>& v) {
  double m = 0.0;
  for (const double x : v) m = std::max(m, std::abs(x));
  return m;
}

// Max deviation of a trace from the reference over the common 20 ms grid, relative to the
// reference's peak.
double relative_deviation(const Trace& a, const Trace& ref) {
  double d = 0.0;
  for (std::size_t i = 0; i < std::min(a.f.size(), ref.f.size()); ++i) {
    d = std::max(d, std::abs(a.f[i] - ref.f[i]));
  }
  return d / max_abs(ref.f);
}

TEST(Impedance, SamePeriodIndependentBehaviour) {
  // Scenario: the grasp spring (5e3 N/m) with the environment drifting at 10 mm/s while the
  // desired force is 15 N from t = 0 (a -15 N step in the error); adaptive paper gains over 3 s,
  // compared on a 20 ms grid (common to all periods) with a 0.1 ms reference.
  // Tolerances. The transient is an oscillation at omega_n = sqrt(k/M) = 71 rad/s, zeta 0.46;
  // semi-implicit Euler is first order and lags it by about half a period of phase,
  // omega_n dt / 2 relative, so the transient may differ by 0.6 omega_n dt of the peak (that
  // estimate plus 20 %; 4 % at 1 ms, 21 % at 5 ms) and the deviation must grow ~linearly
  // with dt. After the transient (t >= 0.5 s) the adaptive integral dominates and is smooth,
  // so there the trajectories must agree within 2 % of its size. Without sigma scaling
  // (sigma applied per controller period) that part runs up to 5x too fast or slow; the same
  // bound catches it (checked below, so the test can fail).
  SpringLoop loop;
  loop.k = 5e3;
  loop.x_env = [](double t) { return 0.01 * t; };
  loop.h_d = [](double) { return 15.0; };
  const ImpedanceGains g = paper_outer_gains();
  const Trace ref = simulate(g, ImpedanceLimits{}, loop, 0.0001, 3.0, 0.02);
  const double peak = max_abs(ref.f);
  ASSERT_GT(peak, 10.0);

  // After the transient (t >= 0.5 s) the adaptive integral dominates; compare relative to
  // the reference's late peak (about B v).
  double late_peak = 0.0;
  for (std::size_t i = 25; i < ref.f.size(); ++i) {
    late_peak = std::max(late_peak, std::abs(ref.f[i]));
  }
  auto late_deviation = [&](const Trace& a) {
    double d = 0.0;
    for (std::size_t i = 25; i < std::min(a.f.size(), ref.f.size()); ++i) {
      d = std::max(d, std::abs(a.f[i] - ref.f[i]));
    }
    return d / late_peak;
  };

  std::vector<double> dev;
  for (const double dt : {0.001, 0.002, 0.004, 0.005}) {
    const Trace tr = simulate(g, ImpedanceLimits{}, loop, dt, 3.0, 0.02);
    ASSERT_EQ(tr.f.size(), ref.f.size());
    const double d = relative_deviation(tr, ref);
    dev.push_back(d);
    std::printf("dt %.3f: deviation %.4f of peak %.2f N, late %.4f of %.3f N\n", dt, d, peak,
                late_deviation(tr), late_peak);
    EXPECT_LT(d, 0.6 * std::sqrt(loop.k / g.m[0]) * dt) << "dt " << dt;
    EXPECT_LT(late_deviation(tr), 0.02) << "dt " << dt;

    // The same check must fail without sigma scaling (sigma per controller period), except at
    // lambda itself where both coincide.
    if (dt != 0.005) {
      ImpedanceGains unscaled = g;
      unscaled.lambda = dt;
      const Trace bad = simulate(unscaled, ImpedanceLimits{}, loop, dt, 3.0, 0.02);
      std::printf("  unscaled sigma: late %.4f\n", late_deviation(bad));
      EXPECT_GT(late_deviation(bad), 0.02) << "dt " << dt;
    }
  }
  // First-order convergence: 5x the period, about 5x the deviation.
  EXPECT_GT(dev[3] / dev[0], 3.5);
  EXPECT_LT(dev[3] / dev[0], 7.5);
}

// ---- non-compliant axes, modes, bad input ---------------------------------------------------

TEST(Impedance, NonCompliantAxesGiveExactlyZero) {
  const ImpedanceGains g = paper_outer_gains();  // rotation axes: M = B = 0, sigma > 0
  Vec6 f;
  f << 3.0, -2.0, 1.0, 1e3, -1e3, 7.0;
  ImpedanceState s;
  for (int n = 0; n < 500; ++n) {
    s = impedance_step(g, s, f, 0.005);
    for (int j = 3; j < 6; ++j) {
      ASSERT_EQ(s.e[j], 0.0);
      ASSERT_EQ(s.e_dot[j], 0.0);
      ASSERT_EQ(s.phi[j], 0.0);
    }
    ASSERT_TRUE(s.e.allFinite() && s.e_dot.allFinite() && s.phi.allFinite());
  }
  EXPECT_GT(s.e.head<3>().norm(), 0.0);
  // A state carried over from other gains is cleared on non-compliant axes.
  ImpedanceState dirty;
  dirty.e.setConstant(1.0);
  dirty.phi.setConstant(1.0);
  s = impedance_step(g, dirty, f, 0.005);
  EXPECT_EQ(s.e.tail<3>(), Vec3::Zero());
}

TEST(Impedance, ModesShareOneCodePath) {
  const ImpedanceGains adaptive = paper_inner_gains();
  const ImpedanceGains constant = gains_for_mode(adaptive, ImpedanceMode::kConstant);
  const ImpedanceGains none = gains_for_mode(adaptive, ImpedanceMode::kNone);
  EXPECT_EQ(gains_for_mode(adaptive, ImpedanceMode::kAdaptive).sigma, adaptive.sigma);
  EXPECT_EQ(constant.sigma, 0.0);
  EXPECT_EQ(constant.b, adaptive.b);
  Vec6 f = Vec6::Constant(20.0);
  ImpedanceState sa, sc, sn;
  for (int n = 0; n < 100; ++n) {
    sa = impedance_step(adaptive, sa, f, 0.004);
    sc = impedance_step(constant, sc, f, 0.004);
    sn = impedance_step(none, sn, f, 0.004);
  }
  EXPECT_EQ(sn.e, Vec6::Zero());
  EXPECT_EQ(correction_offset(sn), Vec6::Zero());
  EXPECT_EQ(sc.phi, Vec6::Zero());
  EXPECT_LT(sa.phi[0], 0.0);
  EXPECT_GT(sa.e[0], sc.e[0]);  // the integral term adds to the yield under a constant excess
  EXPECT_STREQ(to_string(ImpedanceMode::kAdaptive), "adaptive");
}

TEST(Impedance, BadInputNeverProducesNaN) {
  const ImpedanceGains g = paper_outer_gains();
  ImpedanceState s;
  s.e[0] = 0.001;
  s.e_dot[0] = 0.01;
  Vec6 f = Vec6::Zero();
  f[0] = std::numeric_limits<double>::quiet_NaN();
  f[1] = 4.0;
  const ImpedanceState o = impedance_step(g, s, f, 0.005);
  EXPECT_TRUE(o.e.allFinite() && o.e_dot.allFinite() && o.phi.allFinite());
  EXPECT_EQ(o.e[0], 0.001);  // the axis with the bad sample holds
  EXPECT_GT(o.e[1], 0.0);
  // Bad periods leave the state unchanged.
  for (const double dt : {0.0, -0.001, std::numeric_limits<double>::infinity(),
                          std::numeric_limits<double>::quiet_NaN()}) {
    const ImpedanceState u = impedance_step(g, s, Vec6::Constant(1.0), dt);
    EXPECT_EQ(u.e, s.e);
    EXPECT_EQ(u.e_dot, s.e_dot);
  }
  // Validation at load time.
  EXPECT_EQ(check(g, ImpedanceLimits{}), ImpedanceStatus::kOk);
  ImpedanceGains bad = g;
  bad.b[0] = 0.0;  // mass without damping
  EXPECT_EQ(check(bad, ImpedanceLimits{}), ImpedanceStatus::kBadGains);
  bad = g;
  bad.lambda = 0.0;
  EXPECT_EQ(check(bad, ImpedanceLimits{}), ImpedanceStatus::kBadLambda);
  ImpedanceLimits bad_limits;
  bad_limits.max_rate[2] = 0.0;
  EXPECT_EQ(check(g, bad_limits), ImpedanceStatus::kBadLimits);
}

// ---- limits and anti-windup ---------------------------------------------------------------

TEST(Impedance, LimitsClampOffsetAndRate) {
  const ImpedanceGains g = paper_outer_gains();
  ImpedanceLimits l;
  l.max_offset.setConstant(0.002);
  l.max_rate.setConstant(0.01);
  Vec6 f = Vec6::Zero();
  f[0] = 50.0;
  f[1] = -50.0;
  ImpedanceState s;
  double max_rate = 0.0;
  for (int n = 0; n < 2000; ++n) {
    const ImpedanceState next = impedance_step(g, l, s, f, 0.001);
    max_rate = std::max(max_rate, std::abs(next.e[0] - s.e[0]) / 0.001);
    s = next;
    ASSERT_LE(std::abs(s.e[0]), 0.002);
    ASSERT_LE(std::abs(s.e[1]), 0.002);
    ASSERT_LE(std::abs(s.e_dot[0]), 0.01 + 1e-15);
  }
  EXPECT_NEAR(max_rate, 0.01, 1e-9);  // the rate limit was active on the way
  EXPECT_EQ(s.e[0], 0.002);
  EXPECT_EQ(s.e[1], -0.002);
  EXPECT_EQ(s.e_dot[0], 0.0);  // held: no stored motion into the limit
}

TEST(Impedance, AntiWindupFreezesIntegralAtTheLimit) {
  const ImpedanceGains g = paper_outer_gains();
  ImpedanceLimits l;
  l.max_offset.setConstant(0.001);
  Vec6 f = Vec6::Zero();
  f[0] = 50.0;
  ImpedanceState s;
  int n_held = -1;
  double phi_at_hold = 0.0;
  for (int n = 0; n < 2000; ++n) {  // 2 s of excess force, limited correction
    s = impedance_step(g, l, s, f, 0.001);
    if (n_held < 0 && s.e[0] == 0.001) {
      n_held = n;
      phi_at_hold = s.phi[0];
    }
  }
  ASSERT_GT(n_held, 0);
  EXPECT_EQ(s.phi[0], phi_at_hold);  // frozen while held
  // Unlimited, the integral would have grown to -sigma_eff F / B per step for all 2000 steps.
  EXPECT_GT(std::abs(phi_at_hold), 0.0);
  EXPECT_LT(std::abs(phi_at_hold), 0.1 * 2000 * effective_sigma(g, 0.001) * 50.0 / 65.0);
  // When the error reverses, the correction leaves the limit promptly (a wound-up integral
  // would hold it there for about as long as it was wound up, ~2 s).
  f[0] = -50.0;
  int left_after = -1;
  for (int n = 0; n < 2000 && left_after < 0; ++n) {
    s = impedance_step(g, l, s, f, 0.001);
    if (s.e[0] < 0.001) left_after = n;
  }
  ASSERT_GE(left_after, 0);
  EXPECT_LT(left_after, 20);
}

// ---- poses, coordination cycle ---------------------------------------------------------------

TEST(Impedance, ApplyOffsetInvertsPoseError) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int t = 0; t < 50; ++t) {
    const Pose p = make_pose(rpy(u(rng), u(rng), 3 * u(rng)), Vec3(u(rng), u(rng), u(rng)));
    Vec6 d;
    d << 0.01 * u(rng), 0.01 * u(rng), 0.01 * u(rng), 0.3 * u(rng), 0.3 * u(rng), 0.3 * u(rng);
    EXPECT_LT((pose_error(apply_offset(p, d), p) - d).norm(), 1e-12);
  }
}

GraspSet paper_like_grasps() {
  GraspSet g;
  g.count = 2;
  g.r[0] = Vec3(-0.12, 0.01, -0.03);
  g.r[1] = Vec3(0.02, -0.01, 0.11);
  return g;
}

TEST(Impedance, CoordinationStepMatchesMatrixPipeline) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-20.0, 20.0);
  const GraspSet g = paper_like_grasps();
  CoordinationGains gains;
  gains.outer = paper_outer_gains();
  gains.inner = paper_inner_gains();
  Vec6 h_m;
  for (int i = 0; i < 6; ++i) h_m[i] = u(rng);
  InternalStack h_i(6);
  h_i << 0.0, 0.0, 15.0, 0.0, 0.0, 0.0;
  CoordinationState state;
  for (int cycle = 0; cycle < 20; ++cycle) {
    Eigen::VectorXd h_r(12);
    for (int i = 0; i < 12; ++i) h_r[i] = u(rng);
    CoordinationState next;
    CoordinationTerms terms;
    ASSERT_EQ(coordination_step(gains, g, h_m, h_i, WrenchStack(h_r), 0.005, state, next, terms),
              GripStatus::kOk);
    // Reference from the explicit matrices.
    const Eigen::MatrixXd p = external_projector(g);
    const Eigen::VectorXd h_er = p * h_r;
    const Eigen::VectorXd h_ir = h_r - h_er;
    const Eigen::VectorXd h_ed = Eigen::MatrixXd(grip_pinv(g)) * h_m;
    const Eigen::VectorXd h_id = Eigen::MatrixXd(internal_basis(g)) * Eigen::VectorXd(h_i);
    const Vec6 outer_err = h_er.segment<6>(0) + h_er.segment<6>(6) - h_ed.segment<6>(0) -
                           h_ed.segment<6>(6);
    EXPECT_LT((terms.outer_error - outer_err).norm(), 1e-11);
    const ImpedanceState outer = impedance_step(gains.outer, state.outer, outer_err, 0.005);
    EXPECT_LT((next.outer.e - outer.e).norm(), 1e-14);
    for (int i = 0; i < 2; ++i) {
      const Vec6 inner_err = h_ir.segment<6>(6 * i) - h_id.segment<6>(6 * i);
      EXPECT_LT((terms.inner_error[static_cast<std::size_t>(i)] - inner_err).norm(), 1e-11);
      const ImpedanceState inner =
          impedance_step(gains.inner, state.inner[static_cast<std::size_t>(i)], inner_err, 0.005);
      EXPECT_LT((next.inner[static_cast<std::size_t>(i)].e - inner.e).norm(), 1e-14);
    }
    EXPECT_EQ(next.inner[2].e, Vec6::Zero());
    state = next;
  }
  // A size mismatch is reported and leaves the output untouched.
  CoordinationState out = state;
  CoordinationTerms terms;
  EXPECT_EQ(coordination_step(gains, g, h_m, h_i, WrenchStack(WrenchStack::Zero(6)), 0.005, state,
                              out, terms),
            GripStatus::kBadSize);
  EXPECT_EQ(out.outer.e, state.outer.e);
}

// ---- allocation ---------------------------------------------------------------------------

void* volatile g_sink = nullptr;

TEST(ImpedanceAlloc, CounterDetectsAllocations) {
  {
    test::AllocCounter counter;
    std::vector<double> v(100, 1.0);
    g_sink = v.data();
    EXPECT_GE(counter.count(), 1);
  }
  if (test::AllocCounter::counts_malloc()) {
    test::AllocCounter counter;
    Eigen::MatrixXd m(12, 12);
    m.setOnes();
    g_sink = m.data();
    EXPECT_GE(counter.count(), 1);  // Eigen allocates through malloc, not operator new
  } else {
    GTEST_SKIP() << "sanitizer build: Eigen's malloc allocations are not counted";
  }
}

TEST(ImpedanceAlloc, ControlCycleDoesNotAllocate) {
  const GraspSet g = paper_like_grasps();
  CoordinationGains gains;
  gains.outer = paper_outer_gains();
  gains.inner = paper_inner_gains();
  gains.outer_limits.max_offset.setConstant(0.01);
  gains.inner_limits.max_rate.setConstant(0.05);
  Vec6 h_m;
  h_m << 1.0, -2.0, 9.81, 0.1, 0.2, -0.1;
  InternalStack h_i(6);
  h_i << 0.0, 0.0, 15.0, 0.0, 0.0, 0.0;
  WrenchStack h_r(12);
  h_r.setLinSpaced(-6.0, 6.0);
  CoordinationState state;
  CoordinationTerms terms;
  WrenchSplit split;
  long allocations = 0;
  {
    test::AllocCounter counter;
    for (int cycle = 0; cycle < 10; ++cycle) {
      // The whole cycle in one call ...
      (void)coordination_step(gains, g, h_m, h_i, h_r, 0.005, state, state, terms);
      // ... and the same parts called one by one.
      (void)split_measured(g, h_r, split);
      state.outer = impedance_step(gains.outer, gains.outer_limits, state.outer,
                                   sum_blocks(split.external) - Vec6::Constant(1.0), 0.005);
      for (int i = 0; i < 2; ++i) {
        auto& s = state.inner[static_cast<std::size_t>(i)];
        s = impedance_step(gains.inner, gains.inner_limits, s, block(split.internal, i), 0.005);
      }
      h_r[2] += 0.1;
    }
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_TRUE(state.outer.e.allFinite());
}

TEST(ImpedanceAlloc, FixedMaxSizeMatricesDoNotAllocate) {
  // The explicit W, W_dag, V, W_dag W and their products live in in-object storage.
  GraspSet g;
  g.count = kMaxTransferRobots;
  for (int i = 0; i < g.count; ++i) g.r[static_cast<std::size_t>(i)] = Vec3(0.1 * i, -0.05, 0.02);
  WrenchStack h(6 * g.count);
  h.setLinSpaced(-1.0, 1.0);
  double sink = 0.0;
  long allocations = 0;
  {
    test::AllocCounter counter;
    const GripMatrix w = grip_matrix(g);
    const GripPinv wd = grip_pinv(g);
    const InternalBasis v = internal_basis(g);
    const StackMatrix p = external_projector(g);
    const WrenchStack h_er = p * h;
    const Vec6 h_m = w * h;
    const WrenchStack back = wd * h_m;
    Eigen::Matrix<double, 6, Eigen::Dynamic, 0, 6, kMaxInternalStack> wv;
    wv.setZero(6, v.cols());
    wv.noalias() += w * v;
    sink = h_er.sum() + back.sum() + wv.cwiseAbs().maxCoeff() + internal_projector(g).trace();
    allocations = counter.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_TRUE(std::isfinite(sink));
}

}  // namespace
}  // namespace coweld

namespace coweld {
namespace {

// The optional stiffness K (not in the paper): M e'' + B e' + K e = F settles at F / K, and the
// discrete loop follows the continuous one (a damped oscillator, closed form).
TEST(ImpedanceStiffness, StepSettlesAtForceOverStiffnessLikeTheClosedForm) {
  ImpedanceGains g;
  g.m << 1, 1, 1, 0, 0, 0;
  g.b << 65, 65, 65, 0, 0, 0;
  g.k << 2000, 2000, 2000, 0, 0, 0;
  const double dt = 1e-4, F = 7.0;
  Vec6 f = Vec6::Zero();
  f[0] = F;
  ImpedanceState s;
  // Continuous: wn = sqrt(K/M), zeta = B / (2 sqrt(K M)) ~ 0.727 (under-damped).
  const double wn = std::sqrt(2000.0), zeta = 65.0 / (2.0 * std::sqrt(2000.0));
  const double wd = wn * std::sqrt(1.0 - zeta * zeta);
  double worst = 0.0;
  for (int k = 1; k <= 20000; ++k) {
    s = impedance_step(g, s, f, dt);
    const double t = k * dt;
    const double closed = F / 2000.0 * (1.0 - std::exp(-zeta * wn * t) *
                                                  (std::cos(wd * t) + zeta / std::sqrt(1.0 - zeta * zeta) * std::sin(wd * t)));
    worst = std::max(worst, std::abs(s.e[0] - closed));
  }
  EXPECT_LT(worst, 2e-3 * F / 2000.0);  // semi-implicit Euler at 0.1 ms
  EXPECT_NEAR(s.e[0], F / 2000.0, 1e-9);
  EXPECT_EQ(s.e[3], 0.0);  // rotation axes stay non-compliant
}

TEST(ImpedanceStiffness, NegativeOrNonFiniteStiffnessIsRejected) {
  ImpedanceGains g = paper_outer_gains();
  g.k[0] = -1.0;
  EXPECT_EQ(check(g, ImpedanceLimits{}), ImpedanceStatus::kBadGains);
  g.k[0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(check(g, ImpedanceLimits{}), ImpedanceStatus::kBadGains);
  g.k[0] = 0.0;
  EXPECT_EQ(check(g, ImpedanceLimits{}), ImpedanceStatus::kOk);
  g.k[0] = 500.0;
  EXPECT_EQ(gains_for_mode(g, ImpedanceMode::kNone).k.norm(), 0.0);
}

}  // namespace
}  // namespace coweld
