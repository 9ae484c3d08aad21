#include "host/cli/kin_commands.hpp"

#include "common/files/data_paths.hpp"
#include "common/math/opw_kinematics.hpp"
#include "common/files/robot_file.hpp"
#include "host/cli/cli_util.hpp"

#include <cmath>
#include <iostream>
#include <memory>

namespace coweld::cli {
namespace {

struct KinOptions {
  std::string robot;
  std::vector<double> q;
  std::vector<double> position;
  std::vector<double> quaternion;
  bool json = false;
};

RobotModel load_robot(const std::string& name_or_path) {
  return load_robot_file(resolve_robot_file(name_or_path));
}

void warn_outside_limits(const RobotModel& robot, const Joints& q) {
  for (int i = 0; i < kAxes; ++i) {
    if (q[i] < robot.limits.lower[i] || q[i] > robot.limits.upper[i]) {
      std::cerr << "coweld: warning: q" << (i + 1) << " = " << q[i] << " rad is outside "
                << robot.name << "'s range [" << robot.limits.lower[i] << ", "
                << robot.limits.upper[i] << "] rad\n";
    }
  }
}

void run_fk(const KinOptions& o) {
  require_finite("--q", o.q, kAxes);
  const RobotModel robot = load_robot(o.robot);
  const Joints q = Eigen::Map<const Joints>(o.q.data());
  warn_outside_limits(robot, q);
  const Pose t = flange_pose(robot, q);
  const Quat quat(t.linear());
  if (o.json) {
    const nlohmann::json out = {{"position", json_vec(t.translation())},
                                {"quaternion", json_quat_wxyz(quat)}};
    std::cout << out.dump() << "\n";
    return;
  }
  std::cout << "robot      " << robot.name << " (" << robot.description << ")\n"
            << "flange in the robot's base frame\n"
            << "position   [m]  " << fixed(t.translation().x(), 6) << " "
            << fixed(t.translation().y(), 6) << " " << fixed(t.translation().z(), 6) << "\n"
            << "quaternion wxyz " << fixed(quat.w(), 9) << " " << fixed(quat.x(), 9) << " "
            << fixed(quat.y(), 9) << " " << fixed(quat.z(), 9) << "\n";
}

void run_ik(const KinOptions& o) {
  require_finite("--position", o.position, 3);
  require_finite("--quaternion", o.quaternion, 4);
  const Quat q_in(o.quaternion[0], o.quaternion[1], o.quaternion[2], o.quaternion[3]);
  if (std::abs(q_in.norm() - 1.0) > 1e-3) {
    throw UsageError("--quaternion: (w, x, y, z) must be a unit quaternion, its norm is " +
                     std::to_string(q_in.norm()));
  }
  const RobotModel robot = load_robot(o.robot);
  // The flange pose is what `kin fk` prints; IK works on the tool pose, so move the request
  // through the robot's tool transform.
  const Pose flange = make_pose(q_in.normalized(), Vec3(o.position[0], o.position[1], o.position[2]));
  const auto solutions = std::make_unique<IkSolutions>(ik_all(robot, flange * robot.tool));
  if (o.json) {
    nlohmann::json list = nlohmann::json::array();
    for (int k = 0; k < solutions->count; ++k) {
      list.push_back(json_array(std::span<const double>(solutions->q[static_cast<std::size_t>(k)].data(), kAxes)));
    }
    std::cout << nlohmann::json{{"solutions", list}}.dump() << "\n";
    return;
  }
  std::cout << "robot " << robot.name << ": " << solutions->count
            << (solutions->count == 1 ? " solution" : " solutions")
            << " within the joint limits (rad)\n";
  if (solutions->count == 0) std::cout << "  (pose out of reach)\n";
  for (int k = 0; k < solutions->count; ++k) {
    const Joints& q = solutions->q[static_cast<std::size_t>(k)];
    std::cout << "  " << (k + 1) << ":";
    for (int i = 0; i < kAxes; ++i) std::cout << " " << fixed(q[i], 9);
    std::cout << "\n";
  }
}

}  // namespace

void add_kin_commands(CLI::App& app) {
  auto opts = std::make_shared<KinOptions>();
  CLI::App* kin = app.add_subcommand("kin", "Forward and inverse kinematics of a robot model");
  kin->require_subcommand(1);

  CLI::App* fk = kin->add_subcommand("fk", "Flange pose in the robot's base frame for joint values q");
  fk->add_option("--robot", opts->robot, "Robot name (data/robots/NAME.yaml) or path to a robot file")->required();
  fk->add_option("--q", opts->q, "Joint values q1,...,q6 in rad")->required()->delimiter(',');
  fk->add_flag("--json", opts->json, "Print {\"position\":[x,y,z],\"quaternion\":[w,x,y,z]}");
  fk->callback([opts] { run_fk(*opts); });

  CLI::App* ik = kin->add_subcommand("ik", "Every joint solution within the limits for a flange pose");
  ik->add_option("--robot", opts->robot, "Robot name (data/robots/NAME.yaml) or path to a robot file")->required();
  ik->add_option("--position", opts->position, "Flange position x,y,z in m (base frame)")->required()->delimiter(',');
  ik->add_option("--quaternion", opts->quaternion, "Flange orientation w,x,y,z (unit)")->required()->delimiter(',');
  ik->add_flag("--json", opts->json, "Print {\"solutions\":[[q1,...,q6],...]}");
  ik->callback([opts] { run_ik(*opts); });
}

}  // namespace coweld::cli
