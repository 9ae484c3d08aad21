#pragma once
// The scene of `coweld view` as JSON: a planned job in its cell, for the page's viewer
// (host/view/viewer.js) to draw. Pure: everything comes in as data, nothing is read or written.
//
// What the page gets, and why in this form (small and exact):
// - per robot its kinematic chain as link_frames() (common/math/opw_kinematics.hpp) builds it:
//   the OPW parameters, joint offsets and signs, flange and tool, base; the link capsules of the
//   robot file in their link frames and the tool capsule in the flange frame, exactly as the
//   collision check poses them (host/map/collision.hpp posed_capsules(), tool_capsule()). The
//   page nests one frame per link (Rz, Ry, Ry, Rz, Ry, Rz with the OPW offsets), so it computes
//   the same FK as the C++ code from six joint values a robot;
// - per sample only the joint values and the object pose, as integers of kJointQuantum rad,
//   kPositionQuantum m and kQuaternionQuantum, coded as second differences (the motion is
//   smooth, most are one or two digits): every sample of the job, about two bytes a value. The
//   page therefore draws each sample to within the quanta;
// - "reference": at a few samples (start, mid-weld, each class's closest pair) the exact joint
//   values and the world capsule endpoints the C++ check computes there; the page poses its
//   chain at those joints and reports the largest difference (fk_max_error_m in its status).
//
// The seam, the pipes as the collision check's solids, the obstacles, events and the phases
// they bound (closed chain, arc on), the torch's path, the check's closest pair per class with
// its colliding spans, the map's occupied voxels (at most max_voxels, the largest first) and a
// measured trace (view_trace.hpp) are added when given.

#include "common/job/job.hpp"
#include "common/model/cell_model.hpp"
#include "host/map/cell_check.hpp"
#include "host/map/cell_map.hpp"
#include "host/map/job_check.hpp"
#include "host/view/view_trace.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <string>
#include <vector>

namespace coweld::view {

inline constexpr double kJointQuantum = 1e-6;       // rad
inline constexpr double kPositionQuantum = 1e-6;    // m
inline constexpr double kQuaternionQuantum = 1e-7;  // unit quaternion component
inline constexpr const char* kSceneFormat = "coweld-view/1";

struct SceneInputs {
  const Job* job = nullptr;    // required
  const CellModel* cell = nullptr;  // required: workpiece, obstacles, tool radii, bounds
  /// The job's robots as the check sees them (job_check.hpp check_robots(job, cell)).
  const std::vector<CheckRobot>* robots = nullptr;  // required
  const JobCheckReport* check = nullptr;  // optional: closest pairs, colliding spans
  const CellMap* map = nullptr;           // optional: occupied voxels
  std::string map_file;                   // named on the page
  std::size_t max_voxels = 20000;
  const Trace* trace = nullptr;           // optional: a sim report or a recorded run
  std::string title;                      // e.g. the job file's name
};

/// The scene. Throws std::invalid_argument when a required input is missing or the robots
/// do not match the job (count, order).
nlohmann::json scene_model(const SceneInputs& in);

/// The samples the page's reference entries are taken at, in this order, no duplicates:
/// 0, the middle of the first arc-on span (or the middle of the job), then each pair class's
/// closest sample when a check is given.
std::vector<std::size_t> reference_samples(const Job& job, const JobCheckReport* check);

/// Decodes a series of the scene (for tests and tools): second differences d, so value k is
/// quantum * n_k with n_k - n_(k-1) = d_0 + ... + d_k.
std::vector<double> decode_series(const nlohmann::json& deltas, double quantum);

}  // namespace coweld::view
