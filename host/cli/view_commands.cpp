#include "host/cli/view_commands.hpp"

#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "host/cli/cli_util.hpp"
#include "host/job/job_codec.hpp"
#include "host/map/cell_check.hpp"
#include "host/map/cell_map.hpp"
#include "host/map/job_check.hpp"
#include "host/view/headless_chromium.hpp"
#include "host/view/scene_model.hpp"
#include "host/view/view_page.hpp"
#include "host/view/view_trace.hpp"

#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace coweld::cli {
namespace {
namespace fs = std::filesystem;

struct ViewOpts {
  std::string job;
  std::string cell;
  std::string map;
  std::string report;
  std::string log;
  std::string output;
  std::string png;
  std::size_t every = 10;
  bool no_check = false;
  double resolution = kDefaultMapResolution;
  std::size_t max_voxels = 20000;
  std::string three;
  std::string chromium = "chromium";
  std::vector<int> window{1280, 800};
};

/// A still of the page: its file name and the sample it shows.
struct Still {
  std::string name;
  std::size_t sample = 0;
  std::string what;
  std::string view;  // "" the whole cell, "workpiece" close to it
};

std::vector<Still> stills(const Job& job, const std::optional<JobCheckReport>& check) {
  const std::vector<std::size_t> ref = view::reference_samples(job, nullptr);
  std::vector<Still> out{{"start.png", 0, "the first sample", ""}};
  if (ref.size() > 1) {
    out.push_back({"mid-weld.png", ref[1], "the middle of the weld", ""});
    out.push_back({"mid-weld-workpiece.png", ref[1], "the middle of the weld, close to the workpiece", "workpiece"});
  }
  if (check) {
    // The smallest clearance of any class (the first class on ties, e.g. several colliding).
    const ClassMinimum* best = nullptr;
    for (const ClassMinimum& m : check->minimum) {
      if (m.found && (best == nullptr || m.clearance.distance < best->clearance.distance)) best = &m;
    }
    if (best != nullptr) out.push_back({"min-clearance.png", best->sample, "the smallest clearance", ""});
  }
  return out;
}

/// The REVISION="111" of a three.js build, "?" when it has none.
std::string three_revision(const std::string& three_js) {
  const std::string key = "REVISION=\"";
  const auto p = three_js.find(key);
  if (p == std::string::npos) return "?";
  const auto e = three_js.find('"', p + key.size());
  return e == std::string::npos ? "?" : three_js.substr(p + key.size(), e - p - key.size());
}

void run(const ViewOpts& o) {
  if (o.output.empty() && o.png.empty()) throw UsageError("give -o FILE.html, --png DIR or both");
  if (!o.report.empty() && !o.log.empty()) throw UsageError("--report and --log both give the measured run: choose one");
  if (o.window.size() != 2 || o.window[0] < 200 || o.window[1] < 200 || o.window[0] > 8000 || o.window[1] > 8000) {
    throw UsageError("--window-size: expected W,H in pixels, each 200..8000");
  }
  // Everything the page needs is read before any work: a missing three.js fails first.
  const fs::path three_file = o.three.empty() ? view::default_three_js() : fs::path(o.three);
  const std::string three_js = view::read_three_js(three_file);
  if (!o.png.empty()) (void)view::find_chromium(o.chromium);

  const Job job = read_job_file(o.job);
  if (o.cell.empty() && job.header.cell_name.empty()) throw UsageError(o.job + ": the job names no cell; give --cell");
  const CellModel cell = load_cell_file(resolve_cell_file(o.cell.empty() ? job.header.cell_name : o.cell));
  const std::vector<CheckRobot> robots = [&] {
    try {
      return check_robots(job, cell);
    } catch (const std::exception& e) {
      throw std::runtime_error(o.job + ": " + e.what());
    }
  }();
  std::optional<CellMap> map;
  if (!o.map.empty()) map.emplace(CellMap::read(o.map, cell.bounds));
  std::optional<JobCheckReport> check;
  if (!o.no_check && !job.samples.empty()) {
    const CellMap check_map = map ? *map : CellMap::from_cell(cell, o.resolution);
    const CellChecker checker(cell, check_map, cell.collision, robots);
    check = check_job(job, checker, o.every);
  }
  std::optional<view::Trace> trace;
  if (!o.report.empty()) trace = view::read_sim_report(o.report, job);
  if (!o.log.empty()) trace = view::read_run_log_trace(o.log, job);

  view::SceneInputs in;
  in.job = &job;
  in.cell = &cell;
  in.robots = &robots;
  in.check = check ? &*check : nullptr;
  in.map = map ? &*map : nullptr;
  in.map_file = o.map;
  in.max_voxels = o.max_voxels;
  in.trace = trace ? &*trace : nullptr;
  in.title = fs::path(o.job).filename().string();
  const nlohmann::json scene = view::scene_model(in);
  const std::string page =
      view::view_page(scene, three_js, three_file.string() + " (three.js r" + three_revision(three_js) + ")");
  fs::path html = o.output;
  if (html.empty()) {
    fs::create_directories(o.png);
    html = fs::path(o.png) / "view.html";
  }
  view::write_text_file(html, page);
  std::cout << "written       " << html.string() << " (" << page.size() << " bytes: three.js " << three_js.size()
            << ", scene and viewer " << page.size() - three_js.size() << ")\n"
            << "scene         " << job.robots.size() << " robots, " << job.samples.size() << " samples ("
            << fixed(scene["job"]["duration"].get<double>(), 2) << " s), " << job.events.size() << " events, cell "
            << cell.name << "\n";
  if (check) {
    std::cout << "check         every " << check->every << " samples: "
              << (check->collision() ? std::to_string(check->spans.size()) + " colliding spans (red on the timeline)"
                                     : std::string("clear"))
              << "\n";
    for (std::size_t i = 0; i < kPairClasses; ++i) {
      std::cout << "              " << to_string(static_cast<PairClass>(i)) << ": " << describe(check->minimum[i]) << "\n";
    }
  }
  if (map) {
    std::cout << "map           " << o.map << ": " << scene["map"]["drawn"].get<std::size_t>() << " of "
              << scene["map"]["occupied_leaves"].get<std::size_t>() << " occupied leaves drawn\n";
  }
  if (trace) std::cout << "trace         " << trace->kind << " " << trace->source << ": " << trace->t.size() << " points\n";
  if (!o.png.empty()) {
    fs::create_directories(o.png);
    view::ChromiumOptions co;
    co.program = o.chromium;
    co.width = o.window[0];
    co.height = o.window[1];
    const fs::path log = fs::path(o.png) / "chromium.log";
    std::error_code ec;
    fs::remove(log, ec);
    for (const Still& s : stills(job, check)) {
      const fs::path file = fs::path(o.png) / s.name;
      view::chromium_screenshot(co, html, "#sample=" + std::to_string(s.sample) + (s.view.empty() ? "" : "&view=" + s.view),
                                file, log);
      std::cout << "still         " << file.string() << ": sample " << s.sample << " (t "
                << fixed(job.samples[s.sample].t, 3) << " s), " << s.what << "\n";
    }
  }
}

}  // namespace

void add_view_commands(CLI::App& app) {
  auto o = std::make_shared<ViewOpts>();
  CLI::App* v = app.add_subcommand("view", "The job in its cell in 3D: one self-contained HTML page (and stills with --png)");
  v->add_option("job", o->job, "Job file (coweld plan)")->required();
  v->add_option("--cell", o->cell, "Cell name or cell file the job was planned for (default: the job's cell name)");
  v->add_option("--map", o->map, "Map file (.bt/.ot): its occupied voxels are drawn, and the check uses it");
  auto* report = v->add_option("--report", o->report, "Folder of `coweld sim --report DIR`: internal force at each sample");
  auto* log = v->add_option("--log", o->log, "Recorded run (run.lcmlog): measured joints and internal force");
  report->excludes(log);
  v->add_option("-o,--output", o->output, "The page to write (.html)");
  v->add_option("--png", o->png, "Folder for stills (start, mid-weld, smallest clearance) by headless Chromium");
  v->add_option("--every", o->every, "Collision check of every Nth sample (and the last; default 10)")
      ->check(CLI::PositiveNumber);
  v->add_flag("--no-check", o->no_check, "No collision check (no closest pairs, no colliding spans)");
  v->add_option("--resolution", o->resolution, "Voxel edge of the check's map built from the cell (m, default 0.02)")
      ->check(CLI::Range(0.001, 1.0));
  v->add_option("--max-voxels", o->max_voxels, "At most this many occupied map voxels drawn, the largest first (default 20000)")
      ->check(CLI::Range(std::size_t{1}, std::size_t{1000000}));
  v->add_option("--three", o->three, "three.js to inline (default $COWELD_THREE_JS or Debian's /usr/share/javascript/three/three.min.js)");
  v->add_option("--chromium", o->chromium, "Headless Chromium for --png (default: chromium in PATH)");
  v->add_option("--window-size", o->window, "Still size W,H in pixels (default 1280,800)")->delimiter(',')->expected(2);
  v->callback([o] { run(*o); });
}

}  // namespace coweld::cli
