// host/view/scene_model: the scene `coweld view` draws, from the build's paper job. Counts, the
// coded samples against the job, and the page's kinematic chain (rebuilt here from the scene's
// numbers alone, as viewer.js nests its frames) against the collision check's capsules.
#include "host/view/scene_model.hpp"

#include "common/math/opw_kinematics.hpp"
#include "host/map/collision.hpp"
#include "host/map/job_check.hpp"
#include "host/view/view_trace.hpp"
#include "support/paper_job.hpp"
#include "support/temp_dir.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

namespace coweld {
namespace {

using nlohmann::json;

Vec3 vec_of(const json& a) { return Vec3(a[0].get<double>(), a[1].get<double>(), a[2].get<double>()); }

Pose pose_of(const json& p) {
  const json& q = p["q"];
  return make_pose(Quat(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>()), vec_of(p["p"]));
}

/// The page's chain (viewer.js setJoints and its nested frames) from the scene's robot entry:
/// link frames 0..6 in the world, then the flange.
std::array<Pose, 8> page_frames(const json& robot, const Joints& q) {
  const json& o = robot["opw"];
  std::array<double, 6> t{};
  for (int a = 0; a < 6; ++a) t[a] = o["signs"][a].get<int>() * q[a] - o["offsets"][a].get<double>();
  std::array<Pose, 8> f;
  f[0] = pose_of(robot["base"]);
  f[1] = f[0] * rotation(rot_z(t[0]));
  f[2] = f[1] * make_pose(rot_y(t[1]), Vec3(o["a1"].get<double>(), o["b"].get<double>(), o["c1"].get<double>()));
  f[3] = f[2] * make_pose(rot_y(t[2]), Vec3(0.0, 0.0, o["c2"].get<double>()));
  f[4] = f[3] * make_pose(rot_z(t[3]), Vec3(o["a2"].get<double>(), 0.0, o["c3"].get<double>()));
  f[5] = f[4] * rotation(rot_y(t[4]));
  f[6] = f[5] * make_pose(rot_z(t[5]), Vec3(0.0, 0.0, o["c4"].get<double>()));
  f[7] = f[6] * pose_of(robot["flange"]);
  return f;
}

Joints joints_of(const json& a) {
  Joints q;
  for (int i = 0; i < 6; ++i) q[i] = a[i].get<double>();
  return q;
}

struct Paper {
  const Job& job = test::paper_job();
  const CellModel& cell = test::paper_cell();
  std::vector<CheckRobot> robots = check_robots(job, cell);
  json scene_without_check() const {
    view::SceneInputs in;
    in.job = &job;
    in.cell = &cell;
    in.robots = &robots;
    in.title = "paper";
    return view::scene_model(in);
  }
};

TEST(SceneModel, CountsAreTheJobs) {
  const Paper p;
  const json s = p.scene_without_check();
  EXPECT_EQ(s["format"], view::kSceneFormat);
  ASSERT_EQ(s["robots"].size(), p.job.robots.size());
  EXPECT_EQ(s["job"]["samples"].get<std::size_t>(), p.job.samples.size());
  EXPECT_EQ(s["samples"]["count"].get<std::size_t>(), p.job.samples.size());
  EXPECT_EQ(s["events"].size(), p.job.events.size());
  for (std::size_t r = 0; r < p.job.robots.size(); ++r) {
    EXPECT_EQ(s["robots"][r]["name"], p.job.robots[r].name);
    EXPECT_EQ(s["robots"][r]["capsules"].size(), p.robots[r].model.capsules.size());
    ASSERT_EQ(s["samples"]["q"][r].size(), 6u);
    for (const auto& axis : s["samples"]["q"][r]) EXPECT_EQ(axis.size(), p.job.samples.size());
  }
  EXPECT_EQ(s["check"], nullptr);
  EXPECT_EQ(s["map"], nullptr);
  EXPECT_EQ(s["trace"], nullptr);
  // The paper job welds once: an arc-on phase between its arc events, inside the closed chain.
  std::size_t arc_on = 0, arc_off = 0;
  for (const auto& e : p.job.events) {
    if (e.kind == JobEventKind::kArcOn) arc_on = e.sample;
    if (e.kind == JobEventKind::kArcOff) arc_off = e.sample;
  }
  ASSERT_GT(arc_off, arc_on);
  const auto arc = std::find_if(s["phases"].begin(), s["phases"].end(), [](const json& ph) { return ph["name"] == "arc on"; });
  const auto chain = std::find_if(s["phases"].begin(), s["phases"].end(), [](const json& ph) { return ph["name"] == "closed chain"; });
  ASSERT_NE(arc, s["phases"].end());
  ASSERT_NE(chain, s["phases"].end());
  EXPECT_EQ((*arc)["first"].get<std::size_t>(), arc_on);
  EXPECT_EQ((*arc)["last"].get<std::size_t>(), arc_off);
  EXPECT_LT((*chain)["first"].get<std::size_t>(), arc_on);
  EXPECT_GT((*chain)["last"].get<std::size_t>(), arc_off);
  // The planner's steps, contiguous from the first sample to the last, the weld between the arc events.
  const json& steps = s["steps"];
  ASSERT_EQ(steps.size(), 5u);
  const char* names[] = {"approach", "grasp", "weld", "release", "retreat"};
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(steps[i]["name"], names[i]);
    EXPECT_EQ(steps[i]["first"].get<std::size_t>(), i == 0 ? 0 : steps[i - 1]["last"].get<std::size_t>() + 1);
  }
  EXPECT_EQ(steps[4]["last"].get<std::size_t>(), p.job.samples.size() - 1);
  EXPECT_EQ(steps[2]["first"].get<std::size_t>(), arc_on);
  EXPECT_EQ(steps[2]["last"].get<std::size_t>(), arc_off);
  // The torch path: the welding robot's TCP at its samples, to its 0.1 mm rounding.
  ASSERT_EQ(s["torch_path"].size(), 1u);
  const json& tp = s["torch_path"][0];
  ASSERT_EQ(tp["points"].size(), 3 * tp["samples"].size());
  ASSERT_GT(tp["samples"].size(), 100u);
  const std::size_t welder = 2;
  ASSERT_EQ(p.job.robots[welder].role, JobRole::kWelding);
  for (std::size_t i = 0; i < tp["samples"].size(); i += 97) {
    const std::size_t k = tp["samples"][i].get<std::size_t>();
    EXPECT_GE(k, arc_on);
    EXPECT_LE(k, arc_off);
    const Vec3 tcp = (p.robots[welder].base * tool_pose(p.robots[welder].model, p.job.samples[k].robots[welder].q)).translation();
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(tp["points"][3 * i + a].get<double>(), tcp[a], 0.5e-4 + 1e-12);
  }
}

TEST(SceneModel, SamplesDecodeToTheJobWithinTheirQuanta) {
  const Paper p;
  const json s = p.scene_without_check();
  for (std::size_t r = 0; r < p.job.robots.size(); ++r) {
    for (int a = 0; a < 6; ++a) {
      const std::vector<double> q = view::decode_series(s["samples"]["q"][r][a], view::kJointQuantum);
      ASSERT_EQ(q.size(), p.job.samples.size());
      double worst = 0.0;
      for (std::size_t k = 0; k < q.size(); ++k) worst = std::max(worst, std::abs(q[k] - p.job.samples[k].robots[r].q[a]));
      EXPECT_LE(worst, 0.5 * view::kJointQuantum + 1e-12) << "robot " << r << " axis " << a;
    }
  }
  for (int a = 0; a < 3; ++a) {
    const std::vector<double> x = view::decode_series(s["samples"]["object_p"][a], view::kPositionQuantum);
    for (std::size_t k = 0; k < x.size(); k += 101) {
      EXPECT_NEAR(x[k], p.job.samples[k].object.pose.position[a], 0.5 * view::kPositionQuantum + 1e-12);
    }
  }
  const std::vector<double> w = view::decode_series(s["samples"]["object_q"][0], view::kQuaternionQuantum);
  EXPECT_NEAR(w.back(), p.job.samples.back().object.pose.rotation.w(), 0.5 * view::kQuaternionQuantum + 1e-12);
}

TEST(SceneModel, ThePagesChainPosesEveryCapsuleAsTheCheckDoes) {
  const Paper p;
  const json s = p.scene_without_check();
  ASSERT_EQ(s["reference"].size(), 2u);  // start and mid-weld without a check
  for (const json& ref : s["reference"]) {
    const std::size_t k = ref["sample"].get<std::size_t>();
    std::size_t compared = 0;
    for (std::size_t r = 0; r < p.robots.size(); ++r) {
      const Joints q = joints_of(ref["q"][r]);
      ASSERT_EQ(q, p.job.samples[k].robots[r].q) << "reference joints are the job's, exactly";
      const json& robot = s["robots"][r];
      const std::array<Pose, 8> f = page_frames(robot, q);
      const std::vector<PosedCapsule> check = posed_capsules(p.robots[r].name, p.robots[r].model, p.robots[r].base, q);
      ASSERT_EQ(check.size(), robot["capsules"].size());
      for (std::size_t c = 0; c < check.size(); ++c) {
        const json& cap = robot["capsules"][c];
        const Pose& T = f[cap["link"].get<std::size_t>()];
        EXPECT_LE((T * vec_of(cap["p0"]) - check[c].p0).norm(), 1e-9) << check[c].label() << " at " << k;
        EXPECT_LE((T * vec_of(cap["p1"]) - check[c].p1).norm(), 1e-9) << check[c].label() << " at " << k;
        EXPECT_EQ(cap["label"], check[c].label());
        EXPECT_EQ(cap["r"].get<double>(), check[c].radius);
        ++compared;
      }
      const double radius = robot["tool_capsule"]["r"].get<double>();
      const PosedCapsule tool = tool_capsule(p.robots[r].name, p.robots[r].model, p.robots[r].base, q, radius);
      EXPECT_LE((f[7] * vec_of(robot["tool_capsule"]["p0"]) - tool.p0).norm(), 1e-9);
      EXPECT_LE((f[7] * vec_of(robot["tool_capsule"]["p1"]) - tool.p1).norm(), 1e-9);
      EXPECT_EQ(radius, p.robots[r].role == RobotRole::kWelding ? p.cell.collision.torch_radius
                                                                : p.cell.collision.gripper_radius);
    }
    // The reference entry's own endpoints are the check's too (what the page compares with).
    std::size_t listed = 0;
    for (const json& c : ref["capsules"]) {
      const std::size_t r = c["robot"].get<std::size_t>();
      const Joints q = p.job.samples[k].robots[r].q;
      std::vector<PosedCapsule> shapes = posed_capsules(p.robots[r].name, p.robots[r].model, p.robots[r].base, q);
      shapes.push_back(tool_capsule(p.robots[r].name, p.robots[r].model, p.robots[r].base, q,
                                    s["robots"][r]["tool_capsule"]["r"].get<double>()));
      const auto it = std::find_if(shapes.begin(), shapes.end(), [&](const PosedCapsule& x) { return x.label() == c["label"]; });
      ASSERT_NE(it, shapes.end()) << c["label"];
      EXPECT_LE((vec_of(c["p0"]) - it->p0).norm(), 1e-12);
      EXPECT_LE((vec_of(c["p1"]) - it->p1).norm(), 1e-12);
      ++listed;
    }
    EXPECT_EQ(listed, compared + p.robots.size());  // every capsule and one tool a robot
  }
}

TEST(SceneModel, QuantisedSamplesPoseTheCapsulesWithinMicrometres) {
  const Paper p;
  const json s = p.scene_without_check();
  const std::size_t k = p.job.samples.size() / 3;
  for (std::size_t r = 0; r < p.robots.size(); ++r) {
    Joints q;
    for (int a = 0; a < 6; ++a) q[a] = view::decode_series(s["samples"]["q"][r][a], view::kJointQuantum)[k];
    const std::array<Pose, 8> f = page_frames(s["robots"][r], q);
    const std::vector<PosedCapsule> exact =
        posed_capsules(p.robots[r].name, p.robots[r].model, p.robots[r].base, p.job.samples[k].robots[r].q);
    for (std::size_t c = 0; c < exact.size(); ++c) {
      const json& cap = s["robots"][r]["capsules"][c];
      // 6 joints of at most 0.5 urad each, at most ~2.5 m from the capsule.
      EXPECT_LE((f[cap["link"].get<std::size_t>()] * vec_of(cap["p1"]) - exact[c].p1).norm(), 6 * 0.5e-6 * 2.5);
    }
  }
}

TEST(SceneModel, CheckGivesClosestPairsSpansAndTheirReferenceSamples) {
  const Paper p;
  const CellMap map = CellMap::from_cell(p.cell, 0.04);
  const JobCheckReport rep = check_job(p.job, p.cell, map, 200);
  view::SceneInputs in;
  in.job = &p.job;
  in.cell = &p.cell;
  in.robots = &p.robots;
  in.check = &rep;
  in.map = &map;
  in.max_voxels = 50;
  const json s = view::scene_model(in);
  ASSERT_TRUE(s["check"].is_object());
  EXPECT_EQ(s["check"]["every"].get<std::size_t>(), 200u);
  EXPECT_EQ(s["check"]["spans"].size(), rep.spans.size());
  EXPECT_EQ(s["check"]["collision"].get<bool>(), rep.collision());
  ASSERT_EQ(s["check"]["classes"].size(), kPairClasses);
  const std::vector<std::size_t> refs = view::reference_samples(p.job, &rep);
  ASSERT_EQ(s["reference"].size(), refs.size());
  for (std::size_t i = 0; i < kPairClasses; ++i) {
    const json& c = s["check"]["classes"][i];
    ASSERT_EQ(c["found"].get<bool>(), rep.minimum[i].found);
    if (!rep.minimum[i].found) continue;
    EXPECT_EQ(c["sample"].get<std::size_t>(), rep.minimum[i].sample);
    EXPECT_EQ(c["clearance"]["first"], rep.minimum[i].clearance.first);
    EXPECT_NE(std::find(refs.begin(), refs.end(), rep.minimum[i].sample), refs.end());
  }
  // The map: capped, the largest leaves first, the count of all of them kept.
  ASSERT_TRUE(s["map"].is_object());
  EXPECT_EQ(s["map"]["drawn"].get<std::size_t>(), std::min<std::size_t>(50, s["map"]["occupied_leaves"].get<std::size_t>()));
  EXPECT_GT(s["map"]["occupied_leaves"].get<std::size_t>(), 50u);
  const json& v = s["map"]["voxels"];
  ASSERT_EQ(v.size(), 4 * 50u);
  for (std::size_t i = 1; i < 50; ++i) EXPECT_GE(v[4 * (i - 1) + 3].get<double>(), v[4 * i + 3].get<double>());
}

TEST(SceneModel, RefusesMissingInputsAndMismatchedRobots) {
  const Paper p;
  view::SceneInputs in;
  in.job = &p.job;
  EXPECT_THROW(view::scene_model(in), std::invalid_argument);
  std::vector<CheckRobot> two(p.robots.begin(), p.robots.begin() + 2);
  in.cell = &p.cell;
  in.robots = &two;
  EXPECT_THROW(view::scene_model(in), std::invalid_argument);
  std::vector<CheckRobot> swapped = p.robots;
  std::swap(swapped[0], swapped[1]);
  in.robots = &swapped;
  EXPECT_THROW(view::scene_model(in), std::invalid_argument);
}

TEST(ViewTrace, ReadsASimReportAndNamesWhatIsWrong) {
  const Paper p;
  test::TempDir dir("coweld-test-view-trace");
  std::string header = "t,theta,welding,closed_chain";
  for (const char* n : {"robot1", "robot2"}) {
    for (const char* c : {"_fint_x", "_fint_y", "_fint_z", "_fint_des_z", "_fint_err"}) header += std::string(",") + n + c;
  }
  dir.write("series.csv", header + "\n0,nan,0,0,0,0,0,0,0,0,0,0,0,0\n0.001,nan,0,1,3,4,12,15,2.5,0,0,15,15,0.5\n"
                                   "0.05,nan,0,1,0,0,15,15,0,0,15,15,15,0\n");
  const view::Trace tr = view::read_sim_report(dir.path(), p.job, 0.02);
  ASSERT_EQ(tr.t.size(), 2u);  // 0.001 is closer than 0.02 s to 0
  EXPECT_EQ(tr.force_robots, (std::vector<std::string>{"robot1", "robot2"}));
  EXPECT_DOUBLE_EQ(tr.force[0][1], 15.0);
  EXPECT_DOUBLE_EQ(tr.force[1][1], std::sqrt(450.0));
  const view::Trace all = view::read_sim_report(dir.path(), p.job, 0.0);
  ASSERT_EQ(all.t.size(), 3u);
  EXPECT_DOUBLE_EQ(all.force[0][1], 13.0);
  EXPECT_DOUBLE_EQ(all.force_error[0][1], 2.5);

  dir.write("series.csv", "t,theta\n0,0\n");
  try {
    (void)view::read_sim_report(dir.path(), p.job);
    FAIL() << "no force columns";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("series.csv:1: no column 'robot1_fint_x'"), std::string::npos) << e.what();
  }
  dir.write("series.csv", header + "\n0,nan,0,0,0,0,zero,0,0,0,0,0,0,0\n");
  try {
    (void)view::read_sim_report(dir.path(), p.job);
    FAIL() << "a bad number";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("series.csv:2: column 'robot1_fint_z' holds 'zero'"), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)view::read_sim_report(dir.path() / "nowhere", p.job), std::runtime_error);
}

}  // namespace
}  // namespace coweld
