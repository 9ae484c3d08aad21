#include "host/view/headless_chromium.hpp"

#include <fcntl.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <system_error>
#include <thread>
#include <vector>

namespace coweld::view {
namespace fs = std::filesystem;

fs::path find_chromium(const std::string& program) {
  if (program.find('/') != std::string::npos) {
    if (::access(program.c_str(), X_OK) == 0) return fs::path(program);
    throw std::runtime_error(program + ": not an executable program (headless Chromium: Debian package chromium)");
  }
  const char* path = std::getenv("PATH");
  std::string dirs = path != nullptr ? path : "/usr/bin:/bin";
  std::size_t at = 0;
  while (at <= dirs.size()) {
    const std::size_t end = std::min(dirs.find(':', at), dirs.size());
    const fs::path candidate = fs::path(dirs.substr(at, end - at)) / program;
    if (end > at && ::access(candidate.c_str(), X_OK) == 0) return candidate;
    at = end + 1;
  }
  throw std::runtime_error("'" + program + "' is not in PATH (headless Chromium: Debian package chromium, which "
                           "tools/setup installs; or give --chromium PATH)");
}

namespace {

/// A fresh folder for the browser's profile, removed afterwards (runs never share one).
class ProfileDir {
 public:
  ProfileDir() {
    std::string tmpl = (fs::temp_directory_path() / "coweld-view-chromium-XXXXXX").string();
    if (::mkdtemp(tmpl.data()) == nullptr) throw std::runtime_error("cannot make a temporary profile folder: " + std::string(std::strerror(errno)));
    path_ = tmpl;
  }
  ~ProfileDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  ProfileDir(const ProfileDir&) = delete;
  ProfileDir& operator=(const ProfileDir&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

}  // namespace

void chromium_screenshot(const ChromiumOptions& o, const fs::path& page, const std::string& hash, const fs::path& png,
                         const fs::path& log) {
  const fs::path program = find_chromium(o.program);
  std::error_code ec;
  const fs::path abs_page = fs::absolute(page, ec);
  if (ec || !fs::is_regular_file(abs_page)) throw std::runtime_error(page.string() + ": no page to screenshot");
  fs::remove(png, ec);
  const ProfileDir profile;
  std::vector<std::string> args = {program.string(),
                                   "--headless",
                                   "--no-sandbox",
                                   "--disable-gpu",
                                   "--use-angle=swiftshader",
                                   "--enable-unsafe-swiftshader",
                                   "--hide-scrollbars",
                                   "--no-first-run",
                                   "--user-data-dir=" + profile.path().string(),
                                   "--window-size=" + std::to_string(o.width) + "," + std::to_string(o.height),
                                   "--virtual-time-budget=" + std::to_string(o.virtual_time_budget_ms),
                                   "--screenshot=" + fs::absolute(png).string(),
                                   "file://" + abs_page.string() + hash};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const int log_fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (log_fd < 0) throw std::runtime_error(log.string() + ": cannot write: " + std::strerror(errno));
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(log_fd);
    throw std::runtime_error("cannot start " + program.string() + ": " + std::strerror(errno));
  }
  if (pid == 0) {
    ::setpgid(0, 0);  // its own process group: a timeout ends the browser's helpers too
    ::dup2(log_fd, 1);
    ::dup2(log_fd, 2);
    const int null_fd = ::open("/dev/null", O_RDONLY);
    if (null_fd >= 0) ::dup2(null_fd, 0);
    ::execv(argv[0], argv.data());
    _exit(127);
  }
  ::close(log_fd);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(o.timeout_s);
  int status = 0;
  while (true) {
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) break;
    if (r < 0 && errno != EINTR) throw std::runtime_error("waiting for " + program.string() + ": " + std::strerror(errno));
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(-pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      throw std::runtime_error(program.string() + ": no screenshot of " + page.string() + " within " +
                               std::to_string(o.timeout_s) + " s (its output: " + log.string() + ")");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    throw std::runtime_error(program.string() + " failed on " + page.string() + " (" +
                             (WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status))
                                                : "signal " + std::to_string(WTERMSIG(status))) +
                             "; its output: " + log.string() + ")");
  }
  if (!fs::is_regular_file(png, ec) || fs::file_size(png, ec) == 0) {
    throw std::runtime_error(program.string() + " wrote no screenshot " + png.string() + " (its output: " + log.string() + ")");
  }
}

}  // namespace coweld::view
