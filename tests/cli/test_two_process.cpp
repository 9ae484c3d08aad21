// The two programs as two processes: coweld-fw on the simulated board and the coweld CLI,
// talking LCM over udpm inside a private network namespace (a forked child unshares its
// network namespace, so nothing is ever sent from the machine's default one). Skipped where
// the namespace cannot be made (ctest skip code via GTEST_SKIP).
//
// Covers: key generation, a signed upload in acknowledged chunks, start, the weld to Done,
// status over the link; a job signed with another key (forged) is rejected with the reason;
// a replayed command (an old sequence number) is rejected and counted; an unsigned start is
// refused by the CLI; an unsigned stop is obeyed; SIGTERM shuts the controller down cleanly.
// The controller signs its answers with a key of its own (coweld key gen --controller): the
// CLI pins its public half with --controller-key, and a CLI that pins another key hears no
// status at all (it ignores and counts what it cannot verify).
#include "host/link/private_netns.hpp"
#include "support/netns_child.hpp"
#include "support/shell_run.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

namespace fs = std::filesystem;

namespace {

constexpr const char* kChildName = "two-process";
constexpr int kSkip = coweld::test::kChildSkip;

using coweld::test::sh;

nlohmann::json status(const std::string& coweld, const std::string& url, const std::string& board_pub) {
  // paper-sim.yaml has no cell_id: its name is the cell id.
  const auto r = sh(coweld + " status --json --wait 2 --cell-id paper-sim --controller-key " + board_pub + " --lcm-url '" +
                    url + "'");
  if (r.exit_code != 0) return {};
  try {
    return nlohmann::json::parse(r.out);
  } catch (...) {
    return {};
  }
}

std::string wait_state(const std::string& coweld, const std::string& url, const std::string& board_pub,
                       const std::string& want, double seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string last;
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < seconds) {
    const auto s = status(coweld, url, board_pub);
    if (!s.is_null()) last = s.value("state", "");
    if (last == want) return last;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return last;
}

int child(const fs::path& dir) {
  std::string why;
  if (!coweld::link::enter_private_netns(why)) {
    std::fprintf(stderr, "%s\n", why.c_str());
    return kSkip;
  }
  const std::string url = "udpm://239.255.76.67:7667?ttl=0";
  const std::string coweld = std::string(COWELD_BIN_DIR) + "/coweld";
  const std::string fw = COWELD_FW;
  const std::string d = dir.string();
  CHILD_CHECK(sh(coweld + " key gen --out " + d + "/host").exit_code == 0, "key gen");
  CHILD_CHECK(sh(coweld + " key gen --out " + d + "/other").exit_code == 0, "key gen other");
  CHILD_CHECK(sh(coweld + " key gen --controller --out " + d + "/board").exit_code == 0, "key gen --controller");
  const std::string board = d + "/board.pub";
  const std::string pin = " --controller-key " + board + " --cell-id paper-sim";
  const auto plan = sh(coweld + " plan paper -q --no-check -o " + d + "/paper.job");
  CHILD_CHECK(plan.exit_code == 0, "plan: " + plan.out);
  // The controller, as its own process (as fast as the CPU allows: --sim-speed 0).
  const std::string fw_cmd = fw + " --board sim --config " + std::string(COWELD_DATA_DIR) +
                             "/controllers/paper-sim.yaml --host-key " + d + "/host.pub --controller-secret-key " + d +
                             "/board.key --state-dir " + d + " --lcm-url '" + url +
                             "' --sim-speed 0 > " + d + "/fw.log 2>&1 & echo $! > " + d + "/fw.pid";
  CHILD_CHECK(std::system(fw_cmd.c_str()) == 0, "start coweld-fw");
  const int fw_pid = [&] {
    std::ifstream f(dir / "fw.pid");
    int p = 0;
    f >> p;
    return p;
  }();
  CHILD_CHECK(fw_pid > 0, "coweld-fw pid");
  CHILD_CHECK(wait_state(coweld, url, board, "Idle", 20.0) == "Idle", "controller did not reach Idle");
  // A host that pins another key than the controller's hears no status: each one is ignored.
  const auto wrong_pin =
      sh(coweld + " status --wait 1 --cell-id paper-sim --controller-key " + d + "/other.pub --lcm-url '" + url + "'");
  CHILD_CHECK(wrong_pin.exit_code == 1 && wrong_pin.out.find("forged") != std::string::npos,
              "status with another controller key: " + wrong_pin.out);

  // A job signed with a key the controller does not hold: rejected, with the reason.
  const auto forged = sh(coweld + " upload " + d + "/paper.job --key " + d + "/other.key" + pin + " --lcm-url '" + url + "'");
  CHILD_CHECK(forged.exit_code != 0 && forged.out.find("signature") != std::string::npos, "forged upload: " + forged.out);
  // An unsigned start never leaves the CLI.
  const auto unsigned_start = sh(coweld + " start" + pin + " --lcm-url '" + url + "'");
  CHILD_CHECK(unsigned_start.exit_code == 2, "unsigned start: " + unsigned_start.out);

  const auto up = sh(coweld + " upload " + d + "/paper.job --key " + d + "/host.key" + pin + " --lcm-url '" + url + "'");
  CHILD_CHECK(up.exit_code == 0, "upload: " + up.out);
  CHILD_CHECK(wait_state(coweld, url, board, "JobLoaded", 10.0) == "JobLoaded", "job not loaded");
  // Replay: put the sequence file back, so the next start reuses an old number.
  std::string seq_before;
  {
    std::ifstream f(dir / "host.key.seq");
    std::getline(f, seq_before);
  }
  CHILD_CHECK(sh(coweld + " start --key " + d + "/host.key" + pin + " --lcm-url '" + url + "'").exit_code == 0, "start");
  CHILD_CHECK(wait_state(coweld, url, board, "Done", 120.0) == "Done", "job did not reach Done");
  {
    std::ofstream f(dir / "host.key.seq", std::ios::trunc);
    f << seq_before << "\n";
  }
  CHILD_CHECK(sh(coweld + " start --key " + d + "/host.key" + pin + " --lcm-url '" + url + "'").exit_code == 0,
              "replayed start sent");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto s = status(coweld, url, board);
  CHILD_CHECK(!s.is_null() && s.value("state", "") == "Done", "a replayed start must not start the job again");
  CHILD_CHECK(s.value("link_replayed", 0) >= 1, "replay not counted: " + s.dump());
  CHILD_CHECK(s.value("link_forged", 0) >= 1, "the forged upload is not counted: " + s.dump());
  CHILD_CHECK(s.contains("link_foreign_chunks") && s.value("answers_forged", 1) == 0, "status: " + s.dump());
  // The text form names the link's refusals one by one.
  const auto status_text = sh(coweld + " status --wait 2" + pin + " --lcm-url '" + url + "'");
  CHILD_CHECK(status_text.exit_code == 0 && status_text.out.find("link refused: forged ") != std::string::npos &&
                  status_text.out.find("foreign chunks ") != std::string::npos,
              "status text: " + status_text.out);
  // An unsigned stop is always obeyed (a no-op in Done, but accepted).
  CHILD_CHECK(sh(coweld + " stop --cell-id paper-sim --lcm-url '" + url + "'").exit_code == 0, "unsigned stop");

  ::kill(fw_pid, SIGTERM);
  for (int i = 0; i < 100; ++i) {
    if (::kill(fw_pid, 0) != 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  CHILD_CHECK(::kill(fw_pid, 0) != 0, "coweld-fw did not exit on SIGTERM");
  std::ifstream log(dir / "fw.log");
  const std::string text((std::istreambuf_iterator<char>(log)), {});
  CHILD_CHECK(text.find("stopped in Done") != std::string::npos, "coweld-fw log: " + text);
  return 0;
}

}  // namespace

TEST(TwoProcess, UploadStartWeldOverUdpmInAPrivateNamespace) {
  COWELD_RUN_NETNS_CHILD("coweld-2p-", child);
}
