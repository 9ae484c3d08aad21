// coweld-fw: the controller firmware program.
//
//   coweld-fw --board sim|linux --config FILE --state-dir DIR [--host-key FILE] [--controller-secret-key FILE]
//             [--allow-non-rt] [--no-io]
//             --state-dir keeps the last host sequence across restarts (required; --no-replay-state,
//             memory only, is for tests)
//             --board linux needs the config's io section (the CiA 401 I/O module) or --no-io
//             (bring-up and latency checks only: no discrete I/O, no job can start)
//   coweld-fw --check-config FILE          parse and check a configuration, print a summary
//   coweld-fw --print-state-machine        every transition, one per line
//   coweld-fw --preflight --config FILE [--fix]   is this board ready? (firmware/app/preflight.hpp)
//   coweld-fw --commission --config FILE [--board sim|linux] [--json] [--sim-drive-fault R:A:KIND]...
//             bring every drive up without enabling it and report (firmware/app/commission.hpp)
//   coweld-fw --ft-check --config FILE [--board sim|linux] [--robot R] [--duration S] [--json]
//             [--load-kg M [--load-offset X,Y,Z] [--yes]] [--cell FILE] [--sim-ft-fault R:KIND]...
//             prove each wrist F/T sensor: status, rate, counts per unit, frame
//             (firmware/app/ft_check.hpp)
//
// Start-up: read the configuration (every error names file, line and key), load the host's
// public key (no key, no run: unsigned jobs are never accepted) and the controller's own secret
// key (no key, no run: the host trusts no unsigned answer), build the board, the buses,
// the job store and the RT core (firmware/app/fw_runtime.hpp), then on the RT thread lock memory,
// switch to SCHED_FIFO and pin the CPU (linux board; failures are fatal unless
// --allow-non-rt), then run: the executive on the RT thread, LCM on the comms thread.
// SIGINT / SIGTERM: a stop command (controlled stop along the path when the robots move),
// then the drives are off and the program exits. It always comes up in Idle with the drives
// off and never resumes a job by itself.
// Exit codes: 0 after a clean shutdown, 1 when the run failed, 2 for bad arguments or input.
#include "board/linux/rt_setup.hpp"
#include "board/sim/sim_cell_board.hpp"
#include "common/link/signing.hpp"
#include "firmware/link/comms_thread.hpp"
#include "firmware/app/commission.hpp"
#include "firmware/app/fw_config.hpp"
#include "firmware/app/fw_runtime.hpp"
#include "firmware/app/ft_check.hpp"
#include "firmware/app/preflight.hpp"
#include "firmware/safety/state_machine.hpp"

#include <CLI/CLI.hpp>

#include <atomic>
#include <chrono>
#include <csignal>
#include <filesystem>
#include <cstdio>
#include <iostream>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) { g_stop.store(true); }

struct RtContext {
  coweld::board::RtSetupOptions options;
  bool apply = false;
  std::mutex mutex;
  std::string report;
  std::string error;
  bool done = false;
};

void rt_thread_setup(void* p) {
  auto* c = static_cast<RtContext*>(p);
  std::string report, error;
  if (c->apply) {
    try {
      report = coweld::board::format_report(coweld::board::setup_rt(c->options));
    } catch (const std::exception& e) {
      error = e.what();
    }
  }
  const std::lock_guard<std::mutex> lock(c->mutex);
  c->report = report;
  c->error = error;
  c->done = true;
}

void print_summary(const coweld::fw::FwConfig& c) {
  std::printf("%s: %s, period %.4f s, %zu robots, lcm %s, host key %s, controller key %s\n", c.file.string().c_str(),
              c.name.c_str(), c.period, c.robots.size(), c.lcm_url.c_str(), c.host_public_key ? "set" : "not set",
              c.controller_secret_key ? "set" : "not set");
  for (const auto& r : c.robots) {
    std::printf("  %-8s %-10s can %-9s %s%s\n", r.name.c_str(), r.model.name.c_str(), coweld::fw::to_string(r.can.kind),
                r.can.interface.c_str(), r.ft ? "  F/T" : "");
  }
  if (c.io) {
    std::printf("  io       CiA 401 node %u on %s, %u output / %u input bytes\n", unsigned{c.io->module.node},
                c.io->can.interface.c_str(), unsigned{c.io->module.output_bytes}, unsigned{c.io->module.input_bytes});
  }
}

/// The command line.
struct Args {
  bool print_sm = false;
  std::string board = "sim";
  std::string config_file;
  std::string check_config;
  std::string host_key_file;
  std::string controller_key_file;
  bool allow_non_rt = false;
  bool no_io = false;
  bool test_bus = false;
  double sim_speed = 1.0;
  double run_for = 0.0;
  std::string lcm_url;
  std::string state_dir;
  bool no_replay_state = false;
  bool preflight = false;
  bool preflight_fix = false;
  bool commission = false;
  bool json = false;
  std::vector<std::string> sim_drive_faults;
  // --ft-check (firmware/app/ft_check.hpp)
  bool ft_check = false;
  std::string ft_robot;
  double ft_duration = 3.0;
  double load_kg = 0.0;
  std::vector<double> load_offset;
  bool yes = false;
  std::string cell_file;
  std::vector<std::string> sim_ft_faults;
};

/// --ft-check's options on the command line.
void add_ft_check_options(CLI::App& app, Args& a) {
  app.add_flag("--ft-check", a.ft_check,
               "Prove each wrist F/T sensor (status, rate; with --load-kg counts per unit and frame); exit 1 "
               "naming each refusal");
  app.add_option("--robot", a.ft_robot, "With --ft-check: only this robot's sensor");
  app.add_option("--duration", a.ft_duration, "With --ft-check: seconds over which the rate is measured")
      ->check(CLI::PositiveNumber);
  app.add_option("--load-kg", a.load_kg, "With --ft-check: the known load a person hangs on the gripper, kg")
      ->check(CLI::PositiveNumber);
  app.add_option("--load-offset", a.load_offset, "With --load-kg: its centre of mass X,Y,Z in the TCP frame, m")
      ->delimiter(',')
      ->expected(3);
  app.add_flag("--yes", a.yes, "With --load-kg: do not wait for enter (the load is already hung, or a script hangs it)");
  app.add_option("--cell", a.cell_file, "With --ft-check: the cell file whose bases and tools give the TCP pose");
  app.add_option("--sim-ft-fault", a.sim_ft_faults,
                 "With --ft-check on the sim board: ROBOT:KIND, a sensor that is not as configured (scale=F, "
                 "rotate=DEG, rate=HZ, status[=WORD])");
}

/// --ft-check: the exit code.
int run_ft_check(const Args& a, const coweld::fw::FwConfig& config) {
  using namespace coweld::fw;
  FtCheckOptions o;
  o.board = a.board == "linux" ? BoardKind::kLinux : BoardKind::kSim;
  o.json = a.json;
  o.robot = a.ft_robot;
  o.duration = a.ft_duration;
  if (a.load_kg > 0.0) o.load_kg = a.load_kg;
  if (a.load_offset.size() == 3) o.load_offset = coweld::Vec3(a.load_offset[0], a.load_offset[1], a.load_offset[2]);
  o.yes = a.yes;
  o.test_bus = a.test_bus;
  if (!a.cell_file.empty()) o.cell = a.cell_file;
  try {
    for (const std::string& s : a.sim_ft_faults) o.sim_ft_faults.push_back(parse_sim_ft_fault_spec(s));
  } catch (const std::exception& e) {
    std::cerr << "coweld-fw: " << e.what() << "\n";
    return 2;
  }
  return ft_check_main(config, o, std::cout, std::cerr);
}

/// Option parsing into `a`; an exit code when the program ends here (--help, --version, a
/// parse error).
std::optional<int> parse_args(int argc, char** argv, Args& a) {
  CLI::App app{"coweld-fw: cooperative welding cell controller"};
  app.set_version_flag("--version", "coweld-fw 0.1.0");
  app.add_flag("--print-state-machine", a.print_sm, "Print every transition of the state machine, one per line");
  app.add_flag("--preflight", a.preflight, "Check that this board is ready (kernel, limits, CPU, CAN, F/T); exit 1 on FAIL");
  app.add_flag("--fix", a.preflight_fix, "With --preflight: fix the CAN interfaces (bitrate and up, restart-ms 100, txqueuelen 64)");
  app.add_flag("--commission", a.commission,
               "Bring every drive up (never enabled) and report identity, objects, mode, heartbeat, units, "
               "position; exit 1 naming each drive that disagrees");
  app.add_flag("--json", a.json, "With --commission or --ft-check: the report as JSON");
  app.add_option("--sim-drive-fault", a.sim_drive_faults,
                 "With --commission on the sim board: ROBOT:AXIS:KIND, a drive that misbehaves (wrong-identity, "
                 "abort-writes, no-bootup, no-csp)");
  app.add_option("--check-config", a.check_config, "Check a configuration file and print a summary");
  app.add_option("--board", a.board, "sim | linux")->check(CLI::IsMember({"sim", "linux"}));
  app.add_option("--config", a.config_file, "Controller configuration file (coweld-fw/1)");
  app.add_option("--host-key", a.host_key_file, "The host's Ed25519 public key file (overrides the configuration's)");
  app.add_option("--controller-secret-key", a.controller_key_file,
                 "The controller's own Ed25519 secret key file, which signs its answers (overrides the "
                 "configuration's controller_secret_key_file; mode 0600)");
  app.add_option("--state-dir", a.state_dir,
                 "Keep the last accepted host sequence number here across restarts (e.g. /var/lib/coweld)");
  app.add_flag("--no-replay-state", a.no_replay_state,
               "Tests only: keep the last host sequence in memory (a restart would obey old signed messages again)");
  app.add_option("--lcm-url", a.lcm_url, "LCM URL (overrides the configuration's lcm_url)");
  app.add_flag("--allow-non-rt", a.allow_non_rt, "Run even when memory locking, SCHED_FIFO or pinning fail");
  app.add_flag("--no-io", a.no_io,
               "linux board: run without discrete I/O, even when the config has an io section (bring-up and "
               "latency checks only: no start is accepted and no drive is ever enabled)");
  app.add_flag("--test-bus", a.test_bus,
               "linux board: accept a UDP (cannelloni) CAN bus, for a bench run against simulated or bridged "
               "drives; without it the linux board drives robots over SocketCAN only");
  app.add_option("--sim-speed", a.sim_speed, "sim board: max simulated/wall time ratio (0 = as fast as possible)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--run-for", a.run_for, "Exit after this many seconds (0 = until SIGINT/SIGTERM)")
      ->check(CLI::NonNegativeNumber);
  add_ft_check_options(app, a);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : 2;
  }
  return std::nullopt;
}

/// --print-state-machine: every transition, one per line.
int print_transitions() {
  const std::size_t n = coweld::fw::print_state_machine(nullptr, 0);
  std::vector<char> buf(n + 1);
  coweld::fw::print_state_machine(buf.data(), buf.size());
  std::fputs(buf.data(), stdout);
  return 0;
}

/// The configuration (of --check-config or --config) with the command line's overrides;
/// false after saying why it cannot be read.
bool read_config(const Args& a, coweld::fw::FwConfig& config) {
  using namespace coweld;
  using namespace coweld::fw;
  try {
    config = read_fw_config(a.check_config.empty() ? a.config_file : a.check_config);
    if (!a.host_key_file.empty()) config.host_public_key = read_public_key_file(a.host_key_file);
    if (!a.controller_key_file.empty()) {
      try {
        config.controller_secret_key = read_secret_key_file(a.controller_key_file);
      } catch (const std::exception& e) {
        throw std::runtime_error(std::string("--controller-secret-key: ") + e.what());
      }
    }
    if (!a.lcm_url.empty()) config.lcm_url = a.lcm_url;
  } catch (const std::exception& e) {
    std::cerr << "coweld-fw: " << e.what() << "\n";
    return false;
  }
  return true;
}

/// Whether the controller can run with these arguments and this configuration; false after
/// saying why not.
bool check_run_args(const Args& a, const coweld::fw::FwConfig& config) {
  if (a.config_file.empty()) {
    std::cerr << "coweld-fw: --config FILE is required (or --print-state-machine, --check-config FILE)\n";
    return false;
  }
  if (!config.host_public_key) {
    std::cerr << "coweld-fw: " << config.file.string()
              << ": no host public key (host_public_key, host_public_key_file or --host-key): "
                 "without it no job could ever be accepted\n";
    return false;
  }
  if (!config.controller_secret_key) {
    std::cerr << "coweld-fw: " << config.file.string()
              << ": no controller secret key (controller_secret_key_file or --controller-secret-key; coweld key gen "
                 "--controller makes one): the controller signs every answer with it, and the host trusts no "
                 "other\n";
    return false;
  }
  if (a.board == "linux" && !config.io && !a.no_io) {
    std::cerr << "coweld-fw: " << config.file.string()
              << ": --board linux needs an io section (the CiA 401 I/O module: grippers, clamp, arc, part "
                 "present, E-stop chain) in the configuration, or --no-io for bring-up and latency checks "
                 "without discrete I/O\n";
    return false;
  }
  if (a.board == "linux" && config.io && a.no_io) {
    std::cerr << "coweld-fw: --no-io: the configured I/O module (" << config.io->can.interface
              << ") is not used; no job can start\n";
  }
  return true;
}

/// Shutdown: the comms thread ends first (the command ring has one producer), then a stop
/// along the path if the robots move, a wait for standstill (10 s at most), and the end state.
void shut_down(coweld::fw::FwRuntime& rt, coweld::fw::CommsThread& comms) {
  using namespace coweld;
  using namespace coweld::fw;
  comms.stop();
  rt.controller().post(Command{CommandKind::kStop, 0, 0});
  const auto t1 = std::chrono::steady_clock::now();
  while (is_moving(rt.controller().published_state()) &&
         std::chrono::steady_clock::now() - t1 < std::chrono::seconds(10)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  rt.stop();
  std::printf("coweld-fw: stopped in %s after %llu cycles\n", to_string(rt.controller().published_state()),
              static_cast<unsigned long long>(rt.controller().published_cycles()));
  // Why, when it faulted: the operator reading the console must not need a status client.
  ControllerStatus last;
  if (rt.controller().read_status(last) && last.fault.present()) {
    std::array<char, 256> text{};
    format_fault(last.fault, text.data(), text.size());
    std::printf("coweld-fw: fault: %s\n", text.data());
  }
}

/// Running the controller: the runtime and the comms thread, the RT set-up on the RT thread,
/// then until SIGINT / SIGTERM (or --run-for); the exit code.
int run_controller(const Args& a, const coweld::fw::FwConfig& config) {
  using namespace coweld;
  using namespace coweld::fw;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  try {
    RuntimeOptions ro;
    ro.board = a.board == "linux" ? BoardKind::kLinux : BoardKind::kSim;
    ro.sim_speed = a.sim_speed;
    ro.linux_io_absent_ok = a.no_io;
    ro.allow_motion = !a.no_io;
    ro.test_bus = a.test_bus;
    FwRuntime rt(config, ro);
    CommsOptions co;
    co.lcm_url = config.lcm_url;
    co.cell_id = config.cell_id;
    co.host_key = *config.host_public_key;
    co.controller_key = *config.controller_secret_key;
    co.telemetry_decimation = config.telemetry_decimation;
    if (!a.state_dir.empty()) co.replay_file = std::filesystem::path(a.state_dir) / "host-sequence";
    co.no_replay_state = a.no_replay_state;
    CommsThread comms(co, rt.controller(), rt.store());

    RtContext ctx;
    ctx.apply = ro.board == BoardKind::kLinux;
    ctx.options.lock_memory = config.rt.lock_memory;
    ctx.options.priority = config.rt.priority;
    ctx.options.cpu = config.rt.cpu;
    ctx.options.allow_non_rt = a.allow_non_rt;
    rt.start(&rt_thread_setup, &ctx);
    for (;;) {  // the RT set-up runs first on the RT thread
      {
        const std::lock_guard<std::mutex> lock(ctx.mutex);
        if (ctx.done) break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    if (!ctx.error.empty()) {
      rt.stop();
      std::cerr << "coweld-fw: real-time set-up failed (use --allow-non-rt to run anyway): " << ctx.error << "\n";
      return 1;
    }
    if (!ctx.report.empty()) std::cout << ctx.report << std::flush;
    comms.start();
    std::printf("coweld-fw: %s board, %s, cell %s, period %.1f ms, lcm %s: running\n", a.board.c_str(),
                config.name.c_str(), std::string(config.cell_id.name()).c_str(), config.period * 1e3,
                config.lcm_url.c_str());
    std::fflush(stdout);
    const auto t0 = std::chrono::steady_clock::now();
    while (!g_stop.load()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      if (a.run_for > 0.0 &&
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() >= a.run_for)
        break;
    }
    shut_down(rt, comms);
  } catch (const std::exception& e) {
    std::cerr << "coweld-fw: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  if (const std::optional<int> rc = parse_args(argc, argv, a)) return *rc;
  // The print modes.
  if (a.print_sm) return print_transitions();
  if (a.preflight) {
    coweld::fw::PreflightOptions po;
    po.fix = a.preflight_fix;
    po.test_bus = a.test_bus;
    return coweld::fw::preflight_main(a.config_file, po, std::cout);
  }
  coweld::fw::FwConfig config;
  if (!read_config(a, config)) return 2;
  if (!a.check_config.empty()) {
    print_summary(config);
    return 0;
  }
  if (a.commission) {
    coweld::fw::CommissionOptions co;
    co.board = a.board == "linux" ? coweld::fw::BoardKind::kLinux : coweld::fw::BoardKind::kSim;
    co.json = a.json;
    co.test_bus = a.test_bus;
    try {
      for (const std::string& s : a.sim_drive_faults) co.sim_drive_faults.push_back(coweld::fw::parse_sim_drive_fault_spec(s));
    } catch (const std::exception& e) {
      std::cerr << "coweld-fw: " << e.what() << "\n";
      return 2;
    }
    if (!co.sim_drive_faults.empty() && co.board != coweld::fw::BoardKind::kSim) {
      std::cerr << "coweld-fw: --sim-drive-fault needs --board sim\n";
      return 2;
    }
    return coweld::fw::commission_main(config, co, std::cout, std::cerr);
  }
  if (a.ft_check) return run_ft_check(a, config);
  // Running the controller.
  if (!check_run_args(a, config)) return 2;
  return run_controller(a, config);
}
