#include "host/cli/sim_commands.hpp"

#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "host/job/job_codec.hpp"
#include "host/cli/cli_util.hpp"
#include "host/sim/error_breakdown.hpp"
#include "host/sim/plant_unknowns.hpp"
#include "host/sim/sim_runner.hpp"

#include <algorithm>
#include <iostream>
#include <memory>

namespace coweld::cli {
namespace {

struct SimOpts {
  std::string job;
  std::string cell;
  std::string controller;
  std::uint64_t seed = 0;
  bool seed_given = false;
  bool json = false;
  std::string report;
  std::string without;
  bool breakdown = false;
};

nlohmann::json per_robot(const sim::SimMetrics& m, const std::vector<double>& v) {
  nlohmann::json j = nlohmann::json::object();
  for (std::size_t a = 0; a < m.transfer_names.size() && a < v.size(); ++a) j[m.transfer_names[a]] = v[a];
  return j;
}

nlohmann::json metrics_json(const sim::SimMetrics& m) {
  return {{"controller", sim::to_string(m.controller)},
          {"internal_force_rms_N", per_robot(m, m.internal_rms)},
          {"internal_force_max_N", per_robot(m, m.internal_max)},
          {"internal_force_ramp_rms_N", per_robot(m, m.internal_ramp_rms)},
          {"internal_force_ramp_max_N", per_robot(m, m.internal_ramp_max)},
          {"external_force_rms_N", m.external_rms},
          {"external_force_max_N", m.external_max},
          {"object_deviation_max_m", m.object_deviation_max},
          {"object_deviation_rms_m", m.object_deviation_rms},
          {"torch_seam_error_max_m", m.torch_seam_error_max},
          {"torch_seam_error_rms_m", m.torch_seam_error_rms},
          {"torch_angle_error_max_deg", rad2deg(m.torch_angle_error_max)},
          {"simulated_time_s", m.simulated_time},
          {"wall_time_s", m.wall_time},
          {"realtime_factor", m.realtime_factor},
          {"cycles", m.cycles},
          {"ik_failures", m.ik_failures},
          {"limit_clamps", m.limit_clamps}};
}

double worst(const std::vector<double>& v) { return v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()); }

// constant / adaptive of the worst transfer robot's figure (how much the adaptive term wins).
double ratio(double constant, double adaptive) { return adaptive > 0.0 ? constant / adaptive : 0.0; }

void print_breakdown(const std::vector<sim::BreakdownRow>& rows, bool json) {
  if (json) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& r : rows) {
      nlohmann::json names = nlohmann::json::array();
      for (const auto u : r.removed) names.push_back(sim::to_string(u));
      a.push_back({{"without", names},
                   {"ideal_plant", r.ideal},
                   {"constant", metrics_json(r.constant)},
                   {"adaptive", metrics_json(r.adaptive)},
                   {"internal_rms_ratio", ratio(worst(r.constant.internal_rms), worst(r.adaptive.internal_rms))},
                   {"internal_ramp_rms_ratio", ratio(worst(r.constant.internal_ramp_rms), worst(r.adaptive.internal_ramp_rms))}});
    }
    std::cout << nlohmann::json{{"breakdown", a}}.dump() << "\n";
    return;
  }
  std::cout << "internal force error, worst transfer robot, RMS (N): welding after its first second | grasp ramp\n"
            << "  plant without                     constant  adaptive  ratio |  constant  adaptive  ratio |  torch rms mm (adaptive)\n";
  for (const auto& r : rows) {
    const double ci = worst(r.constant.internal_rms), ai = worst(r.adaptive.internal_rms);
    const double cr = worst(r.constant.internal_ramp_rms), ar = worst(r.adaptive.internal_ramp_rms);
    std::string name = r.ideal && r.removed.size() > 1 ? "all (ideal plant)" : sim::describe(r.removed);
    if (name.size() < 32) name.resize(32, ' ');
    std::cout << "  " << name << "  " << fixed(ci, 4) << "    " << fixed(ai, 4) << "  " << fixed(ratio(ci, ai), 2) << "  |  "
              << fixed(cr, 4) << "    " << fixed(ar, 4) << "  " << fixed(ratio(cr, ar), 2) << "  |  "
              << fixed(r.adaptive.torch_seam_error_rms * 1e3, 4) << "\n";
  }
  std::cout << "(ratio = constant / adaptive; an unknown whose removal lowers both alike limits the plant, not the law)\n";
}

void run(const SimOpts& o) {
  std::vector<sim::PlantUnknown> without;
  if (!o.without.empty()) {
    try {
      without = sim::parse_plant_unknowns(o.without);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--without: ") + e.what());
    }
  }
  if (o.breakdown && !o.controller.empty()) throw UsageError("--breakdown runs constant and adaptive: leave out --controller");
  if (o.breakdown && !o.report.empty()) throw UsageError("--breakdown writes no report: leave out --report");
  const Job job = read_job_file(o.job);
  CellModel cell = load_cell_file(resolve_cell_file(o.cell.empty() ? job.header.cell_name : o.cell));
  sim::SimOptions so;
  if (!o.controller.empty()) {
    try {
      so.controller = sim::parse_controller(o.controller);
    } catch (const std::invalid_argument& e) {
      throw UsageError(std::string("--controller: ") + e.what());
    }
  }
  if (o.seed_given) so.seed = o.seed;
  if (o.breakdown) {
    print_breakdown(sim::error_breakdown(cell, job, so, without), o.json);
    return;
  }
  cell = sim::without_unknowns(std::move(cell), without);
  so.keep_series = !o.report.empty();
  const sim::SimResult r = sim::run_sim(cell, job, so);
  const sim::SimMetrics& m = r.metrics;
  std::vector<std::filesystem::path> files;
  if (!o.report.empty()) files = sim::write_sim_report(r, o.report);
  if (o.json) {
    const nlohmann::json j = metrics_json(m);
    std::cout << j.dump() << "\n";
    return;
  }
  std::cout << "controller " << sim::to_string(m.controller) << ", " << m.cycles << " cycles, " << fixed(m.simulated_time, 2)
            << " s simulated in " << fixed(m.wall_time, 2) << " s (" << fixed(m.realtime_factor, 0) << "x real time)\n"
            << "(figures while welding, forces after its first second)\n";
  if (!without.empty()) std::cout << "  plant without " << sim::describe(without) << "\n";
  for (std::size_t a = 0; a < m.transfer_names.size(); ++a) {
    std::cout << "  internal force error " << m.transfer_names[a] << ": rms " << fixed(m.internal_rms[a], 3) << " N, max "
              << fixed(m.internal_max[a], 3) << " N (grasp ramp: rms " << fixed(m.internal_ramp_rms[a], 3) << " N, max "
              << fixed(m.internal_ramp_max[a], 3) << " N)\n";
  }
  std::cout << "  external force error: rms " << fixed(m.external_rms, 3) << " N, max " << fixed(m.external_max, 3) << " N\n"
            << "  object deviation: rms " << fixed(m.object_deviation_rms * 1e3, 3) << " mm, max "
            << fixed(m.object_deviation_max * 1e3, 3) << " mm\n"
            << "  torch to seam: rms " << fixed(m.torch_seam_error_rms * 1e3, 3) << " mm, max "
            << fixed(m.torch_seam_error_max * 1e3, 3) << " mm; torch angle max " << fixed(rad2deg(m.torch_angle_error_max), 3)
            << " deg\n";
  if (m.ik_failures > 0 || m.limit_clamps > 0) {
    std::cout << "  warnings: " << m.ik_failures << " cycles without IK, " << m.limit_clamps << " cycles clamped to a joint limit\n";
  }
  for (const auto& f : files) std::cout << "  wrote " << f.string() << "\n";
}

}  // namespace

void add_sim_commands(CLI::App& app) {
  auto o = std::make_shared<SimOpts>();
  CLI::App* s = app.add_subcommand("sim", "Run a job closed-loop on the simulated cell, faster than real time");
  s->add_option("job", o->job, "Job file (coweld plan)")->required();
  s->add_option("--cell", o->cell, "Cell for the simulated plant (default: the job's cell by name)");
  s->add_option("--controller", o->controller, "adaptive | constant | none (default: the job's)");
  s->add_option("--seed", o->seed, "Seed of the sensor noise")->each([o](const std::string&) { o->seed_given = true; });
  s->add_flag("--json", o->json, "Print the metrics as JSON");
  s->add_option("--report", o->report, "Write CSV series and PNG plots into this folder");
  s->add_option("--without", o->without,
                "Take these plant unknowns away (comma list: noise, bias, base-offset, base-rotation, disturbance, "
                "quantisation, or all)");
  s->add_flag("--breakdown", o->breakdown,
              "Run constant and adaptive on the plant, then without each unknown in turn, then without all: what "
              "limits the accuracy");
  s->callback([o] { run(*o); });
}

}  // namespace coweld::cli
