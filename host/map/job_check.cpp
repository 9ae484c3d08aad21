#include "host/map/job_check.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace coweld {
namespace {

std::string metres(double d) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4f", d);
  return b;
}

std::string where(std::size_t sample, double t) {
  char b[64];
  std::snprintf(b, sizeof b, "sample %zu (t %.3f s)", sample, t);
  return b;
}

}  // namespace

std::vector<CheckRobot> check_robots(const Job& job, const CellModel& cell) {
  if (job.robots.size() != cell.robots.size()) {
    throw std::runtime_error("the job has " + std::to_string(job.robots.size()) + " robots, cell '" + cell.name +
                             "' has " + std::to_string(cell.robots.size()));
  }
  std::vector<CheckRobot> out;
  for (const auto& jr : job.robots) {
    const CellRobot* cr = cell.find(jr.name);
    if (cr == nullptr) throw std::runtime_error("job robot '" + jr.name + "' is not in cell '" + cell.name + "'");
    if (cr->model.name != jr.model) {
      throw std::runtime_error("job robot '" + jr.name + "' is a " + jr.model + ", in cell '" + cell.name +
                               "' it is a " + cr->model.name);
    }
    CheckRobot r{jr.name, cr->model, jr.role == JobRole::kWelding ? RobotRole::kWelding : RobotRole::kTransfer,
                 to_pose(jr.base), jr.role == JobRole::kTransfer && cr->grasp.has_value()};
    r.model.tool = to_pose(jr.tool);
    out.push_back(std::move(r));
  }
  return out;
}

JobCheckReport check_job(const Job& job, const CellModel& cell, const CellMap& map, std::size_t every) {
  const CellChecker checker(cell, map, cell.collision, check_robots(job, cell));
  return check_job(job, checker, every);
}

JobCheckReport check_job(const Job& job, const CellChecker& checker, std::size_t every) {
  if (every < 1) throw std::runtime_error("check every N samples: N must be >= 1");
  const auto t0 = std::chrono::steady_clock::now();
  JobCheckReport rep;
  rep.samples = job.samples.size();
  rep.every = every;
  ClassBounds bounds = kExact;
  std::vector<Joints> q(job.robots.size());
  std::vector<std::size_t> picks;
  for (std::size_t k = 0; k < job.samples.size(); k += every) picks.push_back(k);
  // Always the last sample too (the robots back at home).
  if (!job.samples.empty() && picks.back() != job.samples.size() - 1) picks.push_back(job.samples.size() - 1);
  std::array<std::vector<CollisionSpan>, kPairClasses> open;
  std::size_t previous = std::numeric_limits<std::size_t>::max();
  CheckMemory memory;
  for (const std::size_t k : picks) {
    const JobSample& s = job.samples[k];
    if (s.robots.size() != q.size()) {
      throw std::runtime_error("job sample " + std::to_string(k) + " has " + std::to_string(s.robots.size()) +
                               " robots, the job header " + std::to_string(q.size()));
    }
    for (std::size_t r = 0; r < q.size(); ++r) q[r] = s.robots[r].q;
    const SampleClearance c = checker.check(q, to_pose(s.object.pose), bounds, memory);
    ++rep.checked;
    for (std::size_t i = 0; i < kPairClasses; ++i) {
      const Clearance& ci = c.closest[i];
      if (!std::isfinite(ci.distance) && !ci.collision) continue;
      ClassMinimum& m = rep.minimum[i];
      const bool take = !m.found || (ci.collision != m.clearance.collision ? ci.collision
                                                                         : ci.distance < m.clearance.distance);
      if (take) {
        m.found = true;
        m.sample = k;
        m.t = s.t;
        m.clearance = ci;
        bounds[i] = std::min(bounds[i], ci.distance);
      }
    }
    for (std::size_t i = 0; i < kPairClasses; ++i) {
      const Clearance& ci = c.closest[i];
      if (!ci.collision) continue;
      // Extend the pair's span when it collided at the previous checked sample too.
      bool extended = false;
      for (auto& span : open[i]) {
        if (span.first == ci.first && span.second == ci.second && span.last_sample == previous) {
          span.last_sample = k;
          span.t1 = s.t;
          if (ci.depth > span.depth) {
            span.depth = ci.depth;
            span.deepest_sample = k;
          }
          extended = true;
          break;
        }
      }
      if (!extended) {
        open[i].push_back(CollisionSpan{static_cast<PairClass>(i), ci.first, ci.second, k, k, s.t, s.t, ci.depth, k});
      }
    }
    previous = k;
    if (c.collision()) {
      ++rep.colliding;
      if (!rep.first_collision) {
        const PairClass pc = c.colliding_class();
        rep.first_collision = JobCollision{pc, k, s.t, c.closest[static_cast<std::size_t>(pc)]};
      }
    }
  }
  for (auto& o : open) rep.spans.insert(rep.spans.end(), o.begin(), o.end());
  std::stable_sort(rep.spans.begin(), rep.spans.end(),
                   [](const CollisionSpan& a, const CollisionSpan& b) { return a.first_sample < b.first_sample; });
  rep.pairs_measured = memory.measured;
  rep.pairs_skipped = memory.skipped;
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

std::string describe(const JobCollision& c, const CollisionSettings& settings) {
  const double m = c.pair_class == PairClass::kWorkpiece && c.clearance.second != "map" ? settings.workpiece_margin
                                                                                        : settings.margin;
  std::string s = std::string(to_string(c.pair_class)) + " collision: " + c.clearance.first + " - " +
                  c.clearance.second + " at " + where(c.sample, c.t) + ", distance " + metres(c.clearance.distance) +
                  " m";
  if (m > 0.0) s += " (margin " + metres(m) + " m)";
  return s;
}

std::string describe(const ClassMinimum& m) {
  if (!m.found) return "no pairs";
  return metres(m.clearance.distance) + " m  " + m.clearance.first + " - " + m.clearance.second + "  at " +
         where(m.sample, m.t);
}

}  // namespace coweld

namespace coweld {

std::string describe(const CollisionSpan& s) {
  char b[96];
  std::snprintf(b, sizeof b, "samples %zu-%zu (t %.3f-%.3f s)", s.first_sample, s.last_sample, s.t0, s.t1);
  std::string d;
  if (s.depth > 0.0) {
    char c[64];
    std::snprintf(c, sizeof c, ", overlap up to %.4f m at sample %zu", s.depth, s.deepest_sample);
    d = c;
  }
  return std::string(to_string(s.pair_class)) + " " + s.first + " - " + s.second + "  " + b + d;
}

}  // namespace coweld
