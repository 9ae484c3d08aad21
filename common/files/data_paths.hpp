#pragma once
// Where the shipped robot and cell files are, and how a name such as "er16-1600" becomes a
// path. Host-side only (uses std::filesystem, throws).

#include <filesystem>
#include <string>

namespace coweld {

/// The data folder: $COWELD_DATA_DIR if set, else the source tree's data/ when it exists
/// (a build tree), else <prefix>/share/coweld next to the running program's <prefix>/bin
/// (an install with any prefix), else /usr/share/coweld (an installed package).
std::filesystem::path data_dir();

/// A robot given by name (looked up as <data_dir>/robots/<name>.yaml) or by a path to a
/// YAML file. Throws std::runtime_error naming what was looked for and where.
std::filesystem::path resolve_robot_file(const std::string& name_or_path);

/// The same for cell files (<data_dir>/cells/<name>.yaml).
std::filesystem::path resolve_cell_file(const std::string& name_or_path);

}  // namespace coweld
