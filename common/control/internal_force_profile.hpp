#pragma once
// Scale of the desired internal wrench over a job (h_Id, paper Eq. 23-24), shared by the
// simulator and the firmware so both ramp exactly alike. Pure, noexcept.
//   grasp  -> ramp from 0 to 1 over `ramp_time` after the grasp,
//   weld   -> 1 + wave_fraction * sin(2 pi f (t - weld_start)) between weld start and end
//             (the second reference case: 15 N +- 5 N at 0.2 Hz is wave_fraction 1/3),
//             the variation faded in and out over one ramp time (no step in the desired force),
//   release-> ramp from 1 down to 0, reaching 0 at the release (the grippers open unloaded).
// Outside [grasp, release] it is 0.

namespace coweld {

struct InternalForceProfile {
  double grasp = 0.0;       // s
  double release = 0.0;     // s
  double weld_start = 0.0;  // s
  double weld_end = 0.0;    // s
  double ramp_time = 1.0;   // s
  double wave_fraction = 0.0;
  double wave_frequency = 0.0;  // Hz
};

double internal_force_scale(const InternalForceProfile& p, double t) noexcept;

}  // namespace coweld
