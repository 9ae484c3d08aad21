#include "host/view/scene_model.hpp"

#include "common/math/opw_kinematics.hpp"
#include "host/map/collision.hpp"
#include "host/plan/seam.hpp"

#include <octomap/OcTree.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <tuple>

namespace coweld::view {
namespace {

using json = nlohmann::json;

json vec(const Vec3& v) { return json::array({v.x(), v.y(), v.z()}); }

json pose_json(const Pose& p) {
  const Quat q(p.linear());
  return {{"p", vec(p.translation())}, {"q", json::array({q.w(), q.x(), q.y(), q.z()})}};
}

/// v rounded to a multiple of `step` (what the page needs of a measured value or a path).
double rounded(double v, double step) { return std::round(v / step) * step; }

json rounded_array(const std::vector<double>& v, double step) {
  json a = json::array();
  for (const double x : v) a.push_back(std::isfinite(x) ? json(rounded(x, step)) : json(nullptr));
  return a;
}

/// Integers of `quantum` as second differences, n_k - 2 n_(k-1) + n_(k-2) (n_(-1) = n_(-2) = 0):
/// exact, and for a smooth motion mostly one or two digits (40 % smaller than first
/// differences on the paper job).
class DeltaSeries {
 public:
  explicit DeltaSeries(double quantum) : quantum_(quantum) {}
  void push(double v) {
    const long long n = std::llround(v / quantum_);
    out_.push_back(n - 2 * last_ + before_);
    before_ = last_;
    last_ = n;
  }
  json take() { return std::move(out_); }

 private:
  double quantum_;
  long long last_ = 0, before_ = 0;
  json out_ = json::array();
};

double tool_radius(const CellModel& cell, const CheckRobot& r) {
  return r.role == RobotRole::kWelding ? cell.collision.torch_radius : cell.collision.gripper_radius;
}

json robot_json(const CellModel& cell, const JobRobot& jr, const CheckRobot& r) {
  const OpwParameters& o = r.model.opw;
  json capsules = json::array();
  for (std::size_t i = 0; i < r.model.capsules.size(); ++i) {
    const LinkCapsule& c = r.model.capsules[i];
    capsules.push_back({{"link", c.link}, {"p0", vec(c.p0)}, {"p1", vec(c.p1)}, {"r", c.radius},
                        {"label", r.name + "/link" + std::to_string(c.link) + "#" + std::to_string(i)}});
  }
  // The tool capsule in the flange frame: the same construction as the check's, from an
  // identity flange (collision.hpp tool_capsule()).
  const double radius = tool_radius(cell, r);
  const PosedCapsule tool = tool_capsule(r.name, Pose::Identity(), r.model.tool, radius);
  json joints_lower = json::array(), joints_upper = json::array(), home = json::array();
  for (int i = 0; i < kAxes; ++i) {
    joints_lower.push_back(jr.limits.lower[i]);
    joints_upper.push_back(jr.limits.upper[i]);
    home.push_back(jr.home[i]);
  }
  return {{"name", r.name},
          {"role", to_string(jr.role)},
          {"model", jr.model},
          {"grips", r.grips},
          {"base", pose_json(r.base)},
          {"opw",
           {{"a1", o.a1}, {"a2", o.a2}, {"b", o.b}, {"c1", o.c1}, {"c2", o.c2}, {"c3", o.c3}, {"c4", o.c4},
            {"offsets", o.offsets}, {"signs", o.sign_corrections}}},
          {"flange", pose_json(r.model.flange)},
          {"tool", pose_json(r.model.tool)},
          {"capsules", capsules},
          {"tool_capsule", {{"p0", vec(tool.p0)}, {"p1", vec(tool.p1)}, {"r", radius}, {"label", tool.label()}}},
          {"lower", joints_lower},
          {"upper", joints_upper},
          {"home", home}};
}

json samples_json(const Job& job) {
  const std::size_t nr = job.robots.size();
  std::vector<std::vector<DeltaSeries>> q(nr, std::vector<DeltaSeries>(kAxes, DeltaSeries(kJointQuantum)));
  std::vector<DeltaSeries> p(3, DeltaSeries(kPositionQuantum));
  std::vector<DeltaSeries> r(4, DeltaSeries(kQuaternionQuantum));
  for (const JobSample& s : job.samples) {
    for (std::size_t i = 0; i < nr; ++i) {
      for (int a = 0; a < kAxes; ++a) q[i][static_cast<std::size_t>(a)].push(s.robots[i].q[a]);
    }
    const Vec3& op = s.object.pose.position;
    const Quat& oq = s.object.pose.rotation;
    for (int a = 0; a < 3; ++a) p[static_cast<std::size_t>(a)].push(op[a]);
    r[0].push(oq.w());
    r[1].push(oq.x());
    r[2].push(oq.y());
    r[3].push(oq.z());
  }
  json jq = json::array();
  for (auto& robot : q) {
    json axes = json::array();
    for (auto& a : robot) axes.push_back(a.take());
    jq.push_back(std::move(axes));
  }
  json jp = json::array(), jr = json::array();
  for (auto& a : p) jp.push_back(a.take());
  for (auto& a : r) jr.push_back(a.take());
  return {{"count", job.samples.size()},
          {"t0", job.samples.empty() ? 0.0 : job.samples.front().t},
          {"period", job.header.period},
          {"joint_quantum", kJointQuantum},
          {"position_quantum", kPositionQuantum},
          {"quaternion_quantum", kQuaternionQuantum},
          {"q", std::move(jq)},
          {"object_p", std::move(jp)},
          {"object_q", std::move(jr)}};
}

double sample_time(const Job& job, std::size_t k) { return job.samples.at(k).t; }

/// [first, last] sample spans: the arc on, and the closed chain (every transfer robot grasped).
json phases_json(const Job& job) {
  json phases = json::array();
  std::size_t transfer = 0;
  for (const auto& r : job.robots) transfer += r.role == JobRole::kTransfer ? 1 : 0;
  const std::size_t last = job.samples.empty() ? 0 : job.samples.size() - 1;
  std::size_t grasped = 0;
  long chain_from = -1, arc_from = -1;
  auto add = [&](const char* name, long from, std::size_t to) {
    phases.push_back({{"name", name}, {"first", from}, {"last", to},
                      {"t0", sample_time(job, static_cast<std::size_t>(from))}, {"t1", sample_time(job, to)}});
  };
  for (const JobEvent& e : job.events) {
    const std::size_t k = std::min<std::size_t>(e.sample, last);
    switch (e.kind) {
      case JobEventKind::kGrasp:
        if (++grasped == transfer && chain_from < 0) chain_from = static_cast<long>(k);
        break;
      case JobEventKind::kRelease:
        if (chain_from >= 0) add("closed chain", chain_from, k);
        chain_from = -1;
        grasped = grasped > 0 ? grasped - 1 : 0;
        break;
      case JobEventKind::kArcOn:
        if (arc_from < 0) arc_from = static_cast<long>(k);
        break;
      case JobEventKind::kArcOff:
        if (arc_from >= 0) add("arc on", arc_from, k);
        arc_from = -1;
        break;
      case JobEventKind::kSegmentStart:
      case JobEventKind::kSegmentEnd:
        break;
    }
  }
  if (chain_from >= 0) add("closed chain", chain_from, last);
  if (arc_from >= 0) add("arc on", arc_from, last);
  return phases;
}

/// The planner's steps as the events bound them (host/plan/planner.cpp): approach up to the
/// first grasp, grasp up to the first arc on, weld to the last arc off, release to the last
/// release, retreat to the end. Empty when the job has no grasp or no arc.
json steps_json(const Job& job) {
  json steps = json::array();
  if (job.samples.empty()) return steps;
  const long last = static_cast<long>(job.samples.size()) - 1;
  long grasp = -1, arc_on = -1, arc_off = -1, release = -1;
  for (const JobEvent& e : job.events) {
    const long k = std::min<long>(static_cast<long>(e.sample), last);
    if (e.kind == JobEventKind::kGrasp && grasp < 0) grasp = k;
    if (e.kind == JobEventKind::kArcOn && arc_on < 0) arc_on = k;
    if (e.kind == JobEventKind::kArcOff) arc_off = k;
    if (e.kind == JobEventKind::kRelease) release = k;
  }
  if (grasp < 0 || arc_on < grasp || arc_off < arc_on || release < arc_off) return steps;
  const std::array<std::tuple<const char*, long, long>, 5> bounds{{{"approach", 0, grasp - 1},
                                                                   {"grasp", grasp, arc_on - 1},
                                                                   {"weld", arc_on, arc_off},
                                                                   {"release", arc_off + 1, release},
                                                                   {"retreat", release + 1, last}}};
  for (const auto& [name, first, end] : bounds) {
    if (end >= first) steps.push_back({{"name", name}, {"first", first}, {"last", end}});
  }
  return steps;
}

json events_json(const Job& job) {
  json events = json::array();
  for (const JobEvent& e : job.events) {
    const std::size_t k = std::min<std::size_t>(e.sample, job.samples.empty() ? 0 : job.samples.size() - 1);
    events.push_back({{"sample", e.sample},
                      {"t", job.samples.empty() ? 0.0 : sample_time(job, k)},
                      {"kind", to_string(e.kind)},
                      {"robot", e.robot < job.robots.size() ? json(job.robots[e.robot].name) : json(nullptr)}});
  }
  return events;
}

/// Each welding robot's TCP in the world while the arc is on (every sample of those spans,
/// thinned to at most ~3000 points a robot), rounded to 0.1 mm.
json torch_path_json(const Job& job, const std::vector<CheckRobot>& robots, const json& phases) {
  std::vector<std::pair<std::size_t, std::size_t>> arc;
  std::size_t total = 0;
  for (const auto& p : phases) {
    if (p["name"] == "arc on") {
      arc.emplace_back(p["first"].get<std::size_t>(), p["last"].get<std::size_t>());
      total += arc.back().second - arc.back().first + 1;
    }
  }
  const std::size_t stride = std::max<std::size_t>(1, (total + 2999) / 3000);
  json paths = json::array();
  for (std::size_t r = 0; r < robots.size(); ++r) {
    if (robots[r].role != RobotRole::kWelding) continue;
    json samples = json::array(), points = json::array();
    for (const auto& [a, b] : arc) {
      for (std::size_t k = a; k <= b; k += stride) {
        const Vec3 p = (robots[r].base * tool_pose(robots[r].model, job.samples[k].robots[r].q)).translation();
        samples.push_back(k);
        for (int i = 0; i < 3; ++i) points.push_back(rounded(p[i], 1e-4));
      }
    }
    paths.push_back({{"robot", robots[r].name}, {"samples", samples}, {"points", points}, {"stride", stride}});
  }
  return paths;
}

json workpiece_json(const CellModel& cell) {
  json pipes = json::array();
  for (const auto& s : CellChecker::pipe_solids(cell.workpiece)) {
    pipes.push_back({{"label", s.label}, {"centre", pose_json(s.centre)}, {"radius", s.radius}, {"length", s.length}});
  }
  const Seam seam(cell.workpiece.pipe_a.radius, cell.workpiece.pipe_b.radius);
  json points = json::array();
  constexpr int kSeamPoints = 180;
  for (int i = 0; i <= kSeamPoints; ++i) points.push_back(vec(seam.point(2.0 * kPi * i / kSeamPoints)));
  json segments = json::array();
  for (const auto& s : cell.process.segments) segments.push_back(json::array({s.theta0, s.theta1}));
  return {{"pipes", pipes}, {"seam", points}, {"segments", segments}, {"wall", cell.workpiece.wall}};
}

json obstacles_json(const CellModel& cell) {
  json out = json::array();
  for (const auto& o : cell.obstacles) {
    out.push_back({{"name", o.name}, {"shape", o.shape == ShapeKind::kBox ? "box" : "cylinder"}, {"pose", pose_json(o.pose)},
                   {"size", vec(o.size)}, {"radius", o.radius}, {"length", o.length}});
  }
  return out;
}

json part(const std::string& label) { return label; }

json clearance_json(const Clearance& c) {
  const bool points = !c.collision || c.distance > 0.0;
  return {{"distance", c.distance}, {"collision", c.collision}, {"depth", c.depth}, {"first", part(c.first)},
          {"second", part(c.second)}, {"points", points && std::isfinite(c.distance) && c.distance > 0.0},
          {"point_first", vec(c.point_first)}, {"point_second", vec(c.point_second)}};
}

json check_json(const JobCheckReport& r) {
  json classes = json::array();
  for (std::size_t i = 0; i < kPairClasses; ++i) {
    const ClassMinimum& m = r.minimum[i];
    json c = {{"class", to_string(static_cast<PairClass>(i))}, {"found", m.found}};
    if (m.found) {
      c["sample"] = m.sample;
      c["t"] = m.t;
      c["clearance"] = clearance_json(m.clearance);
    }
    classes.push_back(std::move(c));
  }
  json spans = json::array();
  for (const auto& s : r.spans) {
    spans.push_back({{"class", to_string(s.pair_class)}, {"first", s.first}, {"second", s.second},
                     {"first_sample", s.first_sample}, {"last_sample", s.last_sample}, {"t0", s.t0}, {"t1", s.t1},
                     {"depth", s.depth}, {"deepest_sample", s.deepest_sample}});
  }
  return {{"samples", r.samples}, {"checked", r.checked}, {"every", r.every}, {"colliding", r.colliding},
          {"seconds", r.seconds}, {"collision", r.collision()}, {"classes", classes}, {"spans", spans}};
}

json map_json(const CellMap& map, const std::string& file, std::size_t max_voxels) {
  struct Leaf {
    double x, y, z, size;
  };
  std::vector<Leaf> leaves;
  const octomap::OcTree& tree = map.tree();
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    if (!tree.isNodeOccupied(*it)) continue;
    const octomap::point3d c = it.getCoordinate();
    leaves.push_back({static_cast<double>(c.x()), static_cast<double>(c.y()), static_cast<double>(c.z()), it.getSize()});
  }
  const std::size_t total = leaves.size();
  // The largest first: a capped map still shows its big blocks (obstacles, filled space).
  std::stable_sort(leaves.begin(), leaves.end(), [](const Leaf& a, const Leaf& b) { return a.size > b.size; });
  if (leaves.size() > max_voxels) leaves.resize(max_voxels);
  json flat = json::array();
  for (const Leaf& l : leaves) {
    for (const double v : {l.x, l.y, l.z, l.size}) flat.push_back(rounded(v, 1e-5));
  }
  return {{"file", file}, {"resolution", map.resolution()}, {"occupied_leaves", total}, {"drawn", leaves.size()},
          {"cap", max_voxels}, {"voxels", flat}};
}

json trace_json(const Trace& tr) {
  json force = json::array(), error = json::array(), joints = json::array();
  for (std::size_t a = 0; a < tr.force.size(); ++a) {
    force.push_back(rounded_array(tr.force[a], 1e-4));
    error.push_back(rounded_array(tr.force_error.at(a), 1e-4));
  }
  for (const auto& robot : tr.joints) {
    std::vector<double> flat;
    flat.reserve(robot.size() * 6);
    for (const auto& q : robot) flat.insert(flat.end(), q.begin(), q.end());
    joints.push_back(rounded_array(flat, 1e-6));
  }
  return {{"source", tr.source}, {"kind", tr.kind}, {"note", tr.note}, {"t", rounded_array(tr.t, 1e-4)},
          {"force_robots", tr.force_robots}, {"force", force}, {"force_error", error}, {"joints", joints}};
}

json reference_json(const CellModel& cell, const Job& job, const std::vector<CheckRobot>& robots,
                    const JobCheckReport* check) {
  json out = json::array();
  for (const std::size_t k : reference_samples(job, check)) {
    const JobSample& s = job.samples[k];
    json q = json::array(), capsules = json::array();
    for (std::size_t r = 0; r < robots.size(); ++r) {
      q.push_back(json::array());
      for (int a = 0; a < kAxes; ++a) q.back().push_back(s.robots[r].q[a]);
      std::vector<PosedCapsule> shapes = posed_capsules(robots[r].name, robots[r].model, robots[r].base, s.robots[r].q);
      shapes.push_back(tool_capsule(robots[r].name, robots[r].model, robots[r].base, s.robots[r].q, tool_radius(cell, robots[r])));
      for (const PosedCapsule& c : shapes) {
        capsules.push_back({{"robot", r}, {"index", c.index}, {"label", c.label()}, {"p0", vec(c.p0)}, {"p1", vec(c.p1)}});
      }
    }
    out.push_back({{"sample", k}, {"t", s.t}, {"q", q}, {"object", pose_json(to_pose(s.object.pose))}, {"capsules", capsules}});
  }
  return out;
}

}  // namespace

std::vector<std::size_t> reference_samples(const Job& job, const JobCheckReport* check) {
  std::vector<std::size_t> out;
  if (job.samples.empty()) return out;
  const std::size_t last = job.samples.size() - 1;
  auto add = [&](std::size_t k) {
    k = std::min(k, last);
    if (std::find(out.begin(), out.end(), k) == out.end()) out.push_back(k);
  };
  add(0);
  std::size_t mid = last / 2;
  for (std::size_t i = 0; i < job.events.size(); ++i) {
    if (job.events[i].kind != JobEventKind::kArcOn) continue;
    for (std::size_t j = i + 1; j < job.events.size(); ++j) {
      if (job.events[j].kind == JobEventKind::kArcOff) {
        mid = (static_cast<std::size_t>(job.events[i].sample) + job.events[j].sample) / 2;
        break;
      }
    }
    break;
  }
  add(mid);
  if (check != nullptr) {
    for (const ClassMinimum& m : check->minimum) {
      if (m.found) add(m.sample);
    }
  }
  return out;
}

std::vector<double> decode_series(const nlohmann::json& deltas, double quantum) {
  std::vector<double> out;
  out.reserve(deltas.size());
  long long step = 0, n = 0;  // first difference, value
  for (const auto& d : deltas) {
    step += d.get<long long>();
    n += step;
    out.push_back(static_cast<double>(n) * quantum);
  }
  return out;
}

nlohmann::json scene_model(const SceneInputs& in) {
  if (in.job == nullptr || in.cell == nullptr || in.robots == nullptr) {
    throw std::invalid_argument("scene_model: the job, its cell and its robots are required");
  }
  const Job& job = *in.job;
  const CellModel& cell = *in.cell;
  const std::vector<CheckRobot>& robots = *in.robots;
  if (robots.size() != job.robots.size()) {
    throw std::invalid_argument("scene_model: " + std::to_string(robots.size()) + " robots given for a job of " +
                                std::to_string(job.robots.size()));
  }
  json jr = json::array();
  for (std::size_t i = 0; i < robots.size(); ++i) {
    if (robots[i].name != job.robots[i].name) {
      throw std::invalid_argument("scene_model: robot " + std::to_string(i) + " is '" + robots[i].name + "', the job's '" +
                                  job.robots[i].name + "'");
    }
    jr.push_back(robot_json(cell, job.robots[i], robots[i]));
  }
  for (std::size_t k = 0; k < job.samples.size(); ++k) {
    if (job.samples[k].robots.size() != robots.size()) {
      throw std::invalid_argument("scene_model: sample " + std::to_string(k) + " has " +
                                  std::to_string(job.samples[k].robots.size()) + " robots");
    }
  }
  json phases = phases_json(job);
  json scene = {{"format", kSceneFormat},
                {"title", in.title},
                {"job",
                 {{"cell", job.header.cell_name},
                  {"created_by", job.header.created_by},
                  {"period", job.header.period},
                  {"seed", job.header.planner_seed},
                  {"robots", job.robots.size()},
                  {"samples", job.samples.size()},
                  {"events", job.events.size()},
                  {"duration", job.samples.empty() ? 0.0 : job.samples.back().t - job.samples.front().t}}},
                {"cell", {{"name", cell.name}, {"description", cell.description}}},
                {"bounds", {{"min", vec(cell.bounds.min)}, {"max", vec(cell.bounds.max)}}},
                {"robots", std::move(jr)},
                {"workpiece", workpiece_json(cell)},
                {"obstacles", obstacles_json(cell)},
                {"samples", samples_json(job)},
                {"events", events_json(job)},
                {"torch_path", torch_path_json(job, robots, phases)},
                {"phases", std::move(phases)},
                {"steps", steps_json(job)},
                {"reference", reference_json(cell, job, robots, in.check)}};
  scene["check"] = in.check != nullptr ? check_json(*in.check) : json(nullptr);
  scene["map"] = in.map != nullptr ? map_json(*in.map, in.map_file, in.max_voxels) : json(nullptr);
  scene["trace"] = in.trace != nullptr ? trace_json(*in.trace) : json(nullptr);
  return scene;
}

}  // namespace coweld::view
