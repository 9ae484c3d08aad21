// The README's one exit-code rule, for every command: 0 success, 1 the work failed (an input
// file missing or wrong included: the message names it), 2 the command line itself is wrong.
// Issue 18: the same bad job exited 2 from check and map but 1 from job info and sim; an
// endless file (/dev/zero) as a job, key or configuration ran into bad_alloc after seconds.
#include "support/shell_run.hpp"
#include "support/temp_dir.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>

namespace coweld {
namespace {

using test::sh;
using test::ShellRun;
using test::TempDir;

const std::string kCoweld = std::string(COWELD_BIN_DIR) + "/coweld";

ShellRun run(const std::string& args) { return sh(kCoweld + " " + args); }

bool has(const std::string& text, const std::string& part) { return text.find(part) != std::string::npos; }

TEST(ExitCodes, OneBadJobFileIsExitOneFromEveryCommandThatReadsIt) {
  TempDir dir("coweld-exit");
  const std::string bad = dir.write("bad.job", "this is not a job file\n").string();
  const std::string key = dir.path().string() + "/host";
  ASSERT_EQ(run("key gen --out " + key).exit_code, 0);
  ASSERT_EQ(run("key gen --controller --out " + key + "-board").exit_code, 0);
  const std::string commands[] = {
      "job info " + bad,
      "job dump " + bad + " --csv " + dir.path().string() + "/x.csv",
      "sim " + bad,
      "check " + bad + " --cell paper",
      "upload " + bad + " --cell-id c1 --key " + key + ".key --controller-key " + key + "-board.pub --lcm-url memq://",
  };
  for (const std::string& c : commands) {
    const ShellRun r = run(c);
    EXPECT_EQ(r.exit_code, 1) << c << "\n" << r.out;
    EXPECT_TRUE(has(r.out, bad)) << c << "\n" << r.out;
  }
}

TEST(ExitCodes, EndlessAndNonRegularFilesAreRefusedAtOnce) {
  TempDir dir("coweld-exit");
  const std::string d = dir.path().string();
  const std::string key = d + "/host";
  ASSERT_EQ(run("key gen --out " + key).exit_code, 0);
  ASSERT_EQ(run("key gen --controller --out " + key + "-board").exit_code, 0);
  const std::string board = " --cell-id c1 --controller-key " + key + "-board.pub";
  // Readers that choose by extension get /dev/zero under a name of theirs.
  for (const char* name : {"zero.job", "zero.xyz", "zero.yaml"})
    std::filesystem::create_symlink("/dev/zero", dir.path() / name);
  const std::string commands[] = {
      "job info /dev/zero",
      "job info " + d + "/zero.job",
      "upload /dev/zero --key " + key + ".key" + board + " --lcm-url memq://",
      "busload --config /dev/zero",
      "plan " + d + "/zero.yaml -q --no-check -o " + d + "/x.job",
      "map paper -o " + d + "/x.bt --cloud " + d + "/zero.xyz --origin 0,0,1",
  };
  for (const std::string& c : commands) {
    const auto t0 = std::chrono::steady_clock::now();
    const ShellRun r = run(c);
    EXPECT_EQ(r.exit_code, 1) << c << "\n" << r.out;
    EXPECT_TRUE(has(r.out, "not a regular file")) << c << "\n" << r.out;
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(5)) << c;
  }
  // A 3 GB job (sparse: no disk used) is refused from its size, before it is read.
  const std::filesystem::path big = dir.path() / "big.job";
  { std::ofstream(big, std::ios::binary) << ""; }
  std::filesystem::resize_file(big, std::uintmax_t{3} << 30);
  const auto t0 = std::chrono::steady_clock::now();
  const ShellRun up = run("upload " + big.string() + " --key " + key + ".key" + board + " --lcm-url memq://");
  EXPECT_EQ(up.exit_code, 1) << up.out;
  EXPECT_TRUE(has(up.out, "above the limit")) << up.out;
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(2));
  // A directory as the job: refused by what it is.
  const ShellRun dj = run("job info " + d);
  EXPECT_EQ(dj.exit_code, 1) << dj.out;
  EXPECT_TRUE(has(dj.out, "a directory")) << dj.out;
}

TEST(ExitCodes, AWrongCommandLineIsExitTwo) {
  EXPECT_EQ(run("job info").exit_code, 2);
  EXPECT_EQ(run("sim x.job --no-such-option").exit_code, 2);
  EXPECT_EQ(run("check x.job --cell paper --every 0").exit_code, 2);
  EXPECT_EQ(run("start --cell-id c1 --lcm-url memq://").exit_code, 2);  // unsigned start
}

// Issue 18 item 4: the host trusts only answers signed with the controller's key, so whatever
// reads an answer needs it pinned (--controller-key), named when missing; stop and estop go
// out without it (stopping never waits for a key) unless --wait asks for an answer.
TEST(ExitCodes, CommandsThatReadAnswersNeedTheControllerKey) {
  TempDir dir("coweld-exit");
  const std::string key = dir.path().string() + "/host";
  ASSERT_EQ(run("key gen --out " + key).exit_code, 0);
  const std::string commands[] = {"upload x.job --cell-id c1 --key " + key + ".key --lcm-url memq://",
                                  "start --cell-id c1 --key " + key + ".key --lcm-url memq://",
                                  "status --cell-id c1 --lcm-url memq://",
                                  "monitor --cell-id c1 --lcm-url memq:// --duration 0.1",
                                  "stop --cell-id c1 --wait --lcm-url memq://"};
  for (const std::string& c : commands) {
    const ShellRun r = run(c);
    EXPECT_EQ(r.exit_code, 2) << c << "\n" << r.out;
    EXPECT_TRUE(has(r.out, "--controller-key")) << c << "\n" << r.out;
  }
  // An E-stop is never held back by a missing key: it is sent, then --wait is refused.
  const ShellRun estop = run("estop --cell-id c1 --wait --lcm-url memq://");
  EXPECT_EQ(estop.exit_code, 2) << estop.out;
  EXPECT_TRUE(has(estop.out, "sent estop to cell c1 (unsigned)")) << estop.out;
  EXPECT_TRUE(has(estop.out, "estop was sent")) << estop.out;
  const ShellRun stop = run("stop --cell-id c1 --lcm-url memq://");
  EXPECT_EQ(stop.exit_code, 0) << stop.out;
  EXPECT_TRUE(has(stop.out, "sent stop to cell c1 (unsigned)")) << stop.out;
  // key gen --controller without --out writes controller.key/.pub, never the host's names.
  const std::filesystem::path sub = dir.path() / "gen";
  std::filesystem::create_directories(sub);
  const ShellRun gen = sh("cd '" + sub.string() + "' && " + kCoweld + " key gen --controller");
  EXPECT_EQ(gen.exit_code, 0) << gen.out;
  EXPECT_TRUE(std::filesystem::exists(sub / "controller.key")) << gen.out;
  EXPECT_TRUE(has(gen.out, "controller_secret_key_file")) << gen.out;
  EXPECT_FALSE(std::filesystem::exists(sub / "host.key"));
  // A key file that is not there is an input file: exit 1, named.
  const ShellRun missing = run("status --cell-id c1 --controller-key " + key + "-none.pub --lcm-url memq://");
  EXPECT_EQ(missing.exit_code, 1) << missing.out;
  EXPECT_TRUE(has(missing.out, key + "-none.pub")) << missing.out;
}

// Issue 17 item 3: several cells may share the network, so every link command names its cell
// (--cell-id, or --controller CONFIG for that configuration's cell_id): exit 2 without one,
// naming the flag, and nothing is sent (not even a stop: it would have no cell to go to).
TEST(ExitCodes, LinkCommandsNeedTheirCell) {
  TempDir dir("coweld-exit");
  const std::string key = dir.path().string() + "/host";
  ASSERT_EQ(run("key gen --out " + key).exit_code, 0);
  ASSERT_EQ(run("key gen --controller --out " + key + "-board").exit_code, 0);
  const std::string pin = " --controller-key " + key + "-board.pub --lcm-url memq://";
  const std::string commands[] = {"upload x.job --key " + key + ".key" + pin, "start --key " + key + ".key" + pin,
                                  "pause --key " + key + ".key" + pin,        "resume --key " + key + ".key" + pin,
                                  "reset --key " + key + ".key" + pin,        "stop" + pin,
                                  "estop" + pin,                              "status" + pin,
                                  "monitor --duration 0.1" + pin};
  for (const std::string& c : commands) {
    const ShellRun r = run(c);
    EXPECT_EQ(r.exit_code, 2) << c << "\n" << r.out;
    EXPECT_TRUE(has(r.out, "--cell-id ID or --controller CONFIG")) << c << "\n" << r.out;
    EXPECT_FALSE(has(r.out, "sent ")) << c << "\n" << r.out;
  }
  const ShellRun bad = run("status --cell-id Cell_1" + pin);
  EXPECT_EQ(bad.exit_code, 2) << bad.out;
  EXPECT_TRUE(has(bad.out, "--cell-id 'Cell_1' has a character outside a-z, 0-9 and '-'")) << bad.out;
  // The cell of a controller configuration: paper-sim.yaml's name (it has no cell_id key).
  const std::string config = " --controller " + std::string(COWELD_DATA_DIR) + "/controllers/paper-sim.yaml";
  const ShellRun from_config = run("stop" + config + " --lcm-url memq://");
  EXPECT_EQ(from_config.exit_code, 0) << from_config.out;
  EXPECT_TRUE(has(from_config.out, "sent stop to cell paper-sim")) << from_config.out;
  const ShellRun contradict = run("stop --cell-id other" + config + " --lcm-url memq://");
  EXPECT_EQ(contradict.exit_code, 2) << contradict.out;
  EXPECT_TRUE(has(contradict.out, "contradict")) << contradict.out;
  const ShellRun all = run("status --all --cell-id c1 --lcm-url memq://");
  EXPECT_EQ(all.exit_code, 2) << all.out;
  // Nobody on an empty memq:// group: --all lists nothing, and that is no failure.
  const ShellRun none = run("status --all --wait 0.3 --lcm-url memq://");
  EXPECT_EQ(none.exit_code, 0) << none.out;
  EXPECT_TRUE(has(none.out, "0 controller(s) answered")) << none.out;
}

}  // namespace
}  // namespace coweld
