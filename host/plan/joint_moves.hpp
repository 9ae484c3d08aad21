#pragma once
// The joint-space moves around the weld (home -> pre-grasp or pre-weld pose, and back), and the
// search that keeps them clear of collisions.
//
// A move is a chain of legs through via configurations, each leg a synchronised S-curve at half
// the joint speed and acceleration limits. The candidate paths for one robot are the ones a
// robot programmer would teach when the straight joint move hits something: straight; base axis
// (J1) first, then the rest; the rest first, then J1; the wrist (J4-J6) first, then the arm; the
// arm first, then the wrist. move_search() tries every robot straight, then combinations with
// fewer changed robots first, and takes the first combination whose every sample is clear
// (CellChecker, the cell's margins, the workpiece where it sits); it never invents a path it has
// not checked.
//
// Host side: throws std::runtime_error on bad input (sizes).

#include "common/model/robot_model.hpp"
#include "common/math/se3.hpp"
#include "host/map/cell_check.hpp"

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

namespace coweld::plan {

/// A synchronised joint-space S-curve from a to b, samples at dt after a (b included; empty when
/// a = b). Half the joint speed and acceleration limits.
std::vector<Joints> joint_move(const RobotModel& m, const Joints& a, const Joints& b, double dt);

struct JointPath {
  std::string name;          // "straight", "J1 first", ...
  std::vector<Joints> via;   // configurations between the ends
};

/// The candidate paths from a to b, "straight" first. Reversed vias give the way back.
std::vector<JointPath> candidate_paths(const Joints& a, const Joints& b);

/// The samples of a path from a through its vias to b (a excluded, b included).
std::vector<Joints> path_samples(const RobotModel& m, const Joints& a, const JointPath& path, const Joints& b, double dt);

/// The first sample at which the motion collides, and what collides.
struct MotionCollision {
  std::size_t sample = 0;
  PairClass pair_class = PairClass::kMap;
  Clearance clearance;
  std::string describe() const;
};

/// q[robot][sample] (all robots the same length); the workpiece at `object` throughout, or at
/// object[k] at sample k (one pose per sample). Only collisions are measured (bounds 0), with a
/// CheckMemory across the samples.
std::optional<MotionCollision> first_collision(const CellChecker& checker, const std::vector<std::vector<Joints>>& q,
                                               const Pose& object);
std::optional<MotionCollision> first_collision(const CellChecker& checker, const std::vector<std::vector<Joints>>& q,
                                               const std::vector<Pose>& object);

struct MoveRequest {
  const RobotModel* model = nullptr;
  Joints from = Joints::Zero();
  Joints to = Joints::Zero();
  /// Samples appended after `to` (the straight approach along the tool axis), part of the check.
  std::vector<Joints> tail;
  /// The move runs backwards (the retreat: the tail comes first, then `to` -> `from`).
  bool reverse = false;
};

struct MoveResult {
  std::vector<std::string> path_names;      // per robot
  std::vector<std::vector<Joints>> q;       // per robot, equal lengths, first sample = the start
  std::optional<MotionCollision> collision; // set when no candidate combination is clear
  int tried = 0;                            // combinations checked
  bool end_collides = false;                // the start or end configuration itself collides
};

/// All robots move at once; each gets one candidate path. Returns the first clear combination
/// (straight for all when that is clear), or the all-straight motion with its collision.
/// checker nullptr: the all-straight motion, unchecked.
MoveResult move_search(const CellChecker* checker, const std::vector<MoveRequest>& robots, const Pose& object,
                       double dt);

}  // namespace coweld::plan
