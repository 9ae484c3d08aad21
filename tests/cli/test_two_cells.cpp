// Two cells on one multicast group (issue 17 item 3): two coweld-fw processes on the simulated
// board, cell-a and cell-b (copies of paper-sim.yaml that differ in cell_id only, each with its
// own controller key and state directory, both trusting the one host key), and the coweld CLI,
// all talking LCM over one udpm group inside a private network namespace (a forked child
// unshares its network namespace: nothing is ever sent from the machine's default one).
// Skipped where the namespace cannot be made (ctest skip code via GTEST_SKIP).
//
// Covers: `coweld status --all` lists both cells; a link command without a cell is refused by
// the CLI (exit 2); two different jobs uploaded, one to each cell, and welded at the same time
// to Done, each controller holding its own job (its length); each counted the other
// cell's messages as foreign (`link_foreign_cell`, printed by `coweld status`); an unsigned
// E-stop for cell-a leaves cell-b alone.
#include "host/link/private_netns.hpp"
#include "support/netns_child.hpp"
#include "support/shell_run.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

namespace fs = std::filesystem;

namespace {

constexpr const char* kChildName = "two-cells";
constexpr int kSkip = coweld::test::kChildSkip;

using coweld::test::sh;

struct Cell {
  std::string id;
  std::string pin;  // --cell-id ID --controller-key BOARD.pub
  int pid = 0;
};

nlohmann::json parse(const std::string& text) {
  try {
    return nlohmann::json::parse(text);
  } catch (...) {
    return {};
  }
}

nlohmann::json status(const std::string& coweld, const std::string& url, const Cell& c) {
  const auto r = sh(coweld + " status --json --wait 2" + c.pin + " --lcm-url '" + url + "'");
  return r.exit_code == 0 ? parse(r.out) : nlohmann::json{};
}

std::string wait_state(const std::string& coweld, const std::string& url, const Cell& c, const std::string& want,
                       double seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string last;
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < seconds) {
    const auto s = status(coweld, url, c);
    if (!s.is_null()) last = s.value("state", "");
    if (last == want) return last;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  return last;
}

/// paper-sim.yaml with a cell_id: the same simulated cell, another controller on the link.
void write_config(const fs::path& file, const std::string& cell_id) {
  std::ifstream in(fs::path(COWELD_DATA_DIR) / "controllers" / "paper-sim.yaml");
  std::stringstream text;
  std::string line;
  while (std::getline(in, line)) {
    text << line << "\n";
    if (line.rfind("name:", 0) == 0) text << "cell_id: " << cell_id << "\n";
  }
  std::ofstream(file) << text.str();
}

int start_fw(const fs::path& dir, const std::string& url, const std::string& id) {
  const std::string d = dir.string();
  const fs::path state = dir / id;
  fs::create_directories(state);
  write_config(dir / (id + ".yaml"), id);
  const std::string cmd = std::string(COWELD_FW) + " --board sim --config " + d + "/" + id + ".yaml --host-key " + d +
                          "/host.pub --controller-secret-key " + d + "/" + id + "-board.key --state-dir " +
                          state.string() + " --lcm-url '" + url + "' --sim-speed 0 > " + d + "/" + id +
                          ".log 2>&1 & echo $! > " + d + "/" + id + ".pid";
  if (std::system(cmd.c_str()) != 0) return 0;
  std::ifstream f(dir / (id + ".pid"));
  int p = 0;
  f >> p;
  return p;
}

void stop_fw(int pid) {
  if (pid <= 0) return;
  ::kill(pid, SIGTERM);
  for (int i = 0; i < 100 && ::kill(pid, 0) == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
}

int run(const fs::path& dir, Cell& a, Cell& b) {
  const std::string url = "udpm://239.255.76.67:7667?ttl=0";
  const std::string coweld = std::string(COWELD_BIN_DIR) + "/coweld";
  const std::string d = dir.string();
  CHILD_CHECK(sh(coweld + " key gen --out " + d + "/host").exit_code == 0, "key gen");
  for (Cell* c : {&a, &b}) {
    CHILD_CHECK(sh(coweld + " key gen --controller --out " + d + "/" + c->id + "-board").exit_code == 0,
                "key gen --controller " + c->id);
    c->pin = " --cell-id " + c->id + " --controller-key " + d + "/" + c->id + "-board.pub";
  }
  // Two different jobs of the paper cell: the weld at two initial positions (no search).
  const auto plan_a = sh(coweld + " plan paper -q --no-check --position 0.68,-1.0,0.65 -o " + d + "/a.job");
  CHILD_CHECK(plan_a.exit_code == 0, "plan a: " + plan_a.out);
  const auto plan_b = sh(coweld + " plan paper -q --no-check --position 0.72,-0.79,0.48 -o " + d + "/b.job");
  CHILD_CHECK(plan_b.exit_code == 0, "plan b: " + plan_b.out);
  const nlohmann::json info_a = parse(sh(coweld + " job info --json " + d + "/a.job").out);
  const nlohmann::json info_b = parse(sh(coweld + " job info --json " + d + "/b.job").out);
  CHILD_CHECK(!info_a.is_null() && !info_b.is_null(), "job info");
  const double length_a = info_a.value("duration_s", 0.0), length_b = info_b.value("duration_s", 0.0);
  CHILD_CHECK(length_a > 0 && length_b > 0 && std::abs(length_a - length_b) > 0.1,
              "the two jobs must differ: " + info_a.dump() + " / " + info_b.dump());

  a.pid = start_fw(dir, url, a.id);
  b.pid = start_fw(dir, url, b.id);
  CHILD_CHECK(a.pid > 0 && b.pid > 0, "start coweld-fw");
  CHILD_CHECK(wait_state(coweld, url, a, "Idle", 30.0) == "Idle", "cell-a did not reach Idle");
  CHILD_CHECK(wait_state(coweld, url, b, "Idle", 30.0) == "Idle", "cell-b did not reach Idle");

  // Every controller on the group, by cell (the request names no cell: both answer).
  const auto all = sh(coweld + " status --all --wait 1 --json --controller-key " + d + "/cell-a-board.pub --lcm-url '" +
                      url + "'");
  const nlohmann::json cells = parse(all.out);
  CHILD_CHECK(all.exit_code == 0 && cells.contains("cells") && cells["cells"].size() == 2, "status --all: " + all.out);
  CHILD_CHECK(cells["cells"][0].value("cell_id", "") == "cell-a" && cells["cells"][0].value("verified", false) &&
                  cells["cells"][1].value("cell_id", "") == "cell-b" && !cells["cells"][1].value("verified", true),
              "status --all: " + all.out);
  const auto all_text = sh(coweld + " status --all --wait 1 --lcm-url '" + url + "'");
  CHILD_CHECK(all_text.exit_code == 0 && all_text.out.find("cell-a") != std::string::npos &&
                  all_text.out.find("cell-b") != std::string::npos,
              "status --all (text): " + all_text.out);

  // Without a cell a link command is refused before anything is sent.
  const auto no_cell = sh(coweld + " upload " + d + "/a.job --key " + d + "/host.key --controller-key " + d +
                          "/cell-a-board.pub --lcm-url '" + url + "'");
  CHILD_CHECK(no_cell.exit_code == 2 && no_cell.out.find("--cell-id") != std::string::npos,
              "upload without a cell: " + no_cell.out);

  const std::string key = " --key " + d + "/host.key";
  const auto up_a = sh(coweld + " upload " + d + "/a.job" + key + a.pin + " --lcm-url '" + url + "'");
  CHILD_CHECK(up_a.exit_code == 0, "upload a: " + up_a.out);
  const auto up_b = sh(coweld + " upload " + d + "/b.job" + key + b.pin + " --lcm-url '" + url + "'");
  CHILD_CHECK(up_b.exit_code == 0, "upload b: " + up_b.out);
  CHILD_CHECK(wait_state(coweld, url, a, "JobLoaded", 10.0) == "JobLoaded", "cell-a: job not loaded");
  CHILD_CHECK(wait_state(coweld, url, b, "JobLoaded", 10.0) == "JobLoaded", "cell-b: job not loaded");
  const auto loaded_a = status(coweld, url, a), loaded_b = status(coweld, url, b);
  CHILD_CHECK(std::abs(loaded_a.value("job_duration_s", 0.0) - length_a) < 1e-6,
              "cell-a holds another job: " + loaded_a.dump());
  CHILD_CHECK(std::abs(loaded_b.value("job_duration_s", 0.0) - length_b) < 1e-6,
              "cell-b holds another job: " + loaded_b.dump());

  // Both weld at once.
  CHILD_CHECK(sh(coweld + " start" + key + a.pin + " --lcm-url '" + url + "'").exit_code == 0, "start a");
  CHILD_CHECK(sh(coweld + " start" + key + b.pin + " --lcm-url '" + url + "'").exit_code == 0, "start b");
  // Both between their start and Done at the same time: welding at once.
  const auto during_a = status(coweld, url, a), during_b = status(coweld, url, b);
  for (const auto* s : {&during_a, &during_b}) {
    const std::string st = s->value("state", "");
    CHILD_CHECK(st != "JobLoaded" && st != "Done" && st != "Idle", "both must be running: " + during_a.dump() +
                                                                       " / " + during_b.dump());
  }
  CHILD_CHECK(wait_state(coweld, url, a, "Done", 180.0) == "Done", "cell-a did not reach Done");
  CHILD_CHECK(wait_state(coweld, url, b, "Done", 180.0) == "Done", "cell-b did not reach Done");

  // Each counted the other cell's upload and commands as foreign, and nothing as forged.
  const auto done_a = status(coweld, url, a), done_b = status(coweld, url, b);
  for (const auto* s : {&done_a, &done_b}) {
    CHILD_CHECK(s->value("link_foreign_cell", 0L) >= 3 && s->value("link_forged", 1L) == 0 &&
                    s->value("answers_forged", 1L) == 0,
                "foreign messages not counted: " + s->dump());
  }
  CHILD_CHECK(done_a.value("cell_id", "") == "cell-a" && done_b.value("cell_id", "") == "cell-b",
              "status names the wrong cell: " + done_a.dump() + " / " + done_b.dump());
  const auto text = sh(coweld + " status --wait 2" + b.pin + " --lcm-url '" + url + "'");
  CHILD_CHECK(text.exit_code == 0 && text.out.find("cell cell-b: state Done") != std::string::npos &&
                  text.out.find("for other cells (ignored) ") != std::string::npos,
              "status text: " + text.out);

  // An unsigned E-stop for cell-a (obeyed unsigned, by design) leaves cell-b in Done.
  CHILD_CHECK(sh(coweld + " estop --cell-id cell-a --lcm-url '" + url + "'").exit_code == 0, "estop a");
  CHILD_CHECK(wait_state(coweld, url, a, "EStop", 10.0) == "EStop", "cell-a: estop not obeyed");
  CHILD_CHECK(status(coweld, url, b).value("state", "") == "Done", "cell-b obeyed cell-a's estop");
  return 0;
}

int child(const fs::path& dir) {
  std::string why;
  if (!coweld::link::enter_private_netns(why)) {
    std::fprintf(stderr, "%s\n", why.c_str());
    return kSkip;
  }
  Cell a{"cell-a", "", 0}, b{"cell-b", "", 0};
  const int rc = run(dir, a, b);
  stop_fw(a.pid);
  stop_fw(b.pid);
  if (rc != 0) {
    for (const char* id : {"cell-a", "cell-b"}) {
      std::ifstream log(dir / (std::string(id) + ".log"));
      std::fprintf(stderr, "---- %s.log\n%s\n", id, std::string((std::istreambuf_iterator<char>(log)), {}).c_str());
    }
  }
  return rc;
}

}  // namespace

TEST(TwoCells, TwoControllersOnOneGroupWeldTheirOwnJobsAtOnce) {
  COWELD_RUN_NETNS_CHILD("coweld-2c-", child);
}
