// coweld-soak: the controller's firmware on the simulated board, as fast as it goes, through
// the paper job again and again with a random fault in most runs (tools/soak runs it).
//
// An episode: a fresh controller (paper-sim.yaml) brought up from the drives' factory state,
// the paper job admitted, loaded and started; then either the whole job to Done, or one
// random fault at a random cycle (E-stop circuit, a silent F/T sensor, a drive's EMCY, a
// 200 ms CAN blackout, an overrun burst, a stop or a pause and resume), its latched state
// awaited, the fault taken away and a reset sent (the cell must come back to JobLoaded).
// Every `--sample-seconds` it prints one row: cycles and episodes so far, resident memory,
// open file descriptors, the most telemetry samples waiting in the ring at one drain, and the
// wall time of a cycle (controller + simulated cell) at the 50th, 99th and 100th percentile,
// and the state the longest one began in.
// At the end it compares the last row with the first after the warm-up runs (10): resident
// memory may grow by at most --rss-bound-kib (default 2048: allocator slack, not a leak per
// episode), the descriptors not at all, and no telemetry sample may have been dropped; exit 0
// when flat, 1 when not, 2 on a usage error.
#include "board/sim/sim_cell_board.hpp"
#include "board/sim/sim_ft_server.hpp"
#include "common/files/data_paths.hpp"
#include "firmware/app/fw_config.hpp"
#include "firmware/app/fw_runtime.hpp"
#include "support/paper_job.hpp"
#include "support/cell_staging.hpp"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <random>
#include <string>
#include <vector>

using namespace coweld;
using namespace coweld::fw;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

struct Options {
  double minutes = 1.0;
  double sample_seconds = 60.0;
  long rss_bound_kib = 2048;
  std::uint32_t seed = 1;
  std::uint64_t warmup_episodes = 10;
};

long rss_kib() {
  long pages = 0, resident = 0;
  if (FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
    std::fclose(f);
  }
  return resident * (sysconf(_SC_PAGESIZE) / 1024);
}

long open_fds() {
  long n = 0;
  std::error_code ec;
  for (auto it = fs::directory_iterator("/proc/self/fd", ec); !ec && it != fs::directory_iterator(); it.increment(ec)) ++n;
  return n;
}

enum class Fault { kNone, kEstopInput, kFtSilent, kDriveEmcy, kCanBlackout, kOverrunBurst, kStop, kPauseResume };
constexpr const char* kFaultNames[] = {"none", "estop", "ft-silent", "drive-emcy", "can-blackout", "overrun", "stop", "pause"};
constexpr int kFaultCount = 8;

class Soak {
 public:
  explicit Soak(const Options& o) : o_(o), rng_(o.seed), job_(test::paper_job_bytes()) {}

  int run() {
    const auto t0 = Clock::now();
    auto next_sample = t0;
    const auto end = t0 + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o_.minutes * 60.0));
    std::printf("%8s %11s %8s %9s %4s %5s %9s %9s %9s %-10s  %s\n", "t [s]", "cycles", "episodes", "rss [KiB]",
                "fds", "ring", "p50 [us]", "p99 [us]", "max [us]", "max in", "faults so far");
    // The first runs are the warm-up: the allocator settles (each controller allocates its job
    // store and rings, about 75 MB, and frees them; glibc's heap reaches its plateau over the
    // first runs: +10.6 MB between the first run and the twenty-first in one measurement, then
    // +0.2 MB in the next hundred). The baseline is the first row after the warm-up.
    bool first = true;
    long rss0 = 0, fds0 = 0;
    double last_row = -1.0;
    while (true) {
      const auto now = Clock::now();
      if (now >= next_sample) {
        last_row = std::chrono::duration<double>(now - t0).count();
        sample(last_row);
        if (first && episodes_ >= o_.warmup_episodes) {
          rss0 = rss_last_;
          fds0 = fds_last_;
          first = false;
        }
        next_sample += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o_.sample_seconds));
      }
      if (now >= end) break;
      episode();
    }
    const double t_end = std::chrono::duration<double>(Clock::now() - t0).count();
    if (t_end - last_row >= 1.0) sample(t_end);
    if (first) {
      std::printf("soak: the run ended within its %llu warm-up runs: nothing to compare\n",
                  static_cast<unsigned long long>(o_.warmup_episodes));
      return 1;
    }
    const long grew = rss_last_ - rss0;
    const bool flat = grew <= o_.rss_bound_kib && fds_last_ == fds0 && dropped_ == 0;
    std::printf("soak: %llu cycles, %llu episodes (%llu reset to JobLoaded, %llu resets refused), %llu telemetry "
                "dropped; rss %+ld KiB (bound %ld), fds %ld -> %ld: %s\n",
                static_cast<unsigned long long>(cycles_), static_cast<unsigned long long>(episodes_),
                static_cast<unsigned long long>(resets_ok_), static_cast<unsigned long long>(resets_refused_),
                static_cast<unsigned long long>(dropped_), grew, o_.rss_bound_kib, fds0, fds_last_,
                flat ? "flat" : "NOT FLAT");
    return flat ? 0 : 1;
  }

 private:
  // One cycle, timed on the wall clock, telemetry drained as the comms thread would.
  void cycle() {
    const State before = rt_->controller().state();
    const auto a = Clock::now();
    rt_->run_cycles(1);
    const auto b = Clock::now();
    const std::int64_t ns = std::chrono::duration_cast<std::chrono::nanoseconds>(b - a).count();
    wall_ns_.push_back(ns);
    if (ns > max_ns_) {
      max_ns_ = ns;
      max_state_ = before;
    }
    ++cycles_;
    TelemetrySample t;
    long n = 0;
    while (rt_->controller().pop_telemetry(t)) ++n;
    ring_max_ = std::max(ring_max_, n);
  }
  bool until(State s, int limit) {
    for (int k = 0; k < limit; ++k) {
      if (rt_->controller().state() == s) return true;
      cycle();
    }
    return rt_->controller().state() == s;
  }
  bool latched() const {
    const State s = rt_->controller().state();
    return s == State::kFault || s == State::kEstop;
  }
  [[noreturn]] void fail(const char* what) {
    std::fprintf(stderr, "soak: episode %llu (%s): %s: %s\n", static_cast<unsigned long long>(episodes_),
                 kFaultNames[static_cast<int>(fault_)], what, test::describe(*rt_).c_str());
    std::exit(1);
  }

  void episode() {
    ++episodes_;
    if (rt_) dropped_ += rt_->controller().telemetry_dropped();
    rt_.reset();
    rt_ = std::make_unique<FwRuntime>(read_fw_config(data_dir() / "controllers" / "paper-sim.yaml"), RuntimeOptions{});
    rt_->start_inline();
    if (!until(State::kIdle, 400)) fail("not idle after bring-up");
    std::uint8_t slot = 0;
    std::string why;
    if (!test::stage(*rt_, job_, slot, why)) fail(why.c_str());
    CellController& c = rt_->controller();
    std::uint32_t id = 1;
    if (!c.post(Command{CommandKind::kLoad, id++, slot})) fail("load not posted");
    cycle();
    if (c.state() != State::kJobLoaded) fail("not loaded");
    if (!c.post(Command{CommandKind::kStart, id++, 0})) fail("start not posted");
    // One run in five is clean; the others fault somewhere in the first 14000 cycles.
    fault_ = std::uniform_int_distribution<int>(0, 4)(rng_) == 0
                 ? Fault::kNone
                 : static_cast<Fault>(std::uniform_int_distribution<int>(1, kFaultCount - 1)(rng_));
    ++fault_counts_[static_cast<int>(fault_)];
    if (fault_ == Fault::kNone) {
      if (!until(State::kDone, 40000)) fail("the clean job did not end");
      return;
    }
    const int at = std::uniform_int_distribution<int>(200, 13000)(rng_);
    for (int k = 0; k < at && c.state() != State::kDone; ++k) cycle();
    if (c.state() == State::kDone) return;
    sim::SimCellBoard& b = *rt_->sim_board();
    switch (fault_) {
      case Fault::kEstopInput: b.set_estop_input(true); break;
      case Fault::kFtSilent: b.ft_server(0)->halt(); break;
      case Fault::kDriveEmcy: b.drives(1).drive(2).inject_emcy(0x8611, 0x01, true); break;
      case Fault::kCanBlackout: set_drop(b, 1.0); break;
      case Fault::kOverrunBurst: b.stall_cycles(3, 7'000'000); break;
      case Fault::kStop: (void)c.post(Command{CommandKind::kStop, id++, 0}); break;
      case Fault::kPauseResume: (void)c.post(Command{CommandKind::kPause, id++, 0}); break;
      case Fault::kNone: break;
    }
    if (fault_ == Fault::kPauseResume) {
      for (int k = 0; k < 200; ++k) cycle();
      (void)c.post(Command{CommandKind::kResume, id++, 0});
      for (int k = 0; k < 200; ++k) cycle();
      if (latched()) fail("pause and resume latched a fault");
      return;
    }
    if (fault_ == Fault::kStop) {
      for (int k = 0; k < 600; ++k) cycle();
      if (latched()) fail("a stop latched a fault");
      return;
    }
    // The fault must latch; if the job ended first (a fault injected in its last cycles, where
    // a silent sensor is no longer watched), that is the run's end.
    for (int k = 0; k < 100 && !latched() && c.state() != State::kDone; ++k) cycle();
    if (c.state() == State::kDone) return;
    if (!latched()) fail("the fault did not latch within 100 cycles");
    for (int k = 0; k < 40; ++k) cycle();  // the 200 ms blackout, the stop along the path
    b.set_estop_input(false);
    b.ft_server(0)->resume();
    set_drop(b, 0.0);
    for (int k = 0; k < 400; ++k) cycle();  // drives configured again (power-cycle, EMCY)
    (void)c.post(Command{CommandKind::kReset, id++, 0});
    if (until(State::kJobLoaded, 50)) {
      ++resets_ok_;
    } else {
      ++resets_refused_;
    }
  }
  static void set_drop(sim::SimCellBoard& b, double p) {
    for (int r = 0; r < b.robot_count(); ++r) {
      for (std::size_t i = 0; i < b.drives(r).size(); ++i) b.drives(r).drive(i).set_drop_fraction(p);
    }
  }

  void sample(double t) {
    rss_last_ = rss_kib();
    fds_last_ = open_fds();
    double p50 = 0, p99 = 0, mx = 0;
    if (!wall_ns_.empty()) {
      std::sort(wall_ns_.begin(), wall_ns_.end());
      const auto at = [&](double q) {
        return 1e-3 * static_cast<double>(wall_ns_[static_cast<std::size_t>(q * static_cast<double>(wall_ns_.size() - 1))]);
      };
      p50 = at(0.5);
      p99 = at(0.99);
      mx = 1e-3 * static_cast<double>(wall_ns_.back());
    }
    std::string faults;
    for (int k = 1; k < kFaultCount; ++k) {
      faults += std::string(k > 1 ? " " : "") + kFaultNames[k] + " " + std::to_string(fault_counts_[k]);
    }
    std::printf("%8.0f %11llu %8llu %9ld %4ld %5ld %9.1f %9.1f %9.1f %-10s  clean %llu, %s\n", t,
                static_cast<unsigned long long>(cycles_), static_cast<unsigned long long>(episodes_), rss_last_,
                fds_last_, ring_max_, p50, p99, mx, wall_ns_.empty() ? "-" : to_string(max_state_),
                static_cast<unsigned long long>(fault_counts_[0]), faults.c_str());
    std::fflush(stdout);
    wall_ns_.clear();
    ring_max_ = 0;
    max_ns_ = 0;
  }

  Options o_;
  std::mt19937 rng_;
  std::vector<std::uint8_t> job_;
  std::unique_ptr<FwRuntime> rt_;
  Fault fault_ = Fault::kNone;
  std::vector<std::int64_t> wall_ns_;
  std::uint64_t cycles_ = 0, episodes_ = 0, dropped_ = 0, resets_ok_ = 0, resets_refused_ = 0;
  std::uint64_t fault_counts_[kFaultCount] = {};
  long ring_max_ = 0, rss_last_ = 0, fds_last_ = 0;
  std::int64_t max_ns_ = 0;  // the row's longest cycle and the state it began in
  State max_state_ = State::kBoot;
};

bool number(const char* s, double& out) {
  char* end = nullptr;
  out = std::strtod(s, &end);
  return end != s && *end == '\0' && out > 0.0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    double v = 0;
    if (i + 1 < argc &&
        (a == "--minutes" || a == "--sample-seconds" || a == "--rss-bound-kib" || a == "--seed" || a == "--warmup-runs") &&
        number(argv[i + 1], v)) {
      ++i;
      if (a == "--warmup-runs") o.warmup_episodes = static_cast<std::uint64_t>(v);
      if (a == "--minutes") o.minutes = v;
      if (a == "--sample-seconds") o.sample_seconds = v;
      if (a == "--rss-bound-kib") o.rss_bound_kib = static_cast<long>(v);
      if (a == "--seed") o.seed = static_cast<std::uint32_t>(v);
    } else {
      std::fprintf(stderr,
                   "coweld-soak: bad argument '%s'\nusage: coweld-soak [--minutes M] [--sample-seconds S] "
                   "[--rss-bound-kib K] [--seed N] [--warmup-runs N]  (every value > 0)\n",
                   a.c_str());
      return 2;
    }
  }
  if (o.minutes > 24 * 60 || o.sample_seconds > 3600 || o.rss_bound_kib > (1L << 30) || o.warmup_episodes > 100000) {
    std::fprintf(stderr, "coweld-soak: --minutes at most 1440, --sample-seconds at most 3600\n");
    return 2;
  }
  try {
    Soak soak(o);
    return soak.run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "coweld-soak: %s\n", e.what());
    return 1;
  }
}
