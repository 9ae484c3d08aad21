#pragma once
// Cell files (data/cells/*.yaml): the whole description of a welding cell, loaded into a
// CellModel (cell_model.hpp). Host-side only (allocates, reads files, throws FileError).
//
// Format `coweld-cell/1`. SI units; keys ending in _deg are degrees, _mm_s mm/s and so on as
// the key says; see data/cells/paper.yaml for a commented example of every key. Top level:
//   format, name, description, world_frame, robots, workpiece   (required)
//   process, planner, control, sim, bounds, obstacles, collision (optional, paper defaults)
// Each robot: name, model, role (transfer|welding), base {position, rpy_deg}, home_deg (6),
// tool {position, rpy_deg} (optional), grasp (transfer robots: {pipe: a|b, end: "+"|"-",
// roll_deg} or {pose: {position, rpy_deg}}, the TCP in the object frame), can_bus, ft_sensor.
// A robot's model is a robot name or a robot file path; it is looked up relative to the cell
// file's folder (as given, then with .yaml, then in ../robots/), then via resolve_robot_file.
//
// Checks beyond shapes and types: at least 2 transfer robots and 1 welding robot, unique robot
// names, the world-frame robot has an identity base, home within joint limits, grasps only on
// transfer robots and never at Rb's joint end, r < R and wall < r, e_travel and e_side unit,
// horizontal, orthogonal and right-handed with z_w, search box min < max, impedance axes with
// M > 0 damped (B > 0), base errors naming existing robots.

#include "common/model/cell_model.hpp"
#include "common/files/yaml_reader.hpp"

#include <filesystem>

namespace coweld {

/// Loads and validates a cell file and every robot file it names. Throws FileError naming
/// file, line, column and key (a robot file's own errors name the robot file).
CellModel load_cell_file(const std::filesystem::path& file);

/// The same from an already parsed file (root path "cell"); robot models are looked up
/// relative to `cell_dir`.
CellModel read_cell(const YamlValue& root, const std::filesystem::path& cell_dir);

}  // namespace coweld
