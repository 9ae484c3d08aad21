#include "common/control/impedance.hpp"

#include <algorithm>
#include <cmath>

namespace coweld {

const char* to_string(ImpedanceMode m) noexcept {
  switch (m) {
    case ImpedanceMode::kNone:
      return "none";
    case ImpedanceMode::kConstant:
      return "constant";
    case ImpedanceMode::kAdaptive:
      return "adaptive";
  }
  return "unknown";
}

const char* to_string(ImpedanceStatus s) noexcept {
  switch (s) {
    case ImpedanceStatus::kOk:
      return "ok";
    case ImpedanceStatus::kBadGains:
      return "impedance gains must be finite, M >= 0, B >= 0, sigma >= 0, and B > 0 where M > 0";
    case ImpedanceStatus::kBadLambda:
      return "impedance lambda (sigma's sampling period) must be > 0";
    case ImpedanceStatus::kBadLimits:
      return "impedance limits (max offset, max rate) must be > 0";
  }
  return "unknown impedance status";
}

namespace {

ImpedanceGains paper_gains(double b_trans) noexcept {
  ImpedanceGains g;
  g.m << 1.0, 1.0, 1.0, 0.0, 0.0, 0.0;
  g.b << b_trans, b_trans, b_trans, 0.0, 0.0, 0.0;
  g.sigma = 0.01;
  g.lambda = 0.005;
  return g;
}

}  // namespace

ImpedanceGains paper_outer_gains() noexcept { return paper_gains(65.0); }
ImpedanceGains paper_inner_gains() noexcept { return paper_gains(90.0); }

ImpedanceGains gains_for_mode(const ImpedanceGains& g, ImpedanceMode mode) noexcept {
  ImpedanceGains out = g;
  switch (mode) {
    case ImpedanceMode::kNone:
      out.m.setZero();
      out.b.setZero();
      out.k.setZero();
      out.sigma = 0.0;
      break;
    case ImpedanceMode::kConstant:
      out.sigma = 0.0;
      break;
    case ImpedanceMode::kAdaptive:
      break;
  }
  return out;
}

ImpedanceStatus check(const ImpedanceGains& g, const ImpedanceLimits& l) noexcept {
  if (!std::isfinite(g.sigma) || g.sigma < 0.0) return ImpedanceStatus::kBadGains;
  for (int j = 0; j < 6; ++j) {
    if (!std::isfinite(g.m[j]) || !std::isfinite(g.b[j]) || g.m[j] < 0.0 || g.b[j] < 0.0 ||
        !std::isfinite(g.k[j]) || g.k[j] < 0.0) {
      return ImpedanceStatus::kBadGains;
    }
    if (g.m[j] > 0.0 && g.b[j] == 0.0) return ImpedanceStatus::kBadGains;
    if (!(l.max_offset[j] > 0.0) || !(l.max_rate[j] > 0.0)) return ImpedanceStatus::kBadLimits;
  }
  if (!(g.lambda > 0.0) || !std::isfinite(g.lambda)) return ImpedanceStatus::kBadLambda;
  return ImpedanceStatus::kOk;
}

bool axis_compliant(const ImpedanceGains& g, int j) noexcept {
  const double m = g.m[j];
  const double b = g.b[j];
  return std::isfinite(m) && std::isfinite(b) && b > 0.0 && m >= 0.0;
}

double effective_sigma(const ImpedanceGains& g, double dt) noexcept {
  if (!(g.lambda > 0.0) || !std::isfinite(g.sigma)) return 0.0;
  return g.sigma * dt / g.lambda;
}

ImpedanceState impedance_step(const ImpedanceGains& g, const ImpedanceLimits& l,
                              const ImpedanceState& s, const Vec6& force_error,
                              double dt) noexcept {
  if (!(dt > 0.0) || !std::isfinite(dt)) return s;
  const double sigma_eff = effective_sigma(g, dt);
  ImpedanceState out;
  for (int j = 0; j < 6; ++j) {
    if (!axis_compliant(g, j)) {
      out.e[j] = 0.0;
      out.e_dot[j] = 0.0;
      out.phi[j] = 0.0;
      continue;
    }
    const double f = force_error[j];
    if (!std::isfinite(f)) {
      out.e[j] = s.e[j];
      out.e_dot[j] = 0.0;
      out.phi[j] = s.phi[j];
      continue;
    }
    const double m = g.m[j];
    const double b = g.b[j];

    // Semi-implicit Euler: the new rate from the law, then the position with the new rate.
    const double fs = f - g.k[j] * s.e[j];  // the optional spring back to the plan
    double v = m > 0.0 ? s.e_dot[j] + dt * (fs - b * (s.e_dot[j] + s.phi[j])) / m
                       : fs / b - s.phi[j];
    int held = 0;  // +1 / -1: held at the upper / lower limit this period
    const double vmax = l.max_rate[j];
    if (v > vmax) {
      v = vmax;
      held = 1;
    } else if (v < -vmax) {
      v = -vmax;
      held = -1;
    }
    double e = s.e[j] + dt * v;
    const double emax = l.max_offset[j];
    if (e > emax) {
      e = emax;
      held = 1;
    } else if (e < -emax) {
      e = -emax;
      held = -1;
    }
    if (held != 0) v = std::clamp((e - s.e[j]) / dt, -vmax, vmax);

    // Phi for the next period from this period's error (the paper's F(t - lambda)). A larger
    // Phi lowers e_dot, so a decrease pushes towards +limit: freeze that while held there.
    const double dphi = -sigma_eff * f / b;
    const bool winds_up = (held > 0 && dphi < 0.0) || (held < 0 && dphi > 0.0);
    out.e[j] = e;
    out.e_dot[j] = v;
    out.phi[j] = winds_up ? s.phi[j] : s.phi[j] + dphi;
  }
  return out;
}

ImpedanceState impedance_step(const ImpedanceGains& g, const ImpedanceState& s,
                              const Vec6& force_error, double dt) noexcept {
  return impedance_step(g, ImpedanceLimits{}, s, force_error, dt);
}

Pose apply_offset(const Pose& t, const Vec6& offset) noexcept {
  Pose out = t;
  out.translation() += offset.head<3>();
  out.linear() = exp_so3(offset.tail<3>()) * t.linear();
  return out;
}

GripStatus coordination_step(const CoordinationGains& gains, const GraspSet& g, const Vec6& h_m,
                             const InternalStack& h_i, const WrenchStack& h_r, double dt,
                             const CoordinationState& in, CoordinationState& out,
                             CoordinationTerms& terms) noexcept {
  GripStatus st = distribute(g, h_m, h_i, terms.desired);
  if (st != GripStatus::kOk) return st;
  st = split_measured(g, h_r, terms.measured);
  if (st != GripStatus::kOk) return st;

  terms.outer_error = sum_blocks(terms.measured.external) - sum_blocks(terms.desired.external);
  out.outer = impedance_step(gains.outer, gains.outer_limits, in.outer, terms.outer_error, dt);
  for (int i = 0; i < kMaxTransferRobots; ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (i < g.count) {
      terms.inner_error[k] = block(terms.measured.internal, i) - block(terms.desired.internal, i);
      out.inner[k] =
          impedance_step(gains.inner, gains.inner_limits, in.inner[k], terms.inner_error[k], dt);
    } else {
      terms.inner_error[k].setZero();
      out.inner[k] = ImpedanceState{};
    }
  }
  return GripStatus::kOk;
}

}  // namespace coweld
