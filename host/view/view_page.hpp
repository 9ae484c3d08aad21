#pragma once
// The page of `coweld view`: one self-contained HTML file (nothing is loaded from the network or
// from other files) made of the template host/view/viewer.html, three.js (Debian's libjs-three,
// three.min.js, inlined), the scene JSON (scene_model.hpp) and host/view/viewer.js.
//
// Host side: throws std::runtime_error naming the file of what is missing or wrong.

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>

namespace coweld::view {

/// Debian's build of three.js: $COWELD_THREE_JS when set, else
/// /usr/share/javascript/three/three.min.js (package libjs-three, r111 on Debian 12).
std::filesystem::path default_three_js();

/// The three.js file's text. Throws naming the file (and the package that ships it) when it is
/// missing, not a regular file, over 16 MiB, or does not define the global THREE.
std::string read_three_js(const std::filesystem::path& file);

/// The page. `three_js` is the library's text, `three_source` says where it came from (shown in
/// a comment). The scene's text is escaped so that no "</" can end its script element.
std::string view_page(const nlohmann::json& scene, const std::string& three_js, const std::string& three_source);

/// Writes `text` to `file` (its folder must exist). Throws naming the file.
void write_text_file(const std::filesystem::path& file, const std::string& text);

}  // namespace coweld::view
