#pragma once
// Runs a shell command for the tests that drive the programs and scripts (coweld, coweld-fw,
// tools/*): its exit code and its stdout and stderr together.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace coweld::test {

struct ShellRun {
  int exit_code = -1;
  std::string out;
};

/// with_stderr false: stderr is dropped (for output that must parse, e.g. JSON).
inline ShellRun sh(const std::string& cmd, bool with_stderr = true) {
  ShellRun r;
  FILE* p = popen((cmd + (with_stderr ? " 2>&1" : " 2>/dev/null")).c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  while (std::fgets(buf.data(), static_cast<int>(buf.size()), p) != nullptr) r.out += buf.data();
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

}  // namespace coweld::test
