#pragma once
// The collision check of a planned job (`coweld check`, and `coweld plan` before it writes the
// job): every (or every Nth, and always the last) sample through CellChecker (cell_check.hpp),
// with the job's base and tool poses and the cell's robot geometry, workpiece, map settings.
// Reports the first colliding sample and, per pair class, the smallest clearance over the job.
//
// Exact minima at a fraction of the cost: from sample to sample a class is measured exactly only
// below the smallest clearance found so far (CellChecker's bounds), and a shape is not measured
// against the map or a pipe again until it has moved far enough to come closer than that
// (CheckMemory): minima exact to 0.1 mm, every collision found.
//
// Host side: throws std::runtime_error when the job does not fit the cell (robot names, models).

#include "common/model/cell_model.hpp"
#include "common/job/job.hpp"
#include "host/map/cell_check.hpp"
#include "host/map/cell_map.hpp"

#include <array>
#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace coweld {

struct ClassMinimum {
  bool found = false;     // the class had at least one pair
  std::size_t sample = 0;
  double t = 0.0;         // s, the sample's time
  Clearance clearance;
};

struct JobCollision {
  PairClass pair_class = PairClass::kMap;
  std::size_t sample = 0;
  double t = 0.0;
  Clearance clearance;
};

/// A run of checked samples in which the same pair is the closest colliding pair of its class.
struct CollisionSpan {
  PairClass pair_class = PairClass::kMap;
  std::string first, second;  // labels
  std::size_t first_sample = 0, last_sample = 0;
  double t0 = 0.0, t1 = 0.0;  // s
  double depth = 0.0;         // deepest overlap in the span (capsule pairs; 0 when not measured)
  std::size_t deepest_sample = 0;
};

struct JobCheckReport {
  std::size_t samples = 0;   // in the job
  std::size_t checked = 0;   // samples checked
  std::size_t every = 1;
  std::size_t colliding = 0; // checked samples with a collision
  std::array<ClassMinimum, kPairClasses> minimum;
  std::optional<JobCollision> first_collision;
  std::vector<CollisionSpan> spans;  // in order of their first sample
  double seconds = 0.0;      // wall time of the check
  /// Shape-target pairs (map, pipes) measured with FCL, and skipped because the memory proved
  /// them far enough (CheckMemory): minima exact to its tolerance, 0.1 mm.
  long pairs_measured = 0, pairs_skipped = 0;
  bool collision() const { return first_collision.has_value(); }
};

/// The job's robots as the checker sees them: matched by name to the cell's robots (model name
/// must agree), with the job's base and tool. Throws when a robot is missing or differs.
std::vector<CheckRobot> check_robots(const Job& job, const CellModel& cell);

/// every >= 1. Samples 0, every, 2 every, ... and the last one.
JobCheckReport check_job(const Job& job, const CellModel& cell, const CellMap& map, std::size_t every = 1);
JobCheckReport check_job(const Job& job, const CellChecker& checker, std::size_t every = 1);

/// One line: "robot3/tool - workpiece/pipe_b at sample 1234 (t 6.170 s): distance 0.0012 m (workpiece
/// margin 0.003 m)".
std::string describe(const JobCollision& c, const CollisionSettings& settings);
std::string describe(const ClassMinimum& m);
std::string describe(const CollisionSpan& s);

}  // namespace coweld
