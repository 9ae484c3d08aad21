// Several cells on one LCM group (issue 17 item 3), in one process over memq://: two
// controllers' link servers (cell A and cell B, each with its own key, receiver and replay
// guard, both trusting the same host key: one host drives both cells) on one LCM instance, so
// that every message reaches both, as on a shared multicast group.
//
// Covers: a command for cell A is counted as foreign by cell B and not acted on (nor does it
// touch B's replay guard), an unsigned stop for A does not stop B, a signed command re-labelled
// for B does not verify there, an upload to A leaves B idle and counts its messages foreign,
// jobs uploaded to both go each to its own controller, the host takes only the answers of the
// cell it asked (another cell's, with another key, are foreign, not forged), an answer
// re-labelled for another cell does not verify, and a status request without a cell id is
// answered by both (`coweld status --all`).
#include "common/link/answer_signing.hpp"
#include "common/link/cell_id.hpp"
#include "common/link/link_protocol.hpp"
#include "common/link/signing.hpp"
#include "firmware/link/answer_signer.hpp"
#include "firmware/link/command_verifier.hpp"
#include "firmware/link/job_receiver.hpp"
#include "firmware/link/link_server.hpp"
#include "host/link/cell_survey.hpp"
#include "host/link/command_sender.hpp"
#include "host/link/job_uploader.hpp"
#include "host/link/signed_messages.hpp"
#include "host/link/status_listener.hpp"
#include "support/link_test_job.hpp"
#include "support/test_cell.hpp"

#include <coweld_lcm/command_t.hpp>
#include <coweld_lcm/status_t.hpp>
#include <gtest/gtest.h>
#include <lcm/lcm-cpp.hpp>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <optional>
#include <vector>

namespace coweld {
namespace {

using Bytes = std::vector<std::uint8_t>;
using namespace std::chrono_literals;

const KeyPair& host_key() {
  static const KeyPair k = generate_key_pair();
  return k;
}

// One controller: its cell, its own key pair, its buffer, guard, receiver, verifier, server.
struct Controller {
  link::CellId cell;
  KeyPair key = generate_key_pair();
  ReplayGuard guard;
  Bytes buffer = Bytes(1 << 20);
  fw::JobReceiver rx{buffer, host_key().public_key, guard};
  fw::CommandVerifier verifier{host_key().public_key, guard};
  fw::AnswerSigner signer;
  fw::LinkServer server;
  std::vector<fw::CommandCheck> obeyed;  // what this controller would act on

  Controller(lcm::LCM& lcm, const link::CellId& id, std::uint64_t boot)
      : cell(id), signer(key.secret_key, boot), server(lcm, id, rx, verifier, signer) {
    server.on_command([this](const fw::CommandCheck& c) {
      if (c.obey()) obeyed.push_back(c);
    });
    server.on_accept([](fw::JobReceiver&, char*, std::size_t) { return true; });
  }
};

struct SeveralCells : ::testing::Test {
  lcm::LCM lcm{"memq://"};
  Controller a{lcm, test::cell_named("cell-a"), 0xA};
  Controller b{lcm, test::cell_named("cell-b"), 0xB};

  void pump() {
    while (lcm.handleTimeout(0) > 0) {
    }
  }
  link::UploadOptions small_chunks() {
    link::UploadOptions o;
    o.chunk_size = 4096;
    o.ack_timeout = 200ms;
    return o;
  }
};

TEST_F(SeveralCells, ACommandForCellAIsForeignToCellBAndNotActedOn) {
  ASSERT_TRUE(lcm.good());
  link::CommandSender to_a(lcm, a.cell, host_key().secret_key);
  to_a.send(CommandKind::kStart, 5);
  pump();
  ASSERT_EQ(a.obeyed.size(), 1u);
  EXPECT_EQ(a.obeyed[0].command.kind, CommandKind::kStart);
  EXPECT_EQ(a.server.counters().foreign_cell, 0u);
  EXPECT_TRUE(b.obeyed.empty()) << "cell B acted on cell A's start";
  EXPECT_EQ(b.server.counters().foreign_cell, 1u);
  // Not one of B's refusals: another cell's business.
  EXPECT_EQ(b.server.counters().forged, 0u);
  EXPECT_EQ(b.server.counters().replayed, 0u);

  // An unsigned stop is obeyed by design, but only by the cell it names.
  link::CommandSender unsigned_to_a(lcm, a.cell, std::nullopt);
  unsigned_to_a.send(CommandKind::kStop, 0);
  pump();
  EXPECT_EQ(a.obeyed.size(), 2u);
  EXPECT_TRUE(b.obeyed.empty()) << "cell B obeyed cell A's stop";
  EXPECT_EQ(b.server.counters().foreign_cell, 2u);

  // A's sequence number never reached B's replay guard: B takes a lower one of its own.
  link::CommandSender to_b(lcm, b.cell, host_key().secret_key);
  to_b.send(CommandKind::kStart, 3);
  pump();
  ASSERT_EQ(b.obeyed.size(), 1u);
  EXPECT_EQ(b.obeyed[0].verdict, fw::CommandVerdict::kAccepted);
  EXPECT_EQ(a.obeyed.size(), 2u);
  EXPECT_EQ(a.server.counters().foreign_cell, 1u);
}

TEST_F(SeveralCells, ASignedCommandRelabelledForAnotherCellDoesNotVerifyThere) {
  coweld_lcm::command_t m = link::make_command(a.cell, CommandKind::kStart, 7, 0, &host_key().secret_key);
  b.cell.to_wire(m.cell_id);  // the same signature, now "for" cell B
  ASSERT_EQ(lcm.publish(link::kCommandChannel, &m), 0);
  pump();
  EXPECT_TRUE(b.obeyed.empty());
  EXPECT_EQ(b.server.counters().forged, 1u) << "the cell id is inside the host's signature";
  EXPECT_EQ(b.server.counters().foreign_cell, 0u);
  EXPECT_TRUE(a.obeyed.empty());
  EXPECT_EQ(a.server.counters().foreign_cell, 1u);
}

TEST_F(SeveralCells, EachCellTakesOnlyTheJobUploadedToIt) {
  const Bytes job_a = test::make_link_test_job_bytes(120'000);
  const Bytes job_b = test::make_link_test_job_bytes(90'000);
  ASSERT_NE(job_a, job_b);
  const link::UploadResult ra =
      link::JobUploader(lcm, a.cell, host_key().secret_key, a.key.public_key, small_chunks()).upload(job_a, 1);
  ASSERT_TRUE(ra.accepted()) << ra.reason;
  EXPECT_EQ(a.rx.state(), fw::UploadState::kAccepted);
  EXPECT_EQ(b.rx.state(), fw::UploadState::kIdle) << "cell B assembled cell A's upload";
  // The begin, every chunk and the commit: all foreign to B.
  EXPECT_GE(b.server.counters().foreign_cell, ra.chunk_count + 2);
  EXPECT_EQ(b.server.counters().foreign_chunks, 0u);

  const link::UploadResult rb =
      link::JobUploader(lcm, b.cell, host_key().secret_key, b.key.public_key, small_chunks()).upload(job_b, 2);
  ASSERT_TRUE(rb.accepted()) << rb.reason;
  EXPECT_TRUE(std::equal(job_a.begin(), job_a.end(), a.buffer.begin()));
  EXPECT_TRUE(std::equal(job_b.begin(), job_b.end(), b.buffer.begin()));
  EXPECT_EQ(a.rx.upload_id(), ra.upload_id) << "cell A's accepted job was replaced";
  EXPECT_EQ(rb.answers_forged, 0u);
}

TEST_F(SeveralCells, TheHostTakesOnlyTheAnswersOfTheCellItAsked) {
  link::StatusListener of_b(lcm, b.cell, b.key.public_key);
  coweld_lcm::status_t s{};
  s.state_name = "Weld";
  a.server.publish(s);
  pump();
  EXPECT_FALSE(of_b.status().has_value()) << "cell A's status taken for cell B's";
  EXPECT_EQ(of_b.foreign(), 1u);
  EXPECT_EQ(of_b.forged(), 0u) << "another cell's answer is not a forgery";
  s.state_name = "Idle";
  b.server.publish(s);
  pump();
  ASSERT_TRUE(of_b.status().has_value());
  EXPECT_EQ(of_b.status()->state_name, "Idle");
  EXPECT_EQ(link::CellId::from_wire(of_b.status()->cell_id).name(), "cell-b");
}

TEST_F(SeveralCells, AnAnswerRelabelledForAnotherCellDoesNotVerify) {
  Bytes captured;
  lcm::Subscription* tap = lcm.subscribeFunction(
      link::kStatusChannel, +[](const lcm::ReceiveBuffer* rb, const std::string&, Bytes* out) {
        if (out->empty()) out->assign(static_cast<const std::uint8_t*>(rb->data),
                                      static_cast<const std::uint8_t*>(rb->data) + rb->data_size);
      },
      &captured);
  coweld_lcm::status_t s{};
  s.state_name = "Done";
  a.server.publish(s);
  pump();
  lcm.unsubscribe(tap);
  ASSERT_TRUE(link::verify_answer(captured, a.key.public_key));
  link::CellId from;
  ASSERT_TRUE(link::cell_of_message(captured, from));
  EXPECT_TRUE(from == a.cell);
  std::memcpy(captured.data() + 8, b.cell.bytes().data(), link::kCellIdSize);  // "from cell B"
  EXPECT_FALSE(link::verify_answer(captured, a.key.public_key)) << "the cell id is inside the answer's signature";
  // A host of cell B that (wrongly) pinned A's key still does not take it.
  link::StatusListener of_b(lcm, b.cell, a.key.public_key);
  lcm.publish(link::kStatusChannel, captured.data(), static_cast<unsigned>(captured.size()));
  pump();
  EXPECT_FALSE(of_b.status().has_value());
  EXPECT_EQ(of_b.forged(), 1u);
}

TEST_F(SeveralCells, AStatusRequestWithoutACellIsAnsweredByEveryController) {
  for (Controller* c : {&a, &b}) {
    c->server.on_status_request([c](std::uint64_t nonce) {
      coweld_lcm::status_t s{};
      s.state_name = "Idle";
      s.request_nonce = static_cast<std::int64_t>(nonce);
      c->server.publish(s);
    });
  }
  const link::SurveyResult r = link::survey_cells(lcm, {a.key.public_key}, 0.3);
  ASSERT_EQ(r.cells.size(), 2u);
  EXPECT_EQ(r.cells[0].cell_id, "cell-a");
  EXPECT_TRUE(r.cells[0].verified);
  EXPECT_EQ(r.cells[1].cell_id, "cell-b");
  EXPECT_FALSE(r.cells[1].verified) << "B's key was not given";
  EXPECT_EQ(a.server.counters().foreign_cell, 0u) << "a request to every cell is nobody's foreign message";
  EXPECT_EQ(b.server.counters().foreign_cell, 0u);
  // A request for cell A is answered by A only, and counted by B.
  link::StatusListener of_a(lcm, a.cell, a.key.public_key);
  ASSERT_TRUE(of_a.request(0.5).has_value());
  EXPECT_GE(b.server.counters().foreign_cell, 1u);
  EXPECT_EQ(of_a.foreign(), 0u) << "B answered a request for A";
}

}  // namespace
}  // namespace coweld
