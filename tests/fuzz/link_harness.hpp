#pragma once
// The controller's comms-thread side of the link as the fuzz targets drive it: a LinkServer
// with its JobReceiver, CommandVerifier and AnswerSigner on an in-process LCM (memq://), built
// fresh for every input so that no state leaks from one input to the next (the LCM instance
// is shared, its queue empty between inputs). Messages are
// published on memq and handled by the real handlers (the bytes reach link::decode_begin,
// decode_chunk and the generated decoders exactly as they arrive from udpm). Every ack the
// server publishes is collected, verified with the controller key and decoded.

#include "common/job/job_view.hpp"
#include "tests/support/test_cell.hpp"
#include "common/link/answer_signing.hpp"
#include "common/link/link_protocol.hpp"
#include "common/link/signing.hpp"
#include "firmware/link/answer_signer.hpp"
#include "firmware/link/command_verifier.hpp"
#include "firmware/link/job_receiver.hpp"
#include "firmware/link/link_server.hpp"
#include "host/link/lcm_decode.hpp"

#include <coweld_lcm/job_ack_t.hpp>
#include <lcm/lcm-cpp.hpp>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

namespace coweld::fuzz {

[[noreturn]] inline void broken(const char* target, const char* what) {
  std::fprintf(stderr, "%s: invariant broken: %s\n", target, what);
  std::abort();
}

/// Key pairs fixed for the process (fresh per run: no committed input can carry a genuine
/// signature, so whatever verifies was signed by the harness itself).
inline const KeyPair& host_keys() {
  static const KeyPair k = generate_key_pair();
  return k;
}
inline const KeyPair& controller_keys() {
  static const KeyPair k = generate_key_pair();
  return k;
}

/// Larger than the harness's jobs (a few KiB) and small enough to build for every input.
inline constexpr std::size_t kJobBufferSize = 64u << 10;

/// One in-process LCM for the process (creating one per input costs more than the input's
/// work); every harness subscribes afresh and leaves its queue empty.
inline lcm::LCM& shared_lcm() {
  static lcm::LCM l("memq://");
  return l;
}

struct LinkHarness {
  lcm::LCM& lcm = shared_lcm();
  std::vector<std::uint8_t> buffer = std::vector<std::uint8_t>(kJobBufferSize);
  ReplayGuard guard{};
  std::unique_ptr<fw::JobReceiver> receiver;
  fw::CommandVerifier verifier{host_keys().public_key, guard};
  fw::AnswerSigner signer{controller_keys().secret_key, 0x1234};
  std::unique_ptr<fw::LinkServer> server;
  std::vector<fw::CommandCheck> checks;
  std::vector<coweld_lcm::job_ack_t> acks;
  lcm::Subscription* ack_sub = nullptr;
  const char* target;

  explicit LinkHarness(const char* name, fw::JobReceiver::Options options = {}) : target(name) {
    if (!lcm.good()) broken(target, "memq:// LCM not good");
    while (lcm.handleTimeout(0) > 0) {
    }
    receiver = std::make_unique<fw::JobReceiver>(std::span<std::uint8_t>(buffer), host_keys().public_key,
                                                 guard, options);
    server = std::make_unique<fw::LinkServer>(lcm, coweld::test::test_cell(), *receiver, verifier, signer);
    server->on_command([this](const fw::CommandCheck& c) { checks.push_back(c); });
    ack_sub = lcm.subscribe(link::kAckChannel, &LinkHarness::on_ack, this);
  }
  ~LinkHarness() {
    server.reset();
    if (ack_sub != nullptr) lcm.unsubscribe(ack_sub);
  }

  void on_ack(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    const std::span<const std::uint8_t> raw(static_cast<const std::uint8_t*>(rbuf->data), rbuf->data_size);
    if (!link::verify_answer(raw, controller_keys().public_key)) broken(target, "an ack does not verify");
    coweld_lcm::job_ack_t ack;
    if (!link::decode_message(rbuf->data, rbuf->data_size, ack)) broken(target, "an ack does not decode");
    if (ack.missing_count < 0 || ack.missing_count > static_cast<int>(link::kAckMaxMissing) ||
        static_cast<std::size_t>(ack.missing_count) != ack.missing.size())
      broken(target, "an ack's missing list is out of bounds");
    acks.push_back(std::move(ack));
  }

  /// Publishes `bytes` on `channel` and lets every handler run (the server's, then ours).
  void deliver(const char* channel, const std::uint8_t* bytes, std::size_t size) {
    if (lcm.publish(channel, bytes, static_cast<unsigned>(size)) != 0) broken(target, "memq publish failed");
    while (lcm.handleTimeout(0) > 0) {
    }
  }
};

inline const char* const kChannels[] = {link::kBeginChannel, link::kChunkChannel, link::kCommitChannel,
                                        link::kCommandChannel, link::kStatusRequestChannel};
inline constexpr std::size_t kChannelCount = sizeof(kChannels) / sizeof(kChannels[0]);

}  // namespace coweld::fuzz
