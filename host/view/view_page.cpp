#include "host/view/view_page.hpp"

#include "common/files/bounded_file.hpp"
#include "host/view/view_assets.hpp"

#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <utility>
#include <vector>

namespace coweld::view {
namespace fs = std::filesystem;

fs::path default_three_js() {
  if (const char* env = std::getenv("COWELD_THREE_JS"); env != nullptr && *env != '\0') return fs::path(env);
  return fs::path("/usr/share/javascript/three/three.min.js");
}

std::string read_three_js(const fs::path& file) {
  std::error_code ec;
  if (!fs::exists(file, ec)) {
    throw std::runtime_error(file.string() +
                             ": three.js not found (Debian package libjs-three, which tools/setup installs; "
                             "or give --three FILE)");
  }
  std::string text = read_text_file(file, kTextFileLimit, "three.js file");
  // The UMD build defines the global THREE; the module build (three.module.js) does not.
  if (text.find("REVISION") == std::string::npos || text.find("THREE") == std::string::npos) {
    throw std::runtime_error(file.string() + ": not a build of three.js that defines the global THREE (use three.min.js)");
  }
  if (text.find("</script") != std::string::npos || text.find("</SCRIPT") != std::string::npos) {
    throw std::runtime_error(file.string() + ": holds \"</script\", which would end the page's script element");
  }
  return text;
}

namespace {

/// Replaces each placeholder of the template once, in one pass, so that text put in is never
/// searched for placeholders itself.
std::string fill(const std::string& tmpl, const std::vector<std::pair<std::string, std::string>>& values) {
  std::string out;
  out.reserve(tmpl.size() + 4096);
  std::size_t at = 0;
  while (true) {
    std::size_t best = std::string::npos;
    const std::pair<std::string, std::string>* which = nullptr;
    for (const auto& v : values) {
      const std::size_t p = tmpl.find(v.first, at);
      if (p < best) {
        best = p;
        which = &v;
      }
    }
    if (which == nullptr) break;
    out.append(tmpl, at, best - at);
    out += which->second;
    at = best + which->first.size();
  }
  out.append(tmpl, at, std::string::npos);
  return out;
}

std::string html_text(const std::string& s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '&': out += "&amp;"; break;
      default: out += c;
    }
  }
  return out;
}

/// JSON text safe inside a script element: "</" only occurs inside JSON strings, where "<\/"
/// means the same.
std::string script_safe(std::string json) {
  for (std::size_t p = json.find("</"); p != std::string::npos; p = json.find("</", p + 3)) json.replace(p, 2, "<\\/");
  return json;
}

}  // namespace

std::string view_page(const nlohmann::json& scene, const std::string& three_js, const std::string& three_source) {
  const std::string title = scene.contains("title") && scene["title"].is_string() ? scene["title"].get<std::string>() : "";
  std::string source = three_source;
  for (std::size_t p = source.find("*/"); p != std::string::npos; p = source.find("*/")) source.replace(p, 2, "* /");
  return fill(kViewerHtml, {{"@COWELD_TITLE@", html_text("coweld view: " + title)},
                            {"@COWELD_THREE_SOURCE@", source},
                            {"@COWELD_THREE_JS@", three_js},
                            {"@COWELD_SCENE_JSON@", script_safe(scene.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace))},
                            {"@COWELD_VIEWER_JS@", kViewerJs}});
}

void write_text_file(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  if (!out) throw std::runtime_error(file.string() + ": cannot write");
  out.write(text.data(), static_cast<std::streamsize>(text.size()));
  out.close();
  if (!out) throw std::runtime_error(file.string() + ": write failed");
}

}  // namespace coweld::view
