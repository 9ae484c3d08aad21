#pragma once
// The page's template (host/view/viewer.html) and viewer script (host/view/viewer.js), built
// into coweld (host/view/embed_assets.cmake writes their definitions at build time), so that an
// installed coweld needs no data file for them. three.js is not among them: it is read from
// Debian's libjs-three when the page is written (view_page.hpp).

namespace coweld::view {

extern const char* const kViewerHtml;
extern const char* const kViewerJs;

}  // namespace coweld::view
