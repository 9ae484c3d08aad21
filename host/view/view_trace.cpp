#include "host/view/view_trace.hpp"

#include "host/link/run_report.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

namespace coweld::view {
namespace fs = std::filesystem;

namespace {

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) out.push_back(cell);
  if (!line.empty() && line.back() == ',') out.emplace_back();
  return out;
}

double number(const std::string& text, const fs::path& file, std::size_t line, const std::string& column) {
  const char* begin = text.c_str();
  char* end = nullptr;
  const double v = std::strtod(begin, &end);
  if (end == begin || *end != '\0') {
    throw std::runtime_error(file.string() + ":" + std::to_string(line) + ": column '" + column + "' holds '" + text +
                             "', not a number");
  }
  return v;
}

std::vector<std::string> transfer_names(const Job& job) {
  std::vector<std::string> names;
  for (const auto& r : job.robots) {
    if (r.role == JobRole::kTransfer) names.push_back(r.name);
  }
  return names;
}

}  // namespace

Trace read_sim_report(const fs::path& dir, const Job& job, double min_spacing) {
  const fs::path file = dir / "series.csv";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw std::runtime_error(dir.string() + ": not a directory (expected the folder of `coweld sim --report DIR`)");
  }
  std::ifstream in(file);
  if (!in) throw std::runtime_error(file.string() + ": cannot read (expected the series of `coweld sim --report DIR`)");
  std::string header;
  if (!std::getline(in, header)) throw std::runtime_error(file.string() + ":1: empty file, no header line");
  const std::vector<std::string> cols = split_csv(header);
  std::map<std::string, std::size_t> at;
  for (std::size_t i = 0; i < cols.size(); ++i) at[cols[i]] = i;
  auto column = [&](const std::string& name) {
    const auto it = at.find(name);
    if (it == at.end()) {
      throw std::runtime_error(file.string() + ":1: no column '" + name +
                               "' (the job's transfer robots must be the report's)");
    }
    return it->second;
  };
  Trace tr;
  tr.source = file.string();
  tr.kind = "sim report";
  tr.note = "internal force: |true force| at the grasp (simulated plant), error |h_I - h_Id|";
  tr.force_robots = transfer_names(job);
  const std::size_t ct = column("t");
  std::vector<std::array<std::size_t, 4>> fc;  // x, y, z, err
  for (const auto& n : tr.force_robots) {
    fc.push_back({column(n + "_fint_x"), column(n + "_fint_y"), column(n + "_fint_z"), column(n + "_fint_err")});
  }
  tr.force.resize(fc.size());
  tr.force_error.resize(fc.size());
  std::string line;
  std::size_t line_no = 1;
  double last = -std::numeric_limits<double>::infinity();
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty()) continue;
    const std::vector<std::string> v = split_csv(line);
    if (v.size() != cols.size()) {
      throw std::runtime_error(file.string() + ":" + std::to_string(line_no) + ": " + std::to_string(v.size()) +
                               " columns, the header has " + std::to_string(cols.size()));
    }
    const double t = number(v[ct], file, line_no, "t");
    if (t - last < min_spacing) continue;
    last = t;
    tr.t.push_back(t);
    for (std::size_t a = 0; a < fc.size(); ++a) {
      const double fx = number(v[fc[a][0]], file, line_no, cols[fc[a][0]]);
      const double fy = number(v[fc[a][1]], file, line_no, cols[fc[a][1]]);
      const double fz = number(v[fc[a][2]], file, line_no, cols[fc[a][2]]);
      tr.force[a].push_back(std::sqrt(fx * fx + fy * fy + fz * fz));
      tr.force_error[a].push_back(number(v[fc[a][3]], file, line_no, cols[fc[a][3]]));
    }
  }
  if (tr.t.empty()) throw std::runtime_error(file.string() + ": no data rows below the header");
  return tr;
}

Trace read_run_log_trace(const fs::path& file, const Job& job, double min_spacing) {
  const link::RunLog log = link::read_run_log(file);
  if (log.telemetry.empty()) throw std::runtime_error(file.string() + ": no telemetry (COWELD_TELEMETRY) in the log");
  Trace tr;
  tr.source = file.string();
  tr.kind = "run log";
  tr.note = "internal force: |measured TCP force| (tared wrist sensor), error |h_Ir - h_Id| (the controller's)";
  std::vector<std::size_t> rows;
  for (std::size_t r = 0; r < job.robots.size(); ++r) {
    if (job.robots[r].role == JobRole::kTransfer) {
      tr.force_robots.push_back(job.robots[r].name);
      rows.push_back(r);
    }
  }
  tr.force.resize(rows.size());
  tr.force_error.resize(rows.size());
  tr.joints.resize(job.robots.size());
  double last = -std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < log.telemetry.size(); ++k) {
    const auto& s = log.telemetry[k];
    if (static_cast<std::size_t>(s.robot_count) != job.robots.size()) {
      throw std::runtime_error(file.string() + ": telemetry sample " + std::to_string(k) + " has " +
                               std::to_string(s.robot_count) + " robots, the job " + std::to_string(job.robots.size()));
    }
    if (s.job_time - last < min_spacing) continue;
    last = s.job_time;
    tr.t.push_back(s.job_time);
    for (std::size_t a = 0; a < rows.size(); ++a) {
      const auto& w = s.wrench[rows[a]];
      const auto& e = s.internal_error[rows[a]];
      tr.force[a].push_back(std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]));
      tr.force_error[a].push_back(std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]));
    }
    for (std::size_t r = 0; r < job.robots.size(); ++r) {
      std::array<double, 6> q{};
      for (std::size_t i = 0; i < 6; ++i) q[i] = s.q[r][i];
      tr.joints[r].push_back(q);
    }
  }
  return tr;
}

}  // namespace coweld::view
