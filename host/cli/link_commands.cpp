#include "host/cli/link_commands.hpp"

#include "common/fieldbus/can_bus_state.hpp"
#include "common/files/bounded_file.hpp"
#include "common/job/job_view.hpp"
#include "common/link/cell_id.hpp"
#include "common/link/link_protocol.hpp"
#include "common/link/signing.hpp"
#include "common/link/cell_state.hpp"
#include "host/cli/cli_util.hpp"
#include "host/demo/demo_runner.hpp"
#include "host/cli/busload_commands.hpp"
#include "host/link/cell_survey.hpp"
#include "host/link/command_sender.hpp"
#include "host/link/job_uploader.hpp"
#include "host/link/log_recorder.hpp"
#include "host/link/run_report.hpp"
#include "host/link/sequence_file.hpp"
#include "host/link/status_listener.hpp"

#include <coweld_lcm/status_t.hpp>
#include <coweld_lcm/telemetry_t.hpp>
#include <lcm/lcm-cpp.hpp>

#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

namespace coweld::cli {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// LCM's own default: on a real network the controller and host share it. On a shared machine
// use it only inside a private network namespace.
constexpr const char* kDefaultUrl = "udpm://239.255.76.67:7667?ttl=0";

std::unique_ptr<lcm::LCM> open_lcm(const std::string& url) {
  auto l = std::make_unique<lcm::LCM>(url);
  if (!l->good()) throw std::runtime_error("LCM: cannot open '" + url + "'");
  return l;
}

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

/// The controller's public key every answer must verify with (--controller-key), read from
/// `file`; a UsageError naming the flag when none is given.
PublicKey controller_key(const std::string& file, const std::string& command) {
  if (file.empty()) {
    throw UsageError(command + " needs the controller's public key: --controller-key FILE (the .pub of `coweld key gen "
                     "--controller`, whose .key the controller holds as controller_secret_key_file): without it "
                     "anybody on the link could answer for the controller");
  }
  return read_public_key_file(file);
}

/// Where a link command finds its cell: --cell-id, or the cell_id of the controller
/// configuration --controller names. Several cells may share the group, so there is no
/// default: a command for the wrong physical cell is the one mistake the cell id is there to
/// prevent (the job's cell name names a layout, which several cells may weld).
struct CellFlags {
  std::string cell_id;
  std::string controller_config;
};

void add_cell_flags(CLI::App* c, CellFlags& f) {
  c->add_option("--cell-id", f.cell_id,
                "The cell on the link (its controller configuration's cell_id, 1..32 of a-z 0-9 -): only its "
                "controller acts on this, only its answers are taken");
  c->add_option("--controller", f.controller_config,
                "Take the cell id from this controller configuration (its cell_id, or its name)");
}

link::CellId resolve_cell(const CellFlags& f, const std::string& command) {
  link::CellId id;
  if (!f.cell_id.empty()) {
    const link::CellIdError e = link::CellId::parse(f.cell_id, id);
    if (e != link::CellIdError::kOk) throw UsageError("--cell-id '" + f.cell_id + "' " + link::to_string(e));
  }
  if (!f.controller_config.empty()) {
    const ControllerSummary config = read_controller_summary(f.controller_config);
    link::CellId from_config;
    (void)link::CellId::parse(config.cell_id, from_config);  // the reader checked it
    if (!f.cell_id.empty() && !(from_config == id)) {
      throw UsageError("--cell-id " + f.cell_id + " and --controller " + f.controller_config + " (cell " +
                       config.cell_id + ") contradict each other");
    }
    id = from_config;
  }
  if (id.empty()) {
    throw UsageError(command + " needs the cell: --cell-id ID or --controller CONFIG (several cells may share the "
                     "network; only the controller of that cell acts on it)");
  }
  return id;
}

/// "; also heard 3 answers of other cells" (not an error: other controllers on the group).
std::string foreign_text(std::uint64_t foreign) {
  if (foreign == 0) return "";
  return "; ignored " + std::to_string(foreign) + " answer(s) of other cells on the group";
}

/// "; ignored 2 forged and 1 replayed answers" when the listener or uploader ignored any.
std::string ignored_text(std::uint64_t forged, std::uint64_t stale) {
  if (forged == 0 && stale == 0) return "";
  return "; ignored " + std::to_string(forged) + " forged and " + std::to_string(stale) +
         " replayed or stale answer(s) that did not come from the controller's key";
}

struct StatusWait {
  std::optional<coweld_lcm::status_t> status;
  std::uint64_t forged = 0;
  std::uint64_t stale = 0;
  std::uint64_t foreign = 0;
};

/// The controller's status now: asked for with a fresh nonce, so a replayed one is never taken.
StatusWait wait_status(lcm::LCM& l, const link::CellId& cell, const PublicKey& key, double seconds) {
  link::StatusListener listener(l, cell, key);
  StatusWait w;
  w.status = listener.request(seconds);
  w.forged = listener.forged();
  w.stale = listener.stale();
  w.foreign = listener.foreign();
  return w;
}

/// "bus 1 error active, bus 2 bus off" (bus n = the n-th robot of the controller's configuration).
std::string can_text(const coweld_lcm::status_t& s) {
  std::string t;
  for (int i = 0; i < s.bus_count && i < 8; ++i) {
    const int v = s.bus_state[i];
    t += (t.empty() ? "" : ", ") + std::string("bus ") + std::to_string(i + 1) + " " +
         (v >= 0 && v <= 4 ? to_string(static_cast<CanBusState>(v)) : "unknown");
  }
  return t;
}

nlohmann::json can_json(const coweld_lcm::status_t& s) {
  nlohmann::json buses = nlohmann::json::array();
  for (int i = 0; i < s.bus_count && i < 8; ++i) {
    const int v = s.bus_state[i];
    buses.push_back(v >= 0 && v <= 4 ? to_string(static_cast<CanBusState>(v)) : "unknown");
  }
  return {{"buses", buses}, {"bus_offs", s.bus_offs}, {"error_frames", s.bus_errors}};
}

nlohmann::json status_json(const coweld_lcm::status_t& s) {
  return {{"cell_id", std::string(link::CellId::from_wire(s.cell_id).name())},
          {"state", s.state_name},
          {"fault", s.fault_kind != 0 ? s.fault_text : ""},
          {"cycle", s.cycle},
          {"job_time_s", s.job_time},
          {"job_duration_s", s.job_duration},
          {"active_slot", s.active_slot},
          {"last_command_id", s.last_command_id},
          {"last_result", s.last_result},
          {"overruns", s.overruns},
          {"latency_p50_us", s.latency_p50_ns * 1e-3},
          {"latency_p99_us", s.latency_p99_ns * 1e-3},
          {"latency_max_us", s.latency_max_ns * 1e-3},
          {"telemetry_dropped", s.telemetry_dropped},
          {"link_unsigned", s.link_unsigned},
          {"link_forged", s.link_forged},
          {"link_replayed", s.link_replayed},
          {"link_truncated", s.link_truncated},
          {"link_bad_chunks", s.link_bad_chunks},
          {"link_foreign_chunks", s.link_foreign_chunks},
          {"link_digest_mismatch", s.link_digest_mismatch},
          {"link_foreign_cell", s.link_foreign_cell},
          {"boot_id", s.boot_id},
          {"answer_sequence", s.answer_sequence},
          {"controller_unix_time_ns", s.unix_time_ns},
          {"can", can_json(s)}};
}

void print_status(const coweld_lcm::status_t& s) {
  std::cout << "cell " << link::CellId::from_wire(s.cell_id).name() << ": state " << s.state_name;
  if (s.fault_kind != 0) std::cout << " (" << s.fault_text << ")";
  std::cout << ", job " << fixed(s.job_time, 2) << " / " << fixed(s.job_duration, 2) << " s, cycle " << s.cycle
            << ", latency p99 " << fixed(s.latency_p99_ns * 1e-3, 1) << " us, overruns " << s.overruns
            << ", telemetry dropped " << s.telemetry_dropped;
  if (s.bus_count > 0)
    std::cout << "; CAN " << can_text(s) << ", bus-offs " << s.bus_offs << ", error frames " << s.bus_errors;
  // What the controller refused on the link: messages that did not verify with the host key,
  // replays (used sequence numbers), unsigned commands, undecodable messages, chunks of no
  // begun upload, chunks refused (of them: not matching their digest).
  std::cout << "\n  link refused: forged " << s.link_forged << ", replayed " << s.link_replayed << ", unsigned "
            << s.link_unsigned << ", undecodable " << s.link_truncated << ", foreign chunks " << s.link_foreign_chunks
            << ", bad chunks " << s.link_bad_chunks << " (digest mismatch " << s.link_digest_mismatch << ")"
            << "; for other cells (ignored) " << s.link_foreign_cell << "\n";
}

volatile std::sig_atomic_t g_interrupted = 0;
extern "C" void on_interrupt(int) { g_interrupted = 1; }

// ---- key gen ----
struct KeyOpts {
  std::string out = "host";
  bool force = false;
  bool controller = false;
};

void key_gen(const KeyOpts& o) {
  const fs::path pub = o.out + ".pub", sec = o.out + ".key";
  if (!o.force && (fs::exists(pub) || fs::exists(sec))) {
    throw UsageError(pub.string() + " or " + sec.string() + " exists (use --force to replace the key pair)");
  }
  init_sodium();
  const KeyPair k = generate_key_pair();
  write_secret_key_file(sec, k.secret_key);
  write_public_key_file(pub, k.public_key);
  if (o.controller) {
    std::cout << "wrote " << sec.string() << " (the controller's secret, mode 0600: install it on the controller, "
              << "controller_secret_key_file, tools/flash --controller-key; then delete this copy) and "
              << pub.string() << " (keep it on the host: --controller-key)\n";
  } else {
    std::cout << "wrote " << sec.string() << " (secret, mode 0600: keep it on the host) and " << pub.string()
              << " (install it on the controller: host_public_key_file)\n";
  }
}

// ---- upload ----
struct UploadOpts {
  std::string job;
  std::string key;
  std::string controller_key;
  CellFlags cell;
  std::string url = kDefaultUrl;
  std::size_t chunk_size = 64u * 1024u;
  double timeout = 2.0;
  std::uint64_t resume_id = 0;
  bool json = false;
};

int upload(const UploadOpts& o) {
  const link::CellId cell = resolve_cell(o.cell, "upload");
  const PublicKey ck = controller_key(o.controller_key, "upload");
  const std::vector<std::uint8_t> bytes = read_binary_file(o.job, kJobMaxFileSize, "job file");
  JobView view;
  const JobResult check = view.open(bytes);
  if (!check.ok()) throw std::runtime_error(o.job + ": not a valid job: " + check.what());
  const SecretKey sk = read_secret_key_file(o.key);
  link::SequenceFile seq(link::SequenceFile::beside(o.key));
  auto l = open_lcm(o.url);
  link::UploadOptions uo;
  uo.chunk_size = o.chunk_size;
  uo.ack_timeout = std::chrono::milliseconds(static_cast<long>(o.timeout * 1000.0));
  if (o.resume_id != 0) {
    uo.upload_id = o.resume_id;
    uo.resume = true;
  }
  uo.progress = [&](const link::UploadProgress&) {};
  link::JobUploader up(*l, cell, sk, ck, uo);
  const link::UploadResult r = up.upload(bytes, seq.next());
  if (o.json) {
    std::cout << nlohmann::json{{"accepted", r.accepted()},  {"reason", r.reason},         {"upload_id", r.upload_id},
                                {"bytes", r.bytes},          {"chunks", r.chunk_count},     {"resends", r.resends},
                                {"rounds", r.rounds},        {"seconds", r.seconds},        {"sequence", r.sequence},
                                {"answers_forged", r.answers_forged}, {"answers_stale", r.answers_stale},
                                {"answers_foreign", r.answers_foreign}, {"cell_id", std::string(cell.name())}}
                     .dump()
              << "\n";
  } else if (r.accepted()) {
    std::cout << "accepted by cell " << cell.name() << ": " << r.bytes << " bytes in " << r.chunk_count << " chunks (" << r.resends << " resent), "
              << fixed(r.seconds, 3) << " s; the controller loads it (state JobLoaded) unless it is busy"
              << ignored_text(r.answers_forged, r.answers_stale) << foreign_text(r.answers_foreign) << "\n";
  } else {
    // The uploader's reason names --resume itself when the controller lost the upload.
    std::cout << (r.outcome == link::UploadOutcome::kRejected ? "rejected: " : "no answer: ") << r.reason;
    if (r.reason.find("--resume") == std::string::npos) std::cout << " (resume with --resume " << r.upload_id << ")";
    std::cout << " (cell " << cell.name() << ")" << ignored_text(r.answers_forged, r.answers_stale)
              << foreign_text(r.answers_foreign) << "\n";
  }
  return r.accepted() ? 0 : 1;
}

// ---- commands ----
struct CommandOpts {
  std::string key;
  std::string controller_key;
  CellFlags cell;
  std::string url = kDefaultUrl;
  bool wait = false;
};

int command(CommandKind kind, const CommandOpts& o) {
  // Stop and E-stop never wait for a key: they go out first, whatever else is missing. Every
  // other command, and any --wait (it shows an answer), needs the controller's key pinned.
  const bool always = kind == CommandKind::kStop || kind == CommandKind::kEstop;
  // Even a stop names its cell: another cell's stop is not this cell's.
  const link::CellId cell = resolve_cell(o.cell, coweld::to_string(kind));
  std::optional<PublicKey> ck;
  if (!always) ck = controller_key(o.controller_key, coweld::to_string(kind));
  if (always && o.wait && !o.controller_key.empty()) ck = read_public_key_file(o.controller_key);
  std::optional<SecretKey> sk;
  std::uint64_t sequence = 0;
  if (!o.key.empty()) {
    sk = read_secret_key_file(o.key);
    sequence = link::SequenceFile(link::SequenceFile::beside(o.key)).next();
  } else if (kind != CommandKind::kStop && kind != CommandKind::kEstop) {
    throw UsageError(std::string(coweld::to_string(kind)) + " must be signed: --key SECRET_KEY_FILE");
  }
  auto l = open_lcm(o.url);
  link::CommandSender sender(*l, cell, sk);
  sender.send(kind, sequence);
  std::cout << "sent " << coweld::to_string(kind) << " to cell " << cell.name() << (sk ? " (signed, sequence " + std::to_string(sequence) + ")" : " (unsigned)")
            << "\n";
  if (o.wait && !ck) {
    throw UsageError(std::string(coweld::to_string(kind)) + " was sent; --wait needs the controller's public key to " +
                     "show its status: --controller-key FILE");
  }
  if (o.wait) {
    const StatusWait w = wait_status(*l, cell, *ck, 2.0);
    if (!w.status)
      throw std::runtime_error("no status from the controller within 2 s" + ignored_text(w.forged, w.stale));
    print_status(*w.status);
    if (w.forged + w.stale > 0) std::cout << ignored_text(w.forged, w.stale).substr(2) << "\n";
  }
  return 0;
}

// ---- status / monitor / log ----
struct ListenOpts {
  std::string url = kDefaultUrl;
  std::string controller_key;
  std::vector<std::string> controller_keys;  // status --all: any number
  CellFlags cell;
  bool all = false;
  bool json = false;
  double seconds = 2.0;
  std::string file;
};

/// `coweld status --all`: every controller that answers on the group within the window.
int status_all(const ListenOpts& o) {
  if (!o.cell.cell_id.empty() || !o.cell.controller_config.empty())
    throw UsageError("status --all lists every cell: it takes no --cell-id or --controller");
  std::vector<PublicKey> keys;
  for (const std::string& f : o.controller_keys) keys.push_back(read_public_key_file(f));
  auto l = open_lcm(o.url);
  const link::SurveyResult r = link::survey_cells(*l, keys, o.seconds);
  if (o.json) {
    nlohmann::json cells = nlohmann::json::array();
    for (const auto& c : r.cells) {
      nlohmann::json j = status_json(c.status);
      j["verified"] = c.verified;
      j["answers"] = c.answers;
      cells.push_back(j);
    }
    std::cout << nlohmann::json{{"cells", cells}, {"undecodable", r.undecodable}}.dump() << "\n";
    return 0;
  }
  std::cout << r.cells.size() << " controller(s) answered on " << o.url << " within " << fixed(o.seconds, 1)
            << " s\n";
  for (const auto& c : r.cells) {
    std::cout << "  " << std::left << std::setw(34) << c.cell_id << std::setw(14) << c.status.state_name
              << (c.verified ? "verified" : "NOT verified (no --controller-key of it given: anybody could have sent this)")
              << "\n";
  }
  return 0;
}

int status(const ListenOpts& o) {
  if (o.all) return status_all(o);
  const link::CellId cell = resolve_cell(o.cell, "status");
  if (o.controller_keys.size() > 1)
    throw UsageError("status of one cell pins one controller key: give --controller-key once (several only with --all)");
  const PublicKey ck = controller_key(o.controller_keys.empty() ? std::string() : o.controller_keys.front(), "status");
  auto l = open_lcm(o.url);
  const StatusWait w = wait_status(*l, cell, ck, o.seconds);
  if (!w.status)
    throw std::runtime_error("no status from the controller of cell " + std::string(cell.name()) + " within " +
                             fixed(o.seconds, 1) + " s on " + o.url + ignored_text(w.forged, w.stale) +
                             foreign_text(w.foreign));
  if (o.json) {
    nlohmann::json j = status_json(*w.status);
    j["answers_forged"] = w.forged;
    j["answers_stale"] = w.stale;
    j["answers_foreign"] = w.foreign;
    std::cout << j.dump() << "\n";
  } else {
    print_status(*w.status);
    if (w.forged + w.stale > 0) std::cout << ignored_text(w.forged, w.stale).substr(2) << "\n";
  }
  return 0;
}

int monitor(const ListenOpts& o) {
  const link::CellId cell = resolve_cell(o.cell, "monitor");
  const PublicKey ck = controller_key(o.controller_key, "monitor");
  auto l = open_lcm(o.url);
  const link::StatusListener m(*l, cell, ck, true);
  std::signal(SIGINT, on_interrupt);
  const auto t0 = Clock::now();
  auto next = Clock::now();
  while (!g_interrupted && (o.seconds <= 0.0 || since(t0) < o.seconds)) {
    l->handleTimeout(20);
    if (Clock::now() < next) continue;
    next = Clock::now() + std::chrono::milliseconds(250);
    std::cout << "\x1b[2J\x1b[H" << "coweld monitor  cell " << cell.name() << "  " << o.url << "  (Ctrl-C to quit)\n\n";
    if (m.status()) print_status(*m.status());
    else std::cout << "no status yet\n";
    if (m.forged() + m.stale() > 0) std::cout << ignored_text(m.forged(), m.stale()).substr(2) << "\n";
    if (m.foreign() > 0) std::cout << foreign_text(m.foreign()).substr(2) << "\n";
    if (m.telemetry()) {
      const auto& t = *m.telemetry();
      std::cout << "\n robot   |internal error| N   |wrench f| N    max|q_cmd - q| rad\n";
      for (int r = 0; r < t.robot_count; ++r) {
        const auto& e = t.internal_error[static_cast<std::size_t>(r)];
        const auto& w = t.wrench[static_cast<std::size_t>(r)];
        double track = 0.0;
        for (int a = 0; a < 6; ++a) {
          track = std::max(track, std::abs(t.q_cmd[static_cast<std::size_t>(r)][static_cast<std::size_t>(a)] -
                                           t.q[static_cast<std::size_t>(r)][static_cast<std::size_t>(a)]));
        }
        std::cout << "  " << r + 1 << "      " << std::setw(10) << fixed(std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]), 3)
                  << "        " << std::setw(10) << fixed(std::sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]), 2) << "      "
                  << std::setw(10) << fixed(track, 5) << "\n";
      }
      const double* x = t.external_error;
      std::cout << "\n external force error " << fixed(std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]), 3)
                << " N, object correction " << fixed(1e3 * std::sqrt(t.object_offset[0] * t.object_offset[0] +
                                                                      t.object_offset[1] * t.object_offset[1] +
                                                                      t.object_offset[2] * t.object_offset[2]),
                                                     3)
                << " mm, force control " << (t.closed_chain ? "on" : "off") << ", arc " << (t.arc ? "on" : "off") << "\n";
    }
    std::cout << std::flush;
  }
  return 0;
}

int log_record(const ListenOpts& o) {
  // Without a cell: the whole group, every cell's messages (each carries its cell id).
  std::optional<link::CellId> cell;
  if (!o.cell.cell_id.empty() || !o.cell.controller_config.empty()) cell = resolve_cell(o.cell, "log record");
  auto l = open_lcm(o.url);
  link::LogRecorder rec(*l, o.file);
  if (cell) rec.only_cell(*cell);
  std::signal(SIGINT, on_interrupt);
  const auto t0 = Clock::now();
  while (!g_interrupted && (o.seconds <= 0.0 || since(t0) < o.seconds)) l->handleTimeout(50);
  rec.close();
  std::cout << "recorded " << rec.events() << " messages (" << rec.telemetry() << " telemetry) into " << o.file;
  if (cell) std::cout << " of cell " << cell->name() << " (" << rec.foreign() << " of other cells skipped)";
  std::cout << "\n";
  return 0;
}

// ---- report / demo ----
struct ReportOpts {
  std::string log;
  std::string out;
  bool json = false;
};

int report(const ReportOpts& o) {
  const link::RunLog log = link::read_run_log(o.log);
  if (log.telemetry.empty()) throw std::runtime_error(o.log + ": no telemetry in the log");
  const link::RunMetrics m = link::run_metrics(log);
  std::vector<fs::path> files;
  if (!o.out.empty()) files = link::write_run_report(log, m, o.out);
  if (o.json) {
    std::cout << link::to_json(m).dump() << "\n";
    return 0;
  }
  std::cout << link::format_metrics(m);
  for (const auto& f : files) std::cout << "  wrote " << f.string() << "\n";
  return 0;
}

struct DemoOpts {
  demo::DemoOptions d;
  bool json = false;
};

int run_demo(const DemoOpts& o) {
  std::ostringstream quiet;
  const demo::DemoResult r = demo::run_demo(o.d, o.json ? static_cast<std::ostream&>(quiet) : std::cout);
  if (o.json) {
    nlohmann::json j = link::to_json(r.metrics);
    j["plan_time_s"] = r.plan_seconds;
    j["job_bytes"] = r.job_bytes;
    j["upload_time_s"] = r.upload.seconds;
    j["upload_resends"] = r.upload.resends;
    j["run_wall_time_s"] = r.run_seconds;
    j["lcm_url"] = r.lcm_url;
    nlohmann::json files = nlohmann::json::array();
    for (const auto& f : r.files) files.push_back(f.string());
    j["files"] = files;
    std::cout << j.dump() << "\n";
    return 0;
  }
  std::cout << "\n" << link::format_metrics(r.metrics);
  for (const auto& f : r.files) std::cout << "  wrote " << f.string() << "\n";
  return 0;
}

}  // namespace

void add_link_commands(CLI::App& app) {
  auto* key = app.add_subcommand("key", "Signing keys (Ed25519): the host's and the controller's");
  auto* gen = key->add_subcommand("gen", "Make a key pair: PREFIX.key (secret, 0600) and PREFIX.pub");
  auto ko = std::make_shared<KeyOpts>();
  auto* out = gen->add_option("--out", ko->out, "File prefix (default: host, or controller with --controller)");
  gen->add_flag("--force", ko->force, "Replace an existing key pair");
  gen->add_flag("--controller", ko->controller,
                "The controller's key pair (it signs its answers): PREFIX.key goes to the controller "
                "(controller_secret_key_file), PREFIX.pub stays here (--controller-key)");
  gen->callback([ko, out] {
    // Without --out, the controller's pair is not written over the host's name.
    if (ko->controller && out->count() == 0) ko->out = "controller";
    key_gen(*ko);
  });
  key->require_subcommand(1);

  auto* up = app.add_subcommand("upload", "Upload a job to the controller in signed, acknowledged chunks");
  auto uo = std::make_shared<UploadOpts>();
  up->add_option("job", uo->job, "Job file")->required();
  up->add_option("--key", uo->key, "Host secret key file")->required();
  up->add_option("--controller-key", uo->controller_key,
                 "The controller's public key file: every answer must verify with it (required)");
  add_cell_flags(up, uo->cell);
  up->add_option("--lcm-url", uo->url, "LCM URL")->capture_default_str();
  up->add_option("--chunk-size", uo->chunk_size, "Bytes per chunk (<= 262144)")->capture_default_str();
  up->add_option("--timeout", uo->timeout, "Seconds to wait for each acknowledgement")->capture_default_str();
  up->add_option("--resume", uo->resume_id, "Resume the interrupted upload with this id");
  up->add_flag("--json", uo->json, "Machine-readable result");
  up->callback([uo] {
    if (upload(*uo) != 0) throw std::runtime_error("upload failed");
  });

  const std::pair<const char*, CommandKind> cmds[] = {
      {"start", CommandKind::kStart}, {"pause", CommandKind::kPause}, {"resume", CommandKind::kResume},
      {"stop", CommandKind::kStop},   {"reset", CommandKind::kReset}, {"estop", CommandKind::kEstop}};
  for (const auto& [name, kind] : cmds) {
    auto* c = app.add_subcommand(name, std::string("Send the ") + name + " command (signed; stop and estop also unsigned)");
    auto co = std::make_shared<CommandOpts>();
    c->add_option("--key", co->key, "Host secret key file");
    c->add_option("--controller-key", co->controller_key,
                  "The controller's public key file (required, but for stop and estop without --wait)");
    add_cell_flags(c, co->cell);
    c->add_option("--lcm-url", co->url, "LCM URL")->capture_default_str();
    c->add_flag("--wait", co->wait, "Print the controller's status afterwards");
    const CommandKind k = kind;
    c->callback([co, k] { command(k, *co); });
  }

  auto* st = app.add_subcommand("status", "Print the controller's status");
  auto so = std::make_shared<ListenOpts>();
  st->add_option("--lcm-url", so->url, "LCM URL")->capture_default_str();
  st->add_option("--controller-key", so->controller_keys,
                 "The controller's public key file: only a status that verifies with it is shown (required; with "
                 "--all optional and repeatable: the answers that verify with one are marked verified)");
  add_cell_flags(st, so->cell);
  st->add_flag("--all", so->all,
               "List every controller that answers on the group within --wait seconds, by cell id (a status "
               "request without a cell id: every controller answers)");
  st->add_option("--wait", so->seconds, "Seconds to wait for a status")->capture_default_str();
  st->add_flag("--json", so->json, "Machine-readable status");
  st->callback([so] { status(*so); });

  auto* mon = app.add_subcommand("monitor", "A live table of state, forces and tracking on the terminal");
  auto mo = std::make_shared<ListenOpts>();
  mo->seconds = 0.0;
  mon->add_option("--lcm-url", mo->url, "LCM URL")->capture_default_str();
  mon->add_option("--controller-key", mo->controller_key,
                  "The controller's public key file: only answers that verify with it are shown (required)");
  add_cell_flags(mon, mo->cell);
  mon->add_option("--duration", mo->seconds, "Seconds (0 = until Ctrl-C)")->capture_default_str();
  mon->callback([mo] { monitor(*mo); });

  auto* lg = app.add_subcommand("log", "LCM log files");
  auto* rec = lg->add_subcommand("record", "Record every coweld message into an LCM log file (lcm-logplayer reads it)");
  auto ro = std::make_shared<ListenOpts>();
  ro->seconds = 0.0;
  rec->add_option("file", ro->file, "Log file")->required();
  rec->add_option("--lcm-url", ro->url, "LCM URL")->capture_default_str();
  rec->add_option("--cell-id", ro->cell.cell_id, "Record only this cell's messages (default: every cell on the group)");
  rec->add_option("--controller", ro->cell.controller_config,
                  "Record only the messages of this controller configuration's cell");
  rec->add_option("--duration", ro->seconds, "Seconds (0 = until Ctrl-C)")->capture_default_str();
  rec->callback([ro] { log_record(*ro); });
  lg->require_subcommand(1);

  auto* rep = app.add_subcommand("report", "Metrics and plots from a recorded run (LCM log file)");
  auto rpo = std::make_shared<ReportOpts>();
  rep->add_option("log", rpo->log, "LCM log file")->required();
  rep->add_option("--out", rpo->out, "Directory for the CSV and PNG plots");
  rep->add_flag("--json", rpo->json, "Metrics as JSON (coweld sim --json keys where they exist)");
  rep->callback([rpo] { report(*rpo); });

  auto* dm = app.add_subcommand("demo", "Plan the paper cell, run it on the simulated controller over LCM, report");
  auto dmo = std::make_shared<DemoOpts>();
  dm->add_option("--out", dmo->d.out, "Directory for the log, CSV and plots")->capture_default_str();
  dm->add_option("--lcm-url", dmo->d.lcm_url, "LCM URL of a real network (default: udpm in a private namespace)");
  dm->add_option("--speed", dmo->d.sim_speed, "Simulated / wall time (0 = as fast as possible)")->capture_default_str();
  dm->add_option("--job", dmo->d.job_file, "Run this job (e.g. planned with its collision checks) instead of planning the paper cell");
  dm->add_option("--config", dmo->d.controller_config,
                 "Controller configuration of the simulated board (default: data/controllers/paper-sim.yaml); its "
                 "sim.cell must be the job's cell");
  dm->add_flag("--json", dmo->json, "Print the metrics as JSON (coweld sim --json keys where they exist)");
  dm->callback([dmo] { run_demo(*dmo); });
}

}  // namespace coweld::cli
