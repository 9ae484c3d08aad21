#include "firmware/link/comms_thread.hpp"

#include "firmware/link/link_messages.hpp"

#include <coweld_lcm/status_t.hpp>
#include <coweld_lcm/telemetry_t.hpp>
#include <lcm/lcm-cpp.hpp>

#include "common/files/bounded_file.hpp"

#include <charconv>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string_view>

namespace coweld::fw {

namespace {

double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// Writes `last` to `file` through a temporary and a rename; false when any step fails.
bool write_sequence(const std::filesystem::path& file, std::uint64_t last) {
  const std::filesystem::path tmp = file.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::trunc);
    f << last << "\n";
    f.flush();
    if (!f) return false;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  return !ec;
}

}  // namespace

CommsThread::CommsThread(const CommsOptions& options, CellController& controller, JobStore& store)
    : options_(options), controller_(controller), store_(store) {
  if (options.controller_key == SecretKey{})
    throw std::runtime_error("no controller secret key (controller_secret_key_file, or --controller-secret-key): "
                             "the controller's answers could not be signed, and the host trusts no other");
  if (options.cell_id.empty())
    throw std::runtime_error("no cell id (the configuration's cell_id): several cells may share the network, "
                             "and the controller acts only on messages for its own");
  lcm_ = std::make_unique<lcm::LCM>(options.lcm_url);
  if (!lcm_->good()) throw std::runtime_error("LCM: cannot open '" + options.lcm_url + "'");
  if (options.replay_file.empty() && !options.no_replay_state)
    throw std::runtime_error("no replay state: the last accepted host sequence must outlive a restart "
                             "(--state-dir DIR), or a restarted controller obeys old signed messages again");
  if (!options.replay_file.empty()) {
    std::error_code ec;
    if (std::filesystem::exists(options.replay_file, ec)) {
      const std::string text = read_text_file(options.replay_file, kKeyFileLimit, "replay state");
      std::uint64_t last = 0;
      const char* end = text.data() + text.size();
      const auto [at, err] = std::from_chars(text.data(), end, last);
      if (err != std::errc{} || text.empty() || (at != end && std::string_view(at, static_cast<std::size_t>(end - at)) != "\n"))
        throw std::runtime_error(options.replay_file.string() + ": not a sequence number");
      guard_ = ReplayGuard(last);
      persisted_ = last;
    }
    // Written now, so that a directory that is missing or read-only stops the controller at
    // start-up instead of losing the sequence at the first job.
    if (!write_sequence(options.replay_file, guard_.last()))
      throw std::runtime_error(options.replay_file.string() + ": cannot write the replay state (is --state-dir "
                               "there and writable?)");
    persisted_ = guard_.last();
  }
  receiver_slot_ = store_.staging_slot();
  if (receiver_slot_ == kNoSlot) receiver_slot_ = 0;
  receiver_ = std::make_unique<JobReceiver>(store_.buffer(receiver_slot_), options.host_key, guard_);
  verifier_ = std::make_unique<CommandVerifier>(options.host_key, guard_);
  signer_ = std::make_unique<AnswerSigner>(options.controller_key, random_u64());
  options_.controller_key = SecretKey{};  // the signer holds the one copy kept
  server_ = std::make_unique<LinkServer>(*lcm_, options.cell_id, *receiver_, *verifier_, *signer_, options.link);
  server_->on_accept([this](JobReceiver& r, char* why, std::size_t n) { return on_accept(r, why, n); });
  server_->on_command([this](const CommandCheck& c) { on_command(c); });
  server_->on_status_request([this](std::uint64_t nonce) { pending_nonce_ = nonce; });  // the latest
}

CommsThread::~CommsThread() { stop(); }

void CommsThread::start() {
  stop_.store(false);
  thread_ = std::thread([this] {
    while (!stop_.load(std::memory_order_acquire)) poll(2);
  });
}

void CommsThread::stop() {
  stop_.store(true, std::memory_order_release);
  if (thread_.joinable()) thread_.join();
}

bool CommsThread::on_accept(JobReceiver& r, char* why, std::size_t n) {
  if (!persist_sequence()) {
    std::snprintf(why, n, "the controller cannot save its replay state (%s): no job is accepted",
                  options_.replay_file.c_str());
    return false;
  }
  if (receiver_slot_ != store_.staging_slot()) {
    std::snprintf(why, n, "busy: the previous job is still being loaded");
    return false;
  }
  if (!controller_.admit(receiver_slot_, r.job(), why, n)) return false;
  if (!controller_.post(Command{CommandKind::kLoad, ++load_id_, receiver_slot_})) {
    std::snprintf(why, n, "busy: the controller's command queue is full");
    store_.refuse(receiver_slot_);
    return false;
  }
  ++loads_;
  return true;
}

void CommsThread::on_command(const CommandCheck& check) {
  if (!check.obey()) return;  // counted by the verifier, reported in the status
  const bool always = check.command.kind == CommandKind::kStop || check.command.kind == CommandKind::kEstop;
  if (!always && !persist_sequence()) return;  // a sequence that a restart would forget
  if (check.command.kind == CommandKind::kLoad) return;  // an accepted upload loads itself
  controller_.post(check.command);
}

void CommsThread::poll(int timeout_ms) {
  server_->handle(timeout_ms);
  periodic();
}

bool CommsThread::persist_sequence() {
  if (options_.replay_file.empty() || guard_.last() == persisted_) return true;
  // Written before the message that advanced the guard is acted on; a crash between accepting
  // and writing can only make the controller refuse a message, never accept one twice.
  if (!write_sequence(options_.replay_file, guard_.last())) return false;
  persisted_ = guard_.last();
  return true;
}

void CommsThread::periodic() {
  persist_sequence();
  // Move the receiver on once the RT thread has decided on the load (taken or refused).
  if (receiver_->holding() && !store_.load_pending()) {
    const std::uint8_t slot = store_.staging_slot();
    if (slot != kNoSlot) {
      receiver_slot_ = slot;
      receiver_->rebind(store_.buffer(slot));
    }
  } else if (!receiver_->holding() && receiver_slot_ != store_.staging_slot() && !store_.load_pending()) {
    receiver_slot_ = store_.staging_slot();
    receiver_->rebind(store_.buffer(receiver_slot_));
  }
  TelemetrySample t;
  coweld_lcm::telemetry_t msg;
  const std::uint32_t dec = options_.telemetry_decimation == 0 ? 1 : options_.telemetry_decimation;
  while (controller_.pop_telemetry(t)) {
    if (t.cycle % dec != 0) continue;
    to_lcm(t, static_cast<std::int32_t>(dec), msg);
    server_->publish(msg);
    ++published_;
  }
  ControllerStatus st;
  if (controller_.read_status(st)) status_ = st;
  const double now = wall_seconds();
  const bool changed = status_.state != last_state_ || status_.last_command_id != last_command_id_ ||
                       status_.last_result != last_result_;
  // A status request is answered with its nonce, at most once per kStatusRequestInterval
  // (requests are unsigned: anybody may ask, nobody can make the controller sign faster).
  const bool answer_request = pending_nonce_ != 0 && now - last_request_answer_ >= kStatusRequestInterval;
  if (changed || answer_request || now - last_status_time_ >= 1.0 / options_.status_rate) {
    coweld_lcm::status_t s;
    to_lcm(status_, server_->counters(), s);
    s.request_nonce = answer_request ? static_cast<std::int64_t>(pending_nonce_) : 0;
    server_->publish(s);
    if (answer_request) {
      pending_nonce_ = 0;
      last_request_answer_ = now;
    }
    last_status_time_ = now;
    last_state_ = status_.state;
    last_command_id_ = status_.last_command_id;
    last_result_ = status_.last_result;
  }
}

}  // namespace coweld::fw
