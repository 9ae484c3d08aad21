#pragma once
// The controller's end of the host link on an LCM instance (comms thread, non-RT): feeds job
// begins, chunks and commits to a JobReceiver and publishes its acks (one for every begin and
// every commit that verifies or cannot be verified yet, none for a forged one; and one when an
// upload's last chunk arrives), checks commands with a CommandVerifier and hands each one to a
// callback, and publishes status and telemetry.
// Call handle() in the comms thread's loop; the callbacks run inside it.
//
// Every answer (acks, status, telemetry) is signed with the controller's key by an
// AnswerSigner (answer_signer.hpp) and published as the signed bytes. An ack carries the
// request_digest of the begin or commit it answers (the COMPLETE notice: of its upload's
// begin). A begin whose signature does not verify, and a genuine begin whose sequence number is
// used up (a replay: not the upload in progress sent again), get no answer at all.
//
// Begins and chunks are read in place from LCM's receive buffer (link_protocol.hpp
// decode_begin, decode_chunk), and
// commits and commands decode into members without allocating; liblcm itself allocates when
// it receives and publishes, which is why this lives in the comms thread, never the RT one.
//
// A status_request_t (unsigned: anybody may ask) is handed to a callback with its nonce; the
// caller answers with a signed status carrying it, which proves the status newer than the
// request.
//
// Several cells on one group (cell_id.hpp): the server belongs to one cell. Every message
// whose cell_id is not that cell's is counted (LinkCounters::foreign_cell) and dropped before
// it is decoded further, verified or answered: it is another controller's business, and not
// one of this controller's refusals. A status request with no cell id (all zeros) is answered
// by every controller (`coweld status --all`). Every answer carries the cell id, inside the
// signature.
//
// Loss injection for tests: a seeded fraction of incoming chunks and of outgoing acks is
// dropped on purpose.

#include "common/rt/loss_injector.hpp"
#include "common/link/cell_id.hpp"
#include "common/link/signing.hpp"
#include "firmware/link/answer_signer.hpp"
#include "firmware/link/command_verifier.hpp"
#include "firmware/link/job_receiver.hpp"

#include <coweld_lcm/command_t.hpp>
#include <coweld_lcm/job_ack_t.hpp>
#include <coweld_lcm/job_commit_t.hpp>
#include <coweld_lcm/status_request_t.hpp>

#include <cstdint>
#include <functional>
#include <string>

namespace lcm {
class LCM;
class ReceiveBuffer;
class Subscription;
}  // namespace lcm

namespace coweld_lcm {
class status_t;
class telemetry_t;
}  // namespace coweld_lcm

namespace coweld::fw {

class LinkServer {
 public:
  struct Options {
    double chunk_loss = 0.0;  // fraction of incoming chunks dropped (tests)
    double ack_loss = 0.0;    // fraction of outgoing acks dropped (tests)
    std::uint64_t loss_seed = 1;
    int chunk_queue = 64;     // chunks LCM may queue for handle() before it drops (udpm)
  };
  struct Stats {
    std::uint64_t begins = 0;
    std::uint64_t chunks = 0;         // chunk messages handled (after injected loss)
    std::uint64_t commits = 0;
    std::uint64_t commands = 0;
    std::uint64_t acks_sent = 0;
    std::uint64_t chunks_dropped = 0;  // injected
    std::uint64_t acks_dropped = 0;    // injected
  };
  /// Called for every command that decoded, obeyed or not (check.obey()).
  using CommandHandler = std::function<void(const CommandCheck&)>;
  /// Called once when an upload has been accepted (the receiver holds the job), before the
  /// verdict is sent. Returning false (with a reason in why) turns it into REJECTED.
  using AcceptHandler = std::function<bool(JobReceiver&, char* why, std::size_t why_size)>;
  /// Called for every status_request_t that decodes, with its nonce (non-zero): the caller
  /// publishes a status carrying it (comms_thread.hpp rate-limits the answers).
  using StatusRequestHandler = std::function<void(std::uint64_t nonce)>;

  /// Subscribes on `lcm` (which must outlive this) for the cell `cell` (a valid, non-empty
  /// id: the caller checked it). receiver, verifier and signer must outlive this too.
  LinkServer(lcm::LCM& lcm, const link::CellId& cell, JobReceiver& receiver,
             CommandVerifier& verifier, AnswerSigner& signer, Options options);
  LinkServer(lcm::LCM& lcm, const link::CellId& cell, JobReceiver& receiver,
             CommandVerifier& verifier, AnswerSigner& signer)
      : LinkServer(lcm, cell, receiver, verifier, signer, Options{}) {}
  ~LinkServer();
  LinkServer(const LinkServer&) = delete;
  LinkServer& operator=(const LinkServer&) = delete;

  void on_command(CommandHandler h) { command_handler_ = std::move(h); }
  void on_accept(AcceptHandler h) { accept_handler_ = std::move(h); }
  void on_status_request(StatusRequestHandler h) { status_request_handler_ = std::move(h); }
  /// Receive uploads with another receiver from now on (e.g. one per job buffer).
  void set_receiver(JobReceiver& receiver) noexcept { receiver_ = &receiver; }

  /// lcm.handleTimeout(timeout_ms): >0 a message was handled, 0 timeout, <0 error.
  int handle(int timeout_ms);

  /// Stamped, signed (AnswerSigner::seal) and published.
  void publish(coweld_lcm::status_t& status);
  void publish(coweld_lcm::telemetry_t& telemetry);

  /// Receiver's + verifier's counters + messages that did not decode here.
  [[nodiscard]] LinkCounters counters() const noexcept;
  [[nodiscard]] const Stats& stats() const noexcept { return stats_; }

 private:
  void handle_begin(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void handle_chunk(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void handle_commit(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void handle_command(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  void handle_status_request(const lcm::ReceiveBuffer* rbuf, const std::string& channel);
  /// ack_ as a signed job_ack_t answering the request whose request_digest is `request`.
  void send_ack(const Digest& request);
  /// True when `wire` is this controller's cell; else counts a foreign message.
  bool mine(const link::CellId& wire) noexcept;
  /// Publishes the signed bytes of `m` (its cell_id set to this cell's) on `channel`.
  template <class M>
  void publish_signed(const char* channel, M& m);

  lcm::LCM* lcm_;
  link::CellId cell_;
  JobReceiver* receiver_;
  CommandVerifier* verifier_;
  AnswerSigner* signer_;
  LossInjector chunk_loss_;
  LossInjector ack_loss_;
  lcm::Subscription* subs_[5] = {nullptr, nullptr, nullptr, nullptr, nullptr};
  CommandHandler command_handler_;
  StatusRequestHandler status_request_handler_;
  AcceptHandler accept_handler_;
  coweld_lcm::job_commit_t commit_msg_{};
  coweld_lcm::command_t command_msg_{};
  coweld_lcm::status_request_t status_request_msg_{};
  coweld_lcm::job_ack_t ack_msg_{};
  UploadAck ack_{};
  Digest begin_request_{};    // request_digest of the begin of the upload being received
  UploadAck last_verdict_{};  // of the last decided upload, for commits repeated after a rebind
  LinkCounters decode_counters_;
  Stats stats_;
};

}  // namespace coweld::fw
