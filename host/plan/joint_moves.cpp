#include "host/plan/joint_moves.hpp"

#include "host/plan/time_law.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace coweld::plan {
namespace {

constexpr double kMoveSpeedFraction = 0.5;

// The per-robot samples of one combination: the start, the path, the tail; robots that finish
// first hold at their end (for a reversed move: wait at their start).
std::vector<std::vector<Joints>> assemble(const std::vector<MoveRequest>& robots,
                                          const std::vector<std::vector<JointPath>>& paths,
                                          const std::vector<std::size_t>& choice, double dt) {
  std::vector<std::vector<Joints>> q(robots.size());
  std::size_t n = 0;
  for (std::size_t r = 0; r < robots.size(); ++r) {
    const MoveRequest& m = robots[r];
    std::vector<Joints> s{m.from};
    for (const Joints& j : path_samples(*m.model, m.from, paths[r][choice[r]], m.to, dt)) s.push_back(j);
    s.insert(s.end(), m.tail.begin(), m.tail.end());
    n = std::max(n, s.size());
    q[r] = std::move(s);
  }
  for (auto& s : q)
    while (s.size() < n) s.push_back(s.back());
  return q;
}

// A path run backwards: what moves first moves last.
std::string reversed_name(const std::string& name) {
  if (name == "J1 first") return "J1 last";
  if (name == "J1 last") return "J1 first";
  if (name == "wrist first") return "arm first";
  if (name == "arm first") return "wrist first";
  return name;
}

}  // namespace

std::vector<Joints> joint_move(const RobotModel& m, const Joints& a, const Joints& b, double dt) {
  const Joints d = b - a;
  const double dmax = d.cwiseAbs().maxCoeff();
  if (dmax < 1e-12) return {};
  double v = std::numeric_limits<double>::infinity(), acc = v;
  for (int j = 0; j < kAxes; ++j) {
    if (std::abs(d[j]) < 1e-12) continue;
    v = std::min(v, kMoveSpeedFraction * m.limits.max_velocity[j] / std::abs(d[j]));
    acc = std::min(acc, kMoveSpeedFraction * m.limits.max_acceleration[j] / std::abs(d[j]));
  }
  SCurve law(1.0, {v, acc, 10.0 * acc});
  const double T = std::ceil(law.duration() / dt - 1e-9) * dt;
  law = law.stretched(T);
  std::vector<Joints> out;
  const long n = std::lround(T / dt);
  for (long k = 1; k <= n; ++k) out.push_back(a + law.at(static_cast<double>(k) * dt).s * d);
  out.back() = b;
  return out;
}

std::vector<JointPath> candidate_paths(const Joints& a, const Joints& b) {
  const auto mix = [&](std::initializer_list<int> from_b) {
    Joints v = a;
    for (const int j : from_b) v[j] = b[j];
    return v;
  };
  std::vector<JointPath> out{{"straight", {}},
                             {"J1 first", {mix({0})}},
                             {"J1 last", {mix({1, 2, 3, 4, 5})}},
                             {"wrist first", {mix({3, 4, 5})}},
                             {"arm first", {mix({0, 1, 2})}}};
  // Drop candidates whose via equals an end (the path is then the straight one).
  std::vector<JointPath> kept;
  for (auto& p : out) {
    const bool degenerate = std::any_of(p.via.begin(), p.via.end(), [&](const Joints& v) {
      return (v - a).cwiseAbs().maxCoeff() < 1e-9 || (v - b).cwiseAbs().maxCoeff() < 1e-9;
    });
    if (p.via.empty() || !degenerate) kept.push_back(std::move(p));
  }
  return kept;
}

std::vector<Joints> path_samples(const RobotModel& m, const Joints& a, const JointPath& path, const Joints& b,
                                 double dt) {
  std::vector<Joints> out;
  Joints at = a;
  for (const Joints& v : path.via) {
    for (const Joints& j : joint_move(m, at, v, dt)) out.push_back(j);
    at = v;
  }
  for (const Joints& j : joint_move(m, at, b, dt)) out.push_back(j);
  return out;
}

std::string MotionCollision::describe() const {
  return std::string(to_string(pair_class)) + " collision " + clearance.first + " - " + clearance.second +
         " at move sample " + std::to_string(sample);
}

std::optional<MotionCollision> first_collision(const CellChecker& checker, const std::vector<std::vector<Joints>>& q,
                                               const Pose& object) {
  return first_collision(checker, q, std::vector<Pose>{object});
}

std::optional<MotionCollision> first_collision(const CellChecker& checker, const std::vector<std::vector<Joints>>& q,
                                               const std::vector<Pose>& object) {
  if (q.size() != checker.robots().size()) throw std::runtime_error("motion check: robot count differs from the cell's");
  const std::size_t n = q.empty() ? 0 : q.front().size();
  for (const auto& s : q) {
    if (s.size() != n) throw std::runtime_error("motion check: the robots' sample counts differ");
  }
  if (object.size() != 1 && object.size() != n) {
    throw std::runtime_error("motion check: " + std::to_string(object.size()) + " object poses for " +
                             std::to_string(n) + " samples");
  }
  constexpr ClassBounds kCollisionsOnly{0.0, 0.0, 0.0, 0.0};
  CheckMemory memory;
  std::vector<Joints> at(q.size());
  for (std::size_t k = 0; k < n; ++k) {
    for (std::size_t r = 0; r < q.size(); ++r) at[r] = q[r][k];
    const SampleClearance c = checker.check(at, object.size() == 1 ? object.front() : object[k], kCollisionsOnly, memory);
    if (c.collision()) {
      const PairClass pc = c.colliding_class();
      return MotionCollision{k, pc, c.closest[static_cast<std::size_t>(pc)]};
    }
  }
  return std::nullopt;
}

MoveResult move_search(const CellChecker* checker, const std::vector<MoveRequest>& robots, const Pose& object,
                       double dt) {
  if (checker != nullptr && robots.size() != checker->robots().size()) {
    throw std::runtime_error("move search: robot count differs from the cell's");
  }
  std::vector<std::vector<JointPath>> paths(robots.size());
  for (std::size_t r = 0; r < robots.size(); ++r) {
    if (robots[r].model == nullptr) throw std::runtime_error("move search: robot " + std::to_string(r) + " has no model");
    paths[r] = candidate_paths(robots[r].from, robots[r].to);
  }
  // Every combination, fewest changed robots first (then in candidate order).
  std::vector<std::vector<std::size_t>> combos{{}};
  for (std::size_t r = 0; r < robots.size(); ++r) {
    std::vector<std::vector<std::size_t>> next;
    for (const auto& c : combos)
      for (std::size_t i = 0; i < paths[r].size(); ++i) {
        auto d = c;
        d.push_back(i);
        next.push_back(std::move(d));
      }
    combos = std::move(next);
  }
  const auto changed = [](const std::vector<std::size_t>& c) { return std::count_if(c.begin(), c.end(), [](std::size_t i) { return i != 0; }); };
  std::stable_sort(combos.begin(), combos.end(), [&](const auto& x, const auto& y) { return changed(x) < changed(y); });

  const auto oriented = [&](std::vector<std::vector<Joints>> q) {
    bool any_reverse = false;
    for (const auto& m : robots) any_reverse = any_reverse || m.reverse;
    if (any_reverse)
      for (auto& s : q) std::reverse(s.begin(), s.end());
    return q;
  };
  MoveResult result;
  // When the motion's own start or end collides, no path between them can be clear.
  if (checker != nullptr) {
    std::vector<std::vector<Joints>> q = oriented(assemble(robots, paths, combos.front(), dt));
    std::vector<std::vector<Joints>> ends(q.size());
    for (std::size_t r = 0; r < q.size(); ++r) ends[r] = {q[r].front(), q[r].back()};
    if (std::optional<MotionCollision> hit = first_collision(*checker, ends, object)) {
      hit->sample = hit->sample == 0 ? 0 : q.front().size() - 1;
      result.q = std::move(q);
      result.collision = hit;
      result.tried = 1;
      result.end_collides = true;
      for (std::size_t r = 0; r < robots.size(); ++r) result.path_names.push_back(paths[r].front().name);
      return result;
    }
  }
  for (const auto& choice : combos) {
    std::vector<std::vector<Joints>> q = oriented(assemble(robots, paths, choice, dt));
    const bool first = &choice == &combos.front();
    std::optional<MotionCollision> hit;
    if (checker != nullptr) {
      ++result.tried;
      hit = first_collision(*checker, q, object);
    }
    if (!hit || first) {
      result.q = std::move(q);
      result.collision = hit;
      result.path_names.clear();
      for (std::size_t r = 0; r < robots.size(); ++r) {
        result.path_names.push_back(robots[r].reverse ? reversed_name(paths[r][choice[r]].name)
                                                      : paths[r][choice[r]].name);
      }
      if (!hit) {
        result.collision.reset();
        return result;
      }
    }
  }
  return result;  // the all-straight motion and its collision
}

}  // namespace coweld::plan
