#pragma once
// Symmetric adaptive variable impedance (paper Eq. 23-24): the outer (object) loop and the
// inner loop of each transfer robot share one per-axis law and one step function. RT-safe:
// every function is noexcept, allocation-free, fixed-size.
//
// Law, per axis j of [translation; rotation] (cancelled form of Eq. 23-24, paper Section 4.2):
//   M e_ddot + B (e_dot + Phi) = F,      F = h_measured - h_desired
//   Phi <- Phi + sigma_eff (h_desired - h_measured) / B  after each period (uses F(t - dt))
// The paper writes B + dB with dB = B Phi / e_dot; multiplying out cancels e_dot, so the code
// never divides by e_dot (singular at rest).
//
// Sign convention (why e is the RELIEVING deviation). Model one axis: the robot holds the
// object by position control at x = x_d + delta against an environment of stiffness k, so the
// wrench it applies is h = k (x - x_env) and F = h - h_d. Taking delta = +e (e along the
// applied force, the printed reading) gives M e_ddot + B e_dot - k e = ..., a pole in the right
// half-plane: excess force pushes further and the loop diverges. Taking delta = -e (e measured
// in the direction that relieves the force) gives M e_ddot + B e_dot + k e = k (x_d - x_env) -
// h_d, a damped oscillator for every k > 0. The adaptive term is then an integral of the force
// error: Phi = -(sigma/B) sum F, so B e_dot = F + sigma sum F - M e_ddot. Against a deviation
// moving at speed v (e_dot = -v in steady state) the constant law (sigma = 0) settles at
// F = -B v, the adaptive law drives F to 0. So: the pose offset to apply is
// correction_offset(state) = -e, expressed on the same world axes as the wrenches.
//
// Sampling: sigma is specified per period lambda (paper: 0.005 s). The sum over periods of
// length lambda is (1/lambda) * integral, i.e. dPhi/dt = -(sigma/lambda) F / B, so a controller
// running at dt uses sigma_eff = sigma * dt / lambda and keeps the continuous-time behaviour.
// Integration is semi-implicit Euler: e_dot first, then e with the new e_dot.
//
// Axis classes: B > 0 and M > 0 full law; B > 0 and M = 0 first-order (e_dot = F/B - Phi);
// anything else (the paper's rotational axes, M = B = 0) is not compliant: e = e_dot = Phi = 0
// exactly. Modes none / constant / adaptive are gains (all zero / sigma = 0 / sigma > 0) on
// this same code path, see gains_for_mode().
//
// Limits (ImpedanceLimits, per axis, default unlimited): the new e_dot is clamped to
// +-max_rate, then e to +-max_offset (e_dot is then set to the motion actually made, so a
// saturated axis has no stored velocity pushing it further). While an axis is held at a limit,
// the Phi integration is frozen if it would push further into that limit (conditional
// integration anti-windup), so it leaves the limit as soon as the force error reverses instead
// of first unwinding an integral that grew while the correction could not move.

#include "common/control/grip_matrix.hpp"
#include "common/math/se3.hpp"

#include <array>
#include <cstdint>
#include <limits>

namespace coweld {

/// Per-axis impedance gains. Units: m kg (translation) or kg m^2 (rotation), b N s/m or
/// N m s/rad; sigma dimensionless per period lambda (s).
struct ImpedanceGains {
  Vec6 m = Vec6::Zero();
  Vec6 b = Vec6::Zero();
  double sigma = 0.0;
  double lambda = 0.005;
  /// Optional stiffness (N/m, N m/rad) pulling the correction back to the plan:
  /// M e_ddot + B (e_dot + Phi) + K e = F. Not in the paper (K = 0 is its law); see
  /// ControlSettings::K in cell_model.hpp for why the outer loop needs it.
  Vec6 k = Vec6::Zero();
};

/// Per-axis limits on the correction (m or rad, m/s or rad/s). Infinity = no limit.
struct ImpedanceLimits {
  Vec6 max_offset = Vec6::Constant(std::numeric_limits<double>::infinity());
  Vec6 max_rate = Vec6::Constant(std::numeric_limits<double>::infinity());
};

/// State of one impedance loop. e is the relieving deviation (see the header comment).
struct ImpedanceState {
  Vec6 e = Vec6::Zero();
  Vec6 e_dot = Vec6::Zero();
  Vec6 phi = Vec6::Zero();  // the paper's Phi, m/s or rad/s, to be used in the next step
};

enum class ImpedanceMode : std::uint8_t { kNone, kConstant, kAdaptive };

enum class ImpedanceStatus : std::uint8_t {
  kOk,
  kBadGains,   // negative or non-finite m, b or sigma, or M > 0 with B = 0 (undamped)
  kBadLambda,  // lambda not > 0
  kBadLimits,  // a limit not > 0 (NaN included)
};

const char* to_string(ImpedanceMode m) noexcept;
const char* to_string(ImpedanceStatus s) noexcept;

/// The paper's gains (Section 5.1): M = diag(1,1,1,0,0,0), B = diag(65,65,65,0,0,0) outer,
/// B_I = diag(90,90,90,0,0,0) inner, sigma = 0.01 per lambda = 0.005 s.
ImpedanceGains paper_outer_gains() noexcept;
ImpedanceGains paper_inner_gains() noexcept;

/// Gains for a baseline: kNone zeroes M and B (no correction), kConstant zeroes sigma,
/// kAdaptive returns the gains unchanged.
ImpedanceGains gains_for_mode(const ImpedanceGains& g, ImpedanceMode mode) noexcept;

/// Load-time validation (the step itself degrades safely, see below).
ImpedanceStatus check(const ImpedanceGains& g, const ImpedanceLimits& l) noexcept;

/// True when axis j moves (B > 0 and M >= 0, finite).
bool axis_compliant(const ImpedanceGains& g, int j) noexcept;

/// sigma scaled to period dt: sigma * dt / lambda (0 when lambda is not > 0).
double effective_sigma(const ImpedanceGains& g, double dt) noexcept;

/// One period of the law. force_error = h_measured - h_desired on the loop's axes. A dt that
/// is not > 0 (or not finite) returns the state unchanged; a non-finite force_error component
/// holds that axis (the safety layer faults on the sensor, the law must not spread NaN).
ImpedanceState impedance_step(const ImpedanceGains& g, const ImpedanceLimits& l,
                              const ImpedanceState& s, const Vec6& force_error,
                              double dt) noexcept;
ImpedanceState impedance_step(const ImpedanceGains& g, const ImpedanceState& s,
                              const Vec6& force_error, double dt) noexcept;

/// The pose offset [dp; dtheta] that the loop commands: -e.
inline Vec6 correction_offset(const ImpedanceState& s) noexcept { return -s.e; }

/// Applies a world-frame offset to a pose: p + dp, exp(dtheta) R. Inverse of pose_error():
/// pose_error(apply_offset(t, d), t) == d for |dtheta| < pi.
Pose apply_offset(const Pose& t, const Vec6& offset) noexcept;

// --- Symmetric coordination (paper Fig. 6/7): decomposition + outer + inner loops ----------

struct CoordinationGains {
  ImpedanceGains outer;
  ImpedanceLimits outer_limits;
  ImpedanceGains inner;
  ImpedanceLimits inner_limits;
};

struct CoordinationState {
  ImpedanceState outer;                                     // correction of T_mr
  std::array<ImpedanceState, kMaxTransferRobots> inner{};  // correction of robot i's grasp
};

/// Intermediate terms of one cycle, for telemetry and tests.
struct CoordinationTerms {
  WrenchSplit desired;   // h_Ed = W_dag h_m, h_Id = V h_i
  WrenchSplit measured;  // h_Er, h_Ir (Eq. 22)
  Vec6 outer_error = Vec6::Zero();                          // sum_i h_Er_i - sum_i h_Ed_i
  std::array<Vec6, kMaxTransferRobots> inner_error{};       // h_Ir_i - h_Id_i
};

/// One control-law cycle: split the measured wrenches h_r (world frame, at the contacts),
/// step the outer loop on sum_i h_Er_i - h_Ed and inner loop i on h_Ir_i - h_Id_i, where
/// h_Ed = sum_i (W_dag h_m)_i and h_Id = V h_i. On a grip error `out` is left unchanged.
/// Inner states of robots >= g.count are zeroed.
GripStatus coordination_step(const CoordinationGains& gains, const GraspSet& g, const Vec6& h_m,
                             const InternalStack& h_i, const WrenchStack& h_r, double dt,
                             const CoordinationState& in, CoordinationState& out,
                             CoordinationTerms& terms) noexcept;

}  // namespace coweld
