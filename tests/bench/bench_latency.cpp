// coweld_bench_latency: the executive's wake-up latency on the Linux board clock, under the
// start-up RT measures of the Linux board (board/linux/rt_setup.hpp), with a real cycle:
// the control pipeline step of the paper cell (3 robots, 18 axes) on a welding stretch of a
// planned job. tools/latency runs it next to cyclictest and compares the two.
//
//   coweld_bench_latency [--period-us 1000] [--cycles 20000] [--priority 80] [--cpu 1]
//                        [--allow-non-rt] [--work pipeline|spin|none] [--spin 2000]
//
// Output: one "key=value" line per figure (machine-readable; tools/latency reads it).
// Times are ns. Exit code 0 when the run completed, 1 on a start-up error.
//
// Not a Google Benchmark (own main): the figure is a distribution over a fixed-period run,
// not a throughput.


#include "board/linux/linux_clock.hpp"
#include "board/linux/rt_setup.hpp"
#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "common/control/control_pipeline.hpp"
#include "board/sim/inproc_can_bus.hpp"
#include "board/sim/sim_cia402_drive.hpp"
#include "firmware/fieldbus/canopen_master.hpp"
#include "firmware/runtime/latency_probe.hpp"
#include "host/plan/planner.hpp"
#include "host/sim/sim_runner.hpp"

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

namespace {

using namespace coweld;

// One control cycle per executive cycle, on consecutive samples of a welding stretch of the
// planned job (as bench_pipeline), so the IK starts near the previous command as in a run.
struct PipelineWork {
  const Job* job = nullptr;
  ControlPipeline* pipeline = nullptr;
  std::size_t k0 = 0;
  std::size_t k1 = 0;
  std::size_t k = 0;
  PipelineSetpoint sp;
  PipelineMeasurement m;
  PipelineOutput out;
  std::uint64_t not_ok = 0;

  void operator()(const fw::CycleInfo& /*info*/) noexcept {
    const JobSample& s = job->samples[k];
    sim::set_planned_motion(s, sp);
    sp.closed_chain = true;
    sp.internal_scale = 1.0;
    for (std::size_t r = 0; r < 3; ++r) {
      m.q[r] = s.robots[r].q;
      m.wrench_tcp[r] << 0.1, -0.2, 14.8, 0.01, 0.0, -0.01;
    }
    pipeline->step(sp, m, out);
    if (out.status != PipelineStatus::kOk) ++not_ok;
    if (++k >= k1) k = k0;
  }
};

void print_distribution(const char* key, const fw::SampleDistribution& d) {
  std::printf("%s.count=%llu\n", key, static_cast<unsigned long long>(d.count));
  std::printf("%s.min_ns=%lld\n", key, static_cast<long long>(d.min_ns));
  std::printf("%s.p50_ns=%lld\n", key, static_cast<long long>(d.p50_ns));
  std::printf("%s.p99_ns=%lld\n", key, static_cast<long long>(d.p99_ns));
  std::printf("%s.p999_ns=%lld\n", key, static_cast<long long>(d.p999_ns));
  std::printf("%s.max_ns=%lld\n", key, static_cast<long long>(d.max_ns));
  std::printf("%s.mean_ns=%.0f\n", key, d.mean_ns);
}

}  // namespace

/// The master's end of the bus, stamping every SYNC with the board clock as it is handed to
/// the bus (what a SocketCAN write would see).
struct SyncStampBus final : CanBus {
  CanBus* inner = nullptr;
  board::BoardClock* clock = nullptr;
  std::vector<std::int64_t> stamps;  // reserved before the run
  CanStatus send(const CanFrame& f) noexcept override {
    if (f.id == cia402::kCobSync && !f.error && stamps.size() < stamps.capacity()) stamps.push_back(clock->now_ns());
    return inner->send(f);
  }
  CanStatus receive(CanFrame& out) noexcept override { return inner->receive(out); }
};

/// The cycle as the controller runs it: the CANopen master of one robot (6 simulated drives
/// in-process, brought up from their factory state during the first cycles) around the work:
/// SYNC first, then the work, then the RPDOs.
struct CanopenWork {
  fw::CycleFunction inner;
  fw::CanopenMaster* master = nullptr;
  sim::SimCia402Drives* drives = nullptr;
  void operator()(const fw::CycleInfo& info) noexcept {
    const double now = static_cast<double>(info.wake_ns) * 1e-9;
    master->begin_cycle(now);
    inner(info);
    master->end_cycle();
    drives->step(now);
  }
};

int main(int argc, char** argv) {
  CLI::App app{"coweld executive wake-up latency probe (key=value output)"};
  long long period_us = 1000;
  unsigned long long cycles = 20000;
  int priority = 80;
  int cpu = -1;
  bool allow_non_rt = false;
  std::string work = "pipeline";
  unsigned spin = 2000;
  app.add_option("--period-us", period_us, "cycle period, us")->check(CLI::Range(1LL, 100'000LL));
  app.add_option("--cycles", cycles, "cycles to run")->check(CLI::Range(1ULL, 10'000'000ULL));
  app.add_option("--priority", priority, "SCHED_FIFO priority, 0: keep SCHED_OTHER")
      ->check(CLI::Range(0, 99));
  app.add_option("--cpu", cpu, "CPU to pin to, -1: no pinning");
  app.add_flag("--allow-non-rt", allow_non_rt, "run with whatever RT measures succeed");
  app.add_option("--work", work, "cycle work: pipeline (paper cell, 3 robots) | spin | none")
      ->check(CLI::IsMember({"pipeline", "spin", "none"}));
  app.add_option("--spin", spin, "iterations of --work spin");
  bool canopen = false;
  app.add_flag("--canopen", canopen,
               "a CANopen master (6 simulated drives in-process) around the work: report the SYNC "
               "inter-frame jitter (|interval - period|)");
  CLI11_PARSE(app, argc, argv);

  try {
    // Start-up, in the firmware's order: everything allocated and planned first, then the
    // RT measures (mlockall locks what exists and all that comes later), then the run.
    fw::LatencyProbe probe(cycles);
    CellModel cell;
    Job job;
    ControlPipeline pipeline;
    PipelineWork pw;
    fw::SpinWork sw{spin};
    fw::CycleFunction idle([](void*, const fw::CycleInfo&) noexcept {}, nullptr);
    fw::CycleFunction fn = idle;
    if (work == "pipeline") {
      cell = load_cell_file(resolve_cell_file("paper"));
      plan::PlanReport rep;
      plan::PlanOptions o;
      o.position = Vec3(0.6822, -0.9996, 0.6480);
      job = plan::plan_job(cell, o, rep);
      if (!pipeline.configure(sim::pipeline_config(cell, job, sim::Controller::kAdaptive))) {
        std::cerr << "coweld_bench_latency: the pipeline refused the paper cell's configuration\n";
        return 1;
      }
      pw.job = &job;
      pw.pipeline = &pipeline;
      pw.k0 = job.samples.size() > 3000 ? 2000 : 0;  // a welding stretch, as bench_pipeline
      pw.k1 = std::min(job.samples.size(), pw.k0 + 1000);
      pw.k = pw.k0;
      std::array<Joints, kMaxCellRobots> q0{};
      for (std::size_t r = 0; r < 3; ++r) q0[r] = job.samples[pw.k0].robots[r].q;
      pipeline.reset(q0);
      fn = fw::CycleFunction::bind(pw);
    } else if (work == "spin") {
      fn = fw::CycleFunction::bind(sw);
    }

    board::RtSetupOptions ro;
    ro.priority = priority;
    ro.cpu = cpu;
    ro.allow_non_rt = allow_non_rt;
    const board::RtSetupReport rt = board::setup_rt(ro);
    for (const board::RtStep& s : rt.steps) {
      std::printf("rt.%s=%s: %s\n", s.name.c_str(), board::to_string(s.status), s.message.c_str());
    }
    std::printf("rt.fifo=%d\nrt.priority=%d\nrt.cpu=%d\nrt.memory_locked=%d\nkernel.preempt_rt=%d\n",
                rt.fifo ? 1 : 0, rt.priority, rt.cpu, rt.memory_locked ? 1 : 0,
                rt.kernel.preempt_rt ? 1 : 0);
    for (const std::string& w : rt.warnings()) std::fprintf(stderr, "warning: %s\n", w.c_str());

    board::LinuxClock clock;
    fw::LatencyProbeConfig pc;
    pc.period_ns = period_us * 1000;
    pc.cycles = cycles;
    // The SYNC of a CANopen master around the work (--canopen): its inter-frame jitter.
    sim::InprocCanBus bus;
    sim::SimCia402Drives drives(bus.device());
    SyncStampBus stamp;
    stamp.inner = &bus.master();
    stamp.clock = &clock;
    fw::CanopenMaster master;
    CanopenWork cw;
    if (canopen) {
      fw::CanopenMasterConfig mc;
      mc.axis_count = 6;
      for (std::size_t a = 0; a < 6; ++a) {
        mc.axes[a].node = static_cast<std::uint8_t>(a + 1);
        mc.axes[a].counts_per_rad = 166886.0;
        mc.axes[a].zero_calibrated = true;
        sim::SimDriveConfig d;
        d.node = mc.axes[a].node;
        d.counts_per_rev = static_cast<std::uint32_t>(std::llround(166886.0 * 2 * 3.14159265358979));
        drives.add(d);
      }
      fw::DefaultObjectsParams op;
      op.period = static_cast<double>(pc.period_ns) * 1e-9;
      if (!fw::default_objects(mc, op) || master.configure(mc, stamp) != fw::CanopenStatus::kOk) {
        std::cerr << "coweld_bench_latency: the CANopen master refused its configuration\n";
        return 1;
      }
      stamp.stamps.reserve(cycles + 1);
      master.start(static_cast<double>(clock.now_ns()) * 1e-9);
      cw.inner = fn;
      cw.master = &master;
      cw.drives = &drives;
      fn = fw::CycleFunction::bind(cw);
    }
    const fw::LatencyReport r = probe.run(clock, pc, fn);

    std::printf("probe.work=%s\n", work.c_str());
    std::printf("probe.period_ns=%lld\n", static_cast<long long>(pc.period_ns));
    std::printf("probe.status=%s\n", fw::to_string(r.status));
    std::printf("probe.cycles=%llu\n", static_cast<unsigned long long>(r.cycles));
    std::printf("probe.overruns=%llu\n", static_cast<unsigned long long>(r.overruns));
    std::printf("probe.skipped=%llu\n", static_cast<unsigned long long>(r.skipped_cycles));
    std::printf("probe.longest_overrun_streak=%u\n", r.longest_overrun_streak);
    std::printf("probe.wall_ns=%lld\n", static_cast<long long>(r.wall_ns));
    std::printf("probe.pipeline_not_ok=%llu\n", static_cast<unsigned long long>(pw.not_ok));
    print_distribution("latency", r.latency);
    print_distribution("compute", r.compute);
    std::printf("histogram.latency_p999_ns=%lld\n", static_cast<long long>(r.histogram_latency_p999_ns));
    std::printf("histogram.latency_max_ns=%lld\n", static_cast<long long>(r.histogram_latency_max_ns));
    if (canopen) {
      // |interval - period| between consecutive SYNCs: what a drive's SYNC-locked CSP sees.
      std::vector<std::int64_t> dev;
      for (std::size_t i = 1; i < stamp.stamps.size(); ++i)
        dev.push_back(std::llabs(stamp.stamps[i] - stamp.stamps[i - 1] - pc.period_ns));
      std::printf("sync.phase=%s\n", fw::to_string(master.phase()));
      print_distribution("sync_jitter", fw::distribution_of(dev));
    }
    return r.status == fw::ExecStatus::kInvalidConfig ? 1 : 0;
  } catch (const std::exception& e) {
    std::cerr << "coweld_bench_latency: " << e.what() << '\n';
    return 1;
  }
}
