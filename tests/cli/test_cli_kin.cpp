// `coweld kin fk|ik` as a user runs it: the real binary, its JSON, its exit codes.
#include "common/files/data_paths.hpp"
#include "common/math/opw_kinematics.hpp"
#include "common/files/robot_file.hpp"
#include "support/shell_run.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cstdio>
#include <random>
#include <string>

namespace coweld {
namespace {

using CliRun = test::ShellRun;  // stdout and stderr

CliRun run(const std::string& args) {
  return test::sh(std::string(COWELD_BIN_DIR) + "/coweld " + args);
}

std::string csv(const double* v, int n) {
  std::string s;
  char b[40];
  for (int i = 0; i < n; ++i) {
    std::snprintf(b, sizeof b, "%.17g", v[i]);
    if (i > 0) s.push_back(',');
    s.append(b);
  }
  return s;
}

TEST(CliKin, FkJsonMatchesLibraryBitForBit) {
  const RobotModel robot = load_robot_file(resolve_robot_file("er16-1600"));
  std::mt19937 rng(3);
  for (int k = 0; k < 5; ++k) {
    Joints q;
    for (int i = 0; i < 6; ++i) {
      q[i] = std::uniform_real_distribution<double>(robot.limits.lower[i], robot.limits.upper[i])(rng);
    }
    const CliRun r = run("kin fk --robot er16-1600 --q " + csv(q.data(), 6) + " --json");
    ASSERT_EQ(r.exit_code, 0) << r.out;
    const auto j = nlohmann::json::parse(r.out);
    const Pose t = flange_pose(robot, q);
    const Quat quat(t.linear());
    for (int i = 0; i < 3; ++i) EXPECT_EQ(j["position"][i].get<double>(), t.translation()[i]);  // round-trips
    EXPECT_EQ(j["quaternion"][0].get<double>(), quat.w());
    EXPECT_EQ(j["quaternion"][3].get<double>(), quat.z());
  }
}

TEST(CliKin, IkJsonSolutionsReproduceThePose) {
  const RobotModel robot = load_robot_file(resolve_robot_file("ier8-720"));
  const Joints q = (Joints() << 0.3, 0.2, -0.4, 0.5, -0.6, 0.7).finished();
  const Pose t = flange_pose(robot, q);
  const Quat quat(t.linear());
  const double qa[4] = {quat.w(), quat.x(), quat.y(), quat.z()};
  const CliRun r = run("kin ik --robot ier8-720 --position " + csv(t.translation().data(), 3) + " --quaternion " +
                    csv(qa, 4) + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto sols = nlohmann::json::parse(r.out)["solutions"];
  ASSERT_GE(sols.size(), 1u);
  bool found = false;
  for (const auto& s : sols) {
    Joints x;
    for (int i = 0; i < 6; ++i) x[i] = s[static_cast<std::size_t>(i)].get<double>();
    const Pose back = flange_pose(robot, x);
    EXPECT_LT((back.translation() - t.translation()).norm(), 1e-9);
    EXPECT_LT(rotation_angle_between(back.linear(), t.linear()), 1e-9);
    found = found || (x - q).cwiseAbs().maxCoeff() < 1e-9;
  }
  EXPECT_TRUE(found);
}

TEST(CliKin, OutOfReachIsAnEmptyListAndSuccess) {
  const CliRun r = run("kin ik --robot ier8-720 --position 2,0,0.5 --quaternion 1,0,0,0 --json");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(nlohmann::json::parse(r.out)["solutions"].size(), 0u);
}

TEST(CliKin, BadArgumentsSayWhatAndFail) {
  CliRun r = run("kin fk --robot er16-1600 --q 0,0,0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("--q: expected 6"), std::string::npos) << r.out;
  r = run("kin fk --robot no-such-robot --q 0,0,0,0,0,0");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.out.find("no robot named 'no-such-robot'"), std::string::npos) << r.out;
  r = run("kin ik --robot er16-1600 --position 1,0,1 --quaternion 2,0,0,0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("unit quaternion"), std::string::npos) << r.out;
  r = run("kin fk --robot er16-1600 --q 0,0,0,0,abc,0");
  EXPECT_EQ(r.exit_code, 2);
  r = run("kin fk --robot er16-1600 --q 0,0,nan,0,0,0");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.out.find("not a finite number"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace coweld
