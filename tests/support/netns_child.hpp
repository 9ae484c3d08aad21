#pragma once
// Tests that run real programs over udpm: the test forks a child that unshares its network
// namespace (host/link/private_netns.hpp) and does the work there, so nothing is ever sent
// from the machine's default namespace. The child returns 0 (passed), 1 (failed: it printed
// why) or kChildSkip (no namespace here: the test is skipped, not passed).
//   TEST(X, Y) { COWELD_RUN_NETNS_CHILD("coweld-x-", child); }
// with `int child(const std::filesystem::path& dir)` using CHILD_CHECK(cond, what).
#include <gtest/gtest.h>

#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>

namespace coweld::test {

inline constexpr int kChildSkip = 77;

/// Runs child(dir) in a forked process; its exit code, or -1 when it did not exit.
inline int run_forked(const std::filesystem::path& dir, int (*child)(const std::filesystem::path&)) {
  const pid_t pid = ::fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    const int rc = child(dir);
    std::fflush(stderr);
    ::_exit(rc);
  }
  int st = 0;
  ::waitpid(pid, &st, 0);
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

}  // namespace coweld::test

/// In a child: on failure print `what` (with the test's kChildName) and return 1.
#define CHILD_CHECK(cond, what)                                             \
  do {                                                                      \
    if (!(cond)) {                                                          \
      std::fprintf(stderr, "%s: %s\n", kChildName, std::string(what).c_str()); \
      return 1;                                                             \
    }                                                                       \
  } while (0)

/// The body of a test whose work runs in `child` in a private namespace, in a fresh folder
/// named PREFIX + pid (kept on failure, for its logs).
#define COWELD_RUN_NETNS_CHILD(prefix, child)                                                         \
  do {                                                                                                \
    const std::filesystem::path dir_ = std::filesystem::temp_directory_path() /                       \
                                       (std::string(prefix) + std::to_string(::getpid()));           \
    std::filesystem::create_directories(dir_);                                                        \
    const int rc_ = coweld::test::run_forked(dir_, child);                                            \
    if (rc_ == coweld::test::kChildSkip) GTEST_SKIP() << "no private network namespace here (needs root / CAP_SYS_ADMIN)"; \
    EXPECT_EQ(rc_, 0) << "see the child's messages above; files in " << dir_;                        \
    if (rc_ == 0) std::filesystem::remove_all(dir_);                                                  \
  } while (0)
