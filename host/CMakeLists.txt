# coweld_host: planning, mapping, job compiler, link, reports. coweld is the CLI program.
# Maps and collision checks (host/map): OctoMap and FCL (built with OctoMap support) from the
# Debian packages' CMake config files (/usr/share/octomap, /usr/lib/x86_64-linux-gnu/cmake/fcl).
# The firmware's app library is linked for `coweld demo` (the controller in-process) and
# `coweld busload` (the controller configuration); nothing else in host/ includes firmware/.
# URDF import (host/robot, `coweld robot import`): Debian's liburdfdom, its model parser only
# (urdfdom.pc would also link the sensor, world and state libraries), and libassimp for meshes.
find_package(octomap REQUIRED)
find_package(fcl REQUIRED)
find_library(COWELD_URDFDOM_MODEL urdfdom_model REQUIRED)
find_path(COWELD_URDFDOM_INCLUDE urdf_parser/urdf_parser.h REQUIRED)
pkg_check_modules(ASSIMP_PC REQUIRED IMPORTED_TARGET assimp)
coweld_library(coweld_host
  DIRS host host/calib host/cli host/demo host/job host/link host/map host/plan host/report host/robot host/sim host/view
  DEPS coweld_fw_app coweld_board_sim coweld_common
    CLI11::CLI11 nlohmann_json::nlohmann_json PkgConfig::SODIUM_PC fcl octomap octomath
    "${COWELD_URDFDOM_MODEL}" PkgConfig::ASSIMP_PC)
target_include_directories(coweld_host SYSTEM PRIVATE "${COWELD_URDFDOM_INCLUDE}")
# `coweld view` (host/view): the page's template and viewer script are compiled in (an installed
# coweld needs no data file for them); three.js is read from Debian's libjs-three at run time.
set(COWELD_VIEW_ASSETS "${CMAKE_CURRENT_BINARY_DIR}/view_assets.cpp")
add_custom_command(OUTPUT "${COWELD_VIEW_ASSETS}"
  COMMAND "${CMAKE_COMMAND}" -DHTML=${CMAKE_CURRENT_SOURCE_DIR}/view/viewer.html
    -DJS=${CMAKE_CURRENT_SOURCE_DIR}/view/viewer.js -DOUT=${COWELD_VIEW_ASSETS}
    -P "${CMAKE_CURRENT_SOURCE_DIR}/view/embed_assets.cmake"
  DEPENDS view/viewer.html view/viewer.js view/embed_assets.cmake
  COMMENT "coweld view: embedding viewer.html and viewer.js" VERBATIM)
target_sources(coweld_host PRIVATE "${COWELD_VIEW_ASSETS}")
add_executable(coweld main.cpp)
target_link_libraries(coweld PRIVATE coweld_host coweld_warnings)
