#include "host/plan/seam.hpp"

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

namespace coweld {
namespace {

constexpr int kGaussOrder = 16;

struct GaussRule {
  std::array<double, kGaussOrder> x{};
  std::array<double, kGaussOrder> w{};
};

// Gauss-Legendre nodes on [-1, 1] by Newton on P_n (computed once; exact to rounding).
GaussRule make_gauss_rule() {
  GaussRule g;
  const int n = kGaussOrder;
  for (int i = 0; i < n; ++i) {
    double x = std::cos(kPi * (i + 0.75) / (n + 0.5));
    double dp = 1.0;
    for (int it = 0; it < 100; ++it) {
      double p0 = 1.0;
      double p1 = x;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (x * p1 - p0) / (x * x - 1.0);
      const double dx = p1 / dp;
      x -= dx;
      if (std::abs(dx) < 1e-16) break;
    }
    g.x[static_cast<std::size_t>(i)] = x;
    g.w[static_cast<std::size_t>(i)] = 2.0 / ((1.0 - x * x) * dp * dp);
  }
  return g;
}

const GaussRule& gauss_rule() {
  static const GaussRule rule = make_gauss_rule();
  return rule;
}

// A vector and its first two derivatives; normalising it propagates the derivatives:
// u |v| = v  =>  u' = (v' - u n') / n,  u'' = (v'' - 2 u' n' - u n'') / n,
// with n = |v|, n' = u.v', n'' = u'.v' + u.v''.
struct VecJet {
  Vec3 v;
  Vec3 d;
  Vec3 dd;
};

VecJet normalized(const VecJet& x) noexcept {
  const double n = x.v.norm();
  VecJet u;
  u.v = x.v / n;
  const double n1 = u.v.dot(x.d);
  u.d = (x.d - u.v * n1) / n;
  const double n2 = u.d.dot(x.d) + u.v.dot(x.dd);
  u.dd = (x.dd - 2.0 * n1 * u.d - n2 * u.v) / n;
  return u;
}

VecJet cross(const VecJet& a, const VecJet& b) noexcept {
  return {a.v.cross(b.v), a.d.cross(b.v) + a.v.cross(b.d),
          a.dd.cross(b.v) + 2.0 * a.d.cross(b.d) + a.v.cross(b.dd)};
}

}  // namespace

Seam::Seam(double big_r, double small_r) : big_r_(big_r), small_r_(small_r), turn_length_(0.0) {
  if (!std::isfinite(big_r) || !std::isfinite(small_r) || !(small_r > 0.0) || small_r > big_r) {
    throw std::invalid_argument("Seam: need finite pipe radii with 0 < r <= R (got R = " +
                                std::to_string(big_r) + " m, r = " + std::to_string(small_r) +
                                " m)");
  }
  turn_length_ = integrate_speed(0.0, 2.0 * kPi);
}

Vec3 Seam::point(double theta) const noexcept {
  const double c = std::cos(theta);
  const double s = std::sin(theta);
  // R^2 cos^2 + (R^2 - r^2) sin^2 equals R^2 - r^2 sin^2 but never goes negative by rounding.
  const double w = std::sqrt(big_r_ * big_r_ * c * c + (big_r_ * big_r_ - small_r_ * small_r_) * s * s);
  return {small_r_ * c, small_r_ * s, w};
}

SeamJet Seam::jet(double theta) const noexcept {
  const double c = std::cos(theta);
  const double s = std::sin(theta);
  const double r = small_r_;
  const double rr = r * r;
  const double w = std::sqrt(big_r_ * big_r_ * c * c + (big_r_ * big_r_ - rr) * s * s);
  // Differentiate w^2 = R^2 - r^2 sin^2 repeatedly rather than w itself:
  // w w' = -r^2 s c;  w'^2 + w w'' = -r^2 cos 2theta;  3 w' w'' + w w''' = 2 r^2 sin 2theta.
  const double w1 = -rr * s * c / w;
  const double w2 = (-rr * (c * c - s * s) - w1 * w1) / w;
  const double w3 = (2.0 * rr * (2.0 * s * c) - 3.0 * w1 * w2) / w;
  SeamJet j;
  j.c = Vec3(r * c, r * s, w);
  j.d1 = Vec3(-r * s, r * c, w1);
  j.d2 = Vec3(-r * c, -r * s, w2);
  j.d3 = Vec3(r * s, -r * c, w3);
  return j;
}

Vec3 Seam::normal_upper(double theta) const noexcept { return {std::cos(theta), std::sin(theta), 0.0}; }

Vec3 Seam::normal_lower(double theta) const noexcept {
  const Vec3 c = point(theta);
  return Vec3(0.0, c.y(), c.z()) / big_r_;
}

Vec3 Seam::bisector(double theta) const noexcept { return normal_lower(theta) + normal_upper(theta); }

Vec3 Seam::unit_bisector(double theta) const noexcept { return bisector(theta).normalized(); }

Vec3 Seam::tangent(double theta) const noexcept { return jet(theta).d1; }

Vec3 Seam::unit_tangent(double theta) const noexcept { return tangent(theta).normalized(); }

double Seam::speed(double theta) const noexcept {
  const double c = std::cos(theta);
  const double s = std::sin(theta);
  const double rr = small_r_ * small_r_;
  const double ww = big_r_ * big_r_ * c * c + (big_r_ * big_r_ - rr) * s * s;
  // |C'|^2 = r^2 + w'^2 with w'^2 = r^4 s^2 c^2 / w^2; the ratio stays bounded as w -> 0 for
  // r = R (it tends to R^2 s^2), so guard only the exact 0/0.
  const double num = rr * rr * s * s * c * c;
  const double w1sq = ww > 0.0 ? num / ww : rr * s * s;
  return std::sqrt(rr + w1sq);
}

double Seam::eq4_alpha(double theta) const noexcept {
  const double s = std::sin(theta);
  const double w = point(theta).z();
  return std::acos(w / (big_r_ * std::sqrt(2.0 + 2.0 * (small_r_ / big_r_) * s * s)));
}

SeamFrameJet Seam::frame_jet(double theta) const noexcept {
  const SeamJet j = jet(theta);
  const double c = std::cos(theta);
  const double s = std::sin(theta);
  const double r = small_r_;
  const double inv_r = 1.0 / big_r_;
  // b = n_a + n_b with n_a = (0, r s, w)/R and n_b = (c, s, 0).
  const VecJet b{Vec3(c, s + r * s * inv_r, j.c.z() * inv_r),    //
                 Vec3(-s, c + r * c * inv_r, j.d1.z() * inv_r),  //
                 Vec3(-c, -s - r * s * inv_r, j.d2.z() * inv_r)};
  const VecJet t_hat = normalized(VecJet{j.d1, j.d2, j.d3});
  const VecJet b_hat = normalized(b);
  const VecJet s_hat = cross(b_hat, t_hat);
  SeamFrameJet f;
  f.f.col(0) = t_hat.v;
  f.f.col(1) = s_hat.v;
  f.f.col(2) = b_hat.v;
  f.df.col(0) = t_hat.d;
  f.df.col(1) = s_hat.d;
  f.df.col(2) = b_hat.d;
  f.ddf.col(0) = t_hat.dd;
  f.ddf.col(1) = s_hat.dd;
  f.ddf.col(2) = b_hat.dd;
  return f;
}

double Seam::integrate_speed(double a, double b) const noexcept {
  if (b < a) return -integrate_speed(b, a);
  if (b == a) return 0.0;
  const GaussRule& g = gauss_rule();
  auto panel = [&](double lo, double hi) {
    const double half = 0.5 * (hi - lo);
    const double mid = 0.5 * (hi + lo);
    double sum = 0.0;
    for (std::size_t i = 0; i < g.x.size(); ++i) sum += g.w[i] * speed(mid + half * g.x[i]);
    return sum * half;
  };
  // Recursive bisection until the two halves agree with the whole panel. The integrand is
  // analytic but has a sharp (complex-near) feature at theta = +-pi/2 when r -> R.
  struct Local {
    static double refine(const decltype(panel)& p, double lo, double hi, double whole, double tol,
                         int depth) {
      const double mid = 0.5 * (lo + hi);
      const double left = p(lo, mid);
      const double right = p(mid, hi);
      if (depth <= 0 || std::abs(left + right - whole) <= tol) return left + right;
      return refine(p, lo, mid, left, 0.5 * tol, depth - 1) +
             refine(p, mid, hi, right, 0.5 * tol, depth - 1);
    }
  };
  const double max_panel = 0.25 * kPi;
  const int n = static_cast<int>(std::ceil((b - a) / max_panel));
  const double h = (b - a) / n;
  const double tol = 1e-15 * small_r_;
  double sum = 0.0;
  for (int k = 0; k < n; ++k) {
    const double lo = a + k * h;
    const double hi = (k + 1 == n) ? b : lo + h;
    sum += Local::refine(panel, lo, hi, panel(lo, hi), tol, 30);
  }
  return sum;
}

double Seam::arc_length(double theta_a, double theta_b) const noexcept {
  if (theta_b < theta_a) return -arc_length(theta_b, theta_a);
  const double turns = std::floor((theta_b - theta_a) / (2.0 * kPi));
  const double start = theta_a + turns * 2.0 * kPi;
  return turns * turn_length_ + integrate_speed(start, theta_b);
}

double Seam::theta_at_arc_length(double theta_start, double s) const noexcept {
  if (!(s > 0.0)) return theta_start;
  const double turns = std::floor(s / turn_length_);
  const double rem = s - turns * turn_length_;
  const double base = theta_start + turns * 2.0 * kPi;
  // f(x) = arc(base, x) - rem is increasing (speed >= r > 0) with f(base) <= 0 <= f(base + 2 pi).
  double lo = base;
  double hi = base + 2.0 * kPi;
  double x = base + 2.0 * kPi * rem / turn_length_;
  double fx = integrate_speed(base, x) - rem;
  for (int it = 0; it < 60; ++it) {
    if (std::abs(fx) <= 1e-17 * turn_length_) break;
    if (fx < 0.0) {
      lo = x;
    } else {
      hi = x;
    }
    double next = x - fx / speed(x);
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    const double step = next - x;
    fx += integrate_speed(x, next);
    x = next;
    if (std::abs(step) < 1e-15 * (1.0 + std::abs(x))) break;
  }
  return x;
}

}  // namespace coweld
