#pragma once
// What the simulated plant hides from the controller (board/sim/cell_plant.hpp), by name, and a cell
// with some of them taken away. `coweld sim --without` and `--breakdown` use it to show what
// limits a cell's force and torch accuracy: the sensors, the calibration or the control law.
//
// A force-control law can only remove errors it can see: it cannot average away sensor noise
// faster than its own bandwidth, nor see a frame error, so an unknown whose removal changes
// every controller's figure alike is the plant's, not the law's.

#include "common/model/cell_model.hpp"

#include <string>
#include <string_view>
#include <vector>

namespace coweld::sim {

enum class PlantUnknown {
  kSensorNoise,   // noise: F/T sensor noise
  kSensorBias,    // bias: F/T sensor offsets (the controller tares them before the grasp)
  kBaseOffset,    // base-offset: translation of every robot's base calibration error
  kBaseRotation,  // base-rotation: rotation of every base calibration error (it also turns
                  //   the robot's wrench reading into a wrong world frame)
  kDisturbance,    // disturbance: the external force on the object
  kQuantisation,   // quantisation: encoder counts (exact joint readings without it)
};

/// Every unknown, in the order above.
const std::vector<PlantUnknown>& all_plant_unknowns();

/// The name used on the command line (noise, bias, base-offset, base-rotation, disturbance,
/// quantisation).
const char* to_string(PlantUnknown u) noexcept;

/// Parses one name; throws std::invalid_argument naming the accepted ones.
PlantUnknown parse_plant_unknown(std::string_view name);

/// Parses a comma-separated list ("noise,base-rotation"; "all" = every unknown). Throws
/// std::invalid_argument naming the bad item.
std::vector<PlantUnknown> parse_plant_unknowns(std::string_view list);

/// "noise+base-rotation", or "nothing" for an empty list.
std::string describe(const std::vector<PlantUnknown>& unknowns);

/// The cell with the given unknowns set to their ideal (zero noise, zero bias, exact base,
/// no disturbance, exact encoders). Nothing else changes: the controller's settings stay.
CellModel without_unknowns(CellModel cell, const std::vector<PlantUnknown>& unknowns);

}  // namespace coweld::sim
