#pragma once
// `coweld map` (workspace map or reachability map of a cell) and `coweld check` (collision
// check of a job), plus the check's text and JSON output that `coweld plan` reuses.
#include "host/map/job_check.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <ostream>

namespace coweld::cli {

void add_map_commands(CLI::App& app);

/// {"ok", "samples", "checked", "every", "colliding_samples", "seconds", "first_collision",
///  "minimum": {"map": {...}, "robots", "self", "workpiece"}}
nlohmann::json check_json(const JobCheckReport& report);
/// One line per pair class and a result line, each prefixed with `indent`.
void print_check(std::ostream& out, const JobCheckReport& report, const CollisionSettings& settings,
                 const char* indent = "");

}  // namespace coweld::cli
