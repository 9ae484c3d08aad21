// Issue 18: with --state-dir missing or not writable the controller forgot the last host
// sequence on a restart (comms_thread.cpp wrote it on a best-effort basis and said nothing),
// and a captured begin + chunks + commit + start was obeyed again. Now the comms thread
// refuses to start without a replay state it can write (or the explicit no_replay_state of
// tests), and reads back the one it kept.
#include "common/files/data_paths.hpp"
#include "common/link/signing.hpp"
#include "firmware/app/fw_config.hpp"
#include "firmware/app/fw_runtime.hpp"
#include "firmware/link/comms_thread.hpp"
#include "support/temp_dir.hpp"
#include "support/test_cell.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

namespace coweld::fw {
namespace {

using coweld::test::TempDir;

struct ReplayState : ::testing::Test {
  FwConfig config = read_fw_config(data_dir() / "controllers" / "paper-sim.yaml");
  FwRuntime rt{config, RuntimeOptions{}};

  /// The controller's own key (every comms thread signs its answers with one).
  SecretKey controller_key = generate_key_pair().secret_key;

  /// The message the comms thread's construction throws with `o` (given the controller key
  /// unless `without_key`), or "" when it starts.
  std::string refusal(CommsOptions o, bool without_key = false, bool without_cell = false) {
    o.lcm_url = "memq://";
    if (!without_cell) o.cell_id = test::test_cell();
    if (!without_key) o.controller_key = controller_key;
    try {
      CommsThread comms(o, rt.controller(), rt.store());
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "";
  }
};

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

std::string read(const std::filesystem::path& f) {
  std::ifstream in(f);
  std::string s;
  std::getline(in, s);
  return s;
}

TEST_F(ReplayState, NoStateDirIsRefusedUnlessTestsSaySo) {
  const std::string m = refusal(CommsOptions{});
  EXPECT_TRUE(has(m, "no replay state")) << m;
  EXPECT_TRUE(has(m, "--state-dir")) << m;
  CommsOptions tests_only;
  tests_only.no_replay_state = true;
  EXPECT_EQ(refusal(tests_only), "");
}

// Issue 18 item 4: every answer is signed with the controller's key, so a comms thread without
// one does not start (coweld-fw says so first, naming controller_secret_key_file).
TEST_F(ReplayState, NoControllerKeyIsRefused) {
  CommsOptions o;
  o.no_replay_state = true;
  const std::string m = refusal(o, true);
  EXPECT_TRUE(has(m, "no controller secret key")) << m;
  EXPECT_TRUE(has(m, "controller_secret_key_file")) << m;
  EXPECT_EQ(refusal(o), "");
}

// Several cells on one group: a comms thread without a cell id would act on every cell's
// messages, so it does not start.
TEST_F(ReplayState, NoCellIdIsRefused) {
  CommsOptions o;
  o.no_replay_state = true;
  const std::string m = refusal(o, false, true);
  EXPECT_TRUE(has(m, "no cell id")) << m;
  EXPECT_TRUE(has(m, "cell_id")) << m;
  EXPECT_EQ(refusal(o), "");
}

TEST_F(ReplayState, AMissingOrUnusableStateDirStopsTheStartNotTheFirstJob) {
  TempDir dir("coweld-replay");
  CommsOptions o;
  o.replay_file = dir.path() / "absent" / "host-sequence";
  std::string m = refusal(o);
  EXPECT_TRUE(has(m, "cannot write the replay state")) << m;
  EXPECT_TRUE(has(m, o.replay_file.string())) << m;
  o.replay_file = "/dev/zero";  // exists, but no sequence number can be read from it
  m = refusal(o);
  EXPECT_TRUE(has(m, "not a regular file")) << m;
  o.replay_file = dir.write("host-sequence", "twelve\n");
  EXPECT_TRUE(has(refusal(o), "not a sequence number")) << refusal(o);
}

TEST_F(ReplayState, TheKeptSequenceIsReadBackAndAFreshOneWrittenAtStart) {
  TempDir dir("coweld-replay");
  CommsOptions o;
  o.replay_file = dir.path() / "host-sequence";
  ASSERT_EQ(refusal(o), "");
  EXPECT_EQ(read(o.replay_file), "0");  // written at start: the directory is known to work
  dir.write("host-sequence", "41\n");
  ASSERT_EQ(refusal(o), "");
  EXPECT_EQ(read(o.replay_file), "41");
}

}  // namespace
}  // namespace coweld::fw
