#pragma once
// The controller's comms thread: non-RT, between LCM and the RT core through the lock-free
// queues of common/link/controller_api.hpp.
//
//  - uploads: after a signed begin (host key, a sequence number from the same ReplayGuard as
//    commands, persisted in replay_file), a JobReceiver assembles the begun upload's chunks
//    (each checked against its digest in the begin) straight into the job store's staging buffer;
//    an accepted (signed, CRC-checked, whole-job validated) upload is admitted by the
//    controller (cell, robots, period, program) and loaded with a load command; when the RT
//    thread has taken or refused it, the receiver moves to the next staging buffer. A refused
//    admission is answered REJECTED with the controller's reason.
//  - commands: verified (Ed25519 + sequence; stop and E-stop always obeyed), then posted to
//    the RT core's command ring. A full ring is counted by the controller.
//  - telemetry: every sample the RT thread produced is taken from its ring; every
//    decimation-th is published. The RT thread never waits: a full ring drops and counts.
//  - status: published at status_rate and whenever the state or last command changes, and in
//    answer to a status request (status_request_t: the status carries its nonce; at most one
//    answer per kStatusRequestInterval, to the latest request).
//  - every answer (acks, status, telemetry) is signed here with the controller's own key
//    (AnswerSigner; a fresh random boot id per start), never on the RT thread.
// Start with start() (own thread) or drive it with poll() from a loop of the caller's.

#include "common/link/signing.hpp"
#include "firmware/control/cell_controller.hpp"
#include "firmware/link/answer_signer.hpp"
#include "firmware/link/command_verifier.hpp"
#include "firmware/link/job_receiver.hpp"
#include "firmware/control/job_store.hpp"
#include "firmware/link/link_server.hpp"

#include <atomic>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>

namespace lcm {
class LCM;
}

namespace coweld::fw {

struct CommsOptions {
  std::string lcm_url = "memq://";
  /// The controller's cell (fw_config cell_id): it acts only on messages for it, and every
  /// answer carries it. Required (an empty id is refused at construction).
  link::CellId cell_id{};
  PublicKey host_key{};
  /// The controller's own secret key: every answer is signed with it. Required (an all-zero
  /// key is refused at construction).
  SecretKey controller_key{};
  std::uint32_t telemetry_decimation = 10;
  double status_rate = 10.0;  // Hz
  LinkServer::Options link;   // loss injection (tests)
  /// Where the last accepted host sequence number is kept across restarts. It must be given
  /// (and writable: it is written at construction) unless no_replay_state says otherwise.
  std::filesystem::path replay_file;
  /// Keep the sequence in memory only, so that a restarted controller would obey an old signed
  /// message again: for tests, and for a demo whose host key lives for one run only.
  bool no_replay_state = false;
};

class CommsThread {
 public:
  /// Opens LCM at the URL and the replay state; throws std::runtime_error when it cannot (no
  /// controller key, no replay_file without no_replay_state, a replay file that cannot be read
  /// or written).
  CommsThread(const CommsOptions& options, CellController& controller, JobStore& store);
  ~CommsThread();
  CommsThread(const CommsThread&) = delete;
  CommsThread& operator=(const CommsThread&) = delete;

  void start();
  void stop();
  /// One iteration: handle LCM messages for up to timeout_ms, then the periodic work.
  void poll(int timeout_ms);

  const LinkServer& server() const noexcept { return *server_; }
  const AnswerSigner& signer() const noexcept { return *signer_; }
  std::uint64_t telemetry_published() const noexcept { return published_; }
  std::uint64_t loads_posted() const noexcept { return loads_; }

 private:
  bool on_accept(JobReceiver& r, char* why, std::size_t n);
  void on_command(const CommandCheck& check);
  void periodic();
  /// Writes the guard's last sequence to replay_file when it changed; false when that fails
  /// (then nothing signed is obeyed until a write succeeds: only stop and E-stop).
  bool persist_sequence();

  CommsOptions options_;
  CellController& controller_;
  JobStore& store_;
  std::unique_ptr<lcm::LCM> lcm_;
  ReplayGuard guard_;
  std::uint64_t persisted_ = 0;
  std::unique_ptr<JobReceiver> receiver_;
  std::unique_ptr<CommandVerifier> verifier_;
  std::unique_ptr<AnswerSigner> signer_;
  std::unique_ptr<LinkServer> server_;
  std::uint8_t receiver_slot_ = kNoSlot;
  ControllerStatus status_{};
  State last_state_ = State::kBoot;
  std::uint32_t last_command_id_ = 0;
  CommandResult last_result_ = CommandResult::kNone;
  double last_status_time_ = -1e9;
  static constexpr double kStatusRequestInterval = 0.05;  // s between answers to requests
  std::uint64_t pending_nonce_ = 0;      // of the latest status request not yet answered
  double last_request_answer_ = -1e9;
  std::uint64_t published_ = 0;
  std::uint64_t loads_ = 0;
  std::uint32_t load_id_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace coweld::fw
