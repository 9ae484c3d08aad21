#pragma once
// Headless Chromium for `coweld view --png`: a screenshot of a page (file URL, its hash picks
// the sample). Debian's package chromium (tools/setup installs it); WebGL runs on SwiftShader,
// the software renderer, so no GPU or display is needed.
//
// Host side: throws std::runtime_error naming the program, the page or the PNG of what failed.

#include <filesystem>
#include <string>

namespace coweld::view {

struct ChromiumOptions {
  std::string program = "chromium";  // a name looked up in PATH, or a path
  int width = 1280;
  int height = 800;
  int virtual_time_budget_ms = 15000;  // time the page gets to load and draw
  int timeout_s = 180;                 // wall time before the browser is killed
};

/// The program to run: `program` itself when it holds a '/', else the first PATH entry that
/// has it. Throws when there is none (naming the package).
std::filesystem::path find_chromium(const std::string& program);

/// Screenshot of `page` (an existing file) with `hash` appended to its URL ("#sample=12"),
/// into `png`. Chromium's output goes to `log`. Throws when it cannot start, fails, times out,
/// or writes no PNG.
void chromium_screenshot(const ChromiumOptions& options, const std::filesystem::path& page, const std::string& hash,
                         const std::filesystem::path& png, const std::filesystem::path& log);

}  // namespace coweld::view
