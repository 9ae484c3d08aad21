#include "host/demo/demo_runner.hpp"

#include "common/files/cell_file.hpp"
#include "common/files/data_paths.hpp"
#include "host/job/job_codec.hpp"
#include "common/link/link_protocol.hpp"
#include "common/link/signing.hpp"
#include "firmware/link/comms_thread.hpp"
#include "firmware/app/fw_config.hpp"
#include "firmware/app/fw_runtime.hpp"
#include "host/link/command_sender.hpp"
#include "host/link/log_recorder.hpp"
#include "host/link/private_netns.hpp"
#include "host/link/status_listener.hpp"
#include "host/plan/planner.hpp"

#include <coweld_lcm/status_t.hpp>
#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <iomanip>
#include <ostream>
#include <stdexcept>

namespace coweld::demo {

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// The controller's state from the last status heard (Boot before any).
State state_of(const link::StatusListener& l) {
  return l.status() ? static_cast<State>(l.status()->state) : State::kBoot;
}

}  // namespace

DemoResult run_demo(const DemoOptions& o, std::ostream& progress) {
  DemoResult res;
  res.lcm_url = o.lcm_url;
  if (res.lcm_url.empty()) {
    std::string why;
    if (!link::enter_private_netns(why)) {
      throw std::runtime_error("demo: cannot make a private network namespace for udpm (" + why +
                               "); run as root, or give --lcm-url for a real network");
    }
    res.lcm_url = link::kPrivateUdpmUrl;
  } else if (res.lcm_url.rfind("memq", 0) == 0) {
    throw std::runtime_error("demo: memq:// delivers only inside one LCM instance; host and controller have one each");
  }

  // 1. Plan.
  const auto t_plan = Clock::now();
  Job job;
  if (o.job_file.empty()) {
    progress << "demo: planning cell " << o.cell << " ..." << std::endl;
    const CellModel cell = load_cell_file(resolve_cell_file(o.cell));
    plan::PlanReport rep;
    job = plan::plan_job(cell, plan::PlanOptions{}, rep);
  } else {
    job = read_job_file(o.job_file);
  }
  const std::vector<std::uint8_t> bytes = encode_job(job);
  res.plan_seconds = since(t_plan);
  res.job_bytes = bytes.size();
  std::vector<std::string> names;
  for (const auto& r : job.robots) names.push_back(r.name);
  progress << "demo: " << (o.job_file.empty() ? "planned " : "read ") << job.samples.size() << " samples (" << std::fixed << std::setprecision(1)
           << job.samples.size() * job.header.period << " s of motion), job " << bytes.size() / 1024 << " KiB, in "
           << std::setprecision(2) << res.plan_seconds << " s" << std::endl;

  // 2. The controller on the simulated board, holding a fresh host key's public half and a
  //    fresh controller key of its own (the host pins its public half).
  init_sodium();
  const KeyPair keys = generate_key_pair();
  const KeyPair controller_keys = generate_key_pair();  // the controller signs its answers with it
  fw::FwConfig config = fw::read_fw_config(o.controller_config.empty() ? data_dir() / "controllers" / "paper-sim.yaml"
                                                                        : std::filesystem::path(o.controller_config));
  config.host_public_key = keys.public_key;
  config.lcm_url = res.lcm_url;
  fw::RuntimeOptions ro;
  ro.board = fw::BoardKind::kSim;
  ro.sim_speed = o.sim_speed;
  fw::FwRuntime rt(config, ro);
  fw::CommsOptions co;
  co.lcm_url = res.lcm_url;
  co.cell_id = config.cell_id;
  co.host_key = keys.public_key;
  co.controller_key = controller_keys.secret_key;
  co.telemetry_decimation = o.telemetry_decimation;
  // The demo's key pair is made for this run and dies with it: no signed message of it can
  // outlive the controller, so there is nothing for a replay state to remember.
  co.no_replay_state = true;
  fw::CommsThread comms(co, rt.controller(), rt.store());
  rt.start();
  comms.start();
  progress << "demo: controller running on the simulated board (" << config.robots.size() << " robots, "
           << config.period * 1e3 << " ms cycle), LCM " << res.lcm_url << std::endl;

  // 3. The host: record everything, watch the status.
  lcm::LCM host(res.lcm_url);
  if (!host.good()) throw std::runtime_error("demo: LCM " + res.lcm_url + " is not usable");
  std::filesystem::create_directories(o.out);
  write_job_file(o.out / "job.job", job);  // the job that ran, for `coweld report`/`calibrate`
  res.log = o.out / "run.lcmlog";
  link::LogRecorder recorder(host, res.log);
  const link::StatusListener watch(host, config.cell_id, controller_keys.public_key);
  const auto t_run = Clock::now();
  auto wait_for = [&](auto done, double seconds, const char* what) {
    const auto t0 = Clock::now();
    while (!done()) {
      host.handleTimeout(20);
      if (since(t0) > seconds) throw std::runtime_error(std::string("demo: timed out waiting for ") + what);
    }
  };
  wait_for([&] { return state_of(watch) == State::kIdle; }, 30.0, "the controller to boot (Idle)");

  // 4. Upload the signed job in acknowledged chunks.
  std::uint64_t seq = 0;
  link::UploadOptions uo;
  uo.chunk_size = 64u * 1024u;  // fits a stock socket buffer; the link retries what is lost
  link::JobUploader uploader(host, config.cell_id, keys.secret_key, controller_keys.public_key, uo);
  res.upload = uploader.upload(bytes, ++seq);
  if (!res.upload.accepted()) throw std::runtime_error("demo: upload not accepted: " + res.upload.reason);
  progress << "demo: uploaded " << res.upload.bytes << " bytes in " << res.upload.chunk_count << " chunks ("
           << res.upload.resends << " resent) in " << std::setprecision(3) << res.upload.seconds << " s" << std::endl;
  wait_for([&] { return state_of(watch) == State::kJobLoaded; }, 10.0, "the job to load");

  // 5. Start and weld.
  link::CommandSender sender(host, config.cell_id, keys.secret_key);
  sender.send(CommandKind::kStart, ++seq);
  double next_print = 0.0;
  wait_for(
      [&] {
        const State s = state_of(watch);
        if (since(t_run) >= next_print) {
          progress << "demo: " << std::left << std::setw(9) << coweld::to_string(s) << std::right << " job time "
                   << std::setprecision(1) << watch.status()->job_time << " / " << watch.status()->job_duration << " s" << std::endl;
          next_print += 2.0;
        }
        return s == State::kDone || s == State::kFault || s == State::kEstop;
      },
      o.timeout, "the job to finish");
  // Let the last telemetry and status arrive, then shut the controller down.
  const auto t_tail = Clock::now();
  while (since(t_tail) < 0.5) host.handleTimeout(20);
  comms.stop();
  rt.stop();
  recorder.close();
  res.run_seconds = since(t_run);
  // What signing every answer cost the controller's comms thread.
  const std::uint64_t signed_answers = comms.signer().signed_answers();
  progress << "demo: the controller signed " << signed_answers << " answers (acks, status, telemetry) in "
           << std::setprecision(3) << comms.signer().sign_seconds() << " s on its comms thread ("
           << std::setprecision(1)
           << (signed_answers > 0 ? 1e6 * comms.signer().sign_seconds() / static_cast<double>(signed_answers) : 0.0)
           << " us each); the host ignored " << watch.forged() << " forged and " << watch.stale()
           << " stale status messages" << std::endl;

  // 6. Report from the recorded log, as `coweld report` does.
  const link::RunLog log = link::read_run_log(res.log);
  res.metrics = link::run_metrics(log, names);
  res.files = link::write_run_report(log, res.metrics, o.out);
  res.files.insert(res.files.begin(), res.log);
  if (state_of(watch) != State::kDone) {
    throw std::runtime_error("demo: the job ended in " + std::string(coweld::to_string(state_of(watch))) + ": " +
                             watch.status()->fault_text + " (log and plots in " + o.out.string() + ")");
  }
  return res;
}

}  // namespace coweld::demo
