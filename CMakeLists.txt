cmake_minimum_required(VERSION 3.25)
project(coweld VERSION 0.1.0 LANGUAGES C CXX)

# coweld: cooperative multi-robot pipe welding (host planner + RT controller firmware).
# Layers: common <- board <- firmware <- host (README "Layout"). Each layer's CMakeLists.txt
# names its libraries and the folders each is built from; tools/check-layers enforces which
# folder may include which. tests/ mirrors the tree, one GoogleTest executable per test file.

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(COWELD_WERROR "Treat warnings as errors (CI turns this on)" OFF)
set(COWELD_SANITIZE "" CACHE STRING "Sanitizer build: '' | address (ASan+UBSan) | thread (TSan)")
set_property(CACHE COWELD_SANITIZE PROPERTY STRINGS "" address thread)
option(COWELD_BUILD_TESTS "Build the GoogleTest suites" ON)
option(COWELD_BUILD_BENCH "Build the Google Benchmark targets" ON)
# The controller alone: common, board, firmware and the coweld-fw package; no host/, no tests,
# no benchmarks, no coweld-host (OctoMap, FCL, GoogleTest are then not needed). For a cross build (tools/run package-arm64), where only the
# firmware's libraries are in the sysroot.
option(COWELD_FIRMWARE_ONLY "Build and package coweld-fw only (no host, tests, benchmarks)" OFF)

# Warnings for our own targets only (never for the Debian headers). No -Wnull-dereference:
# GCC 12 at -O3 reports false positives inside Eigen's vectorised stores into std::vector.
add_library(coweld_warnings INTERFACE)
target_compile_options(coweld_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
  -Wnon-virtual-dtor -Wold-style-cast -Wcast-align -Wunused -Woverloaded-virtual
  -Wdouble-promotion -Wformat=2 -Wimplicit-fallthrough)
if(COWELD_WERROR)
  target_compile_options(coweld_warnings INTERFACE -Werror)
endif()

if(COWELD_SANITIZE STREQUAL "address")
  # ASan + UBSan, every report fatal (-fno-sanitize-recover=all). Three UBSan checks are left
  # out because they cost more compile time than they earn here (measured on test_impedance.cpp,
  # clang 14 -O1: 64 s of CPU with them, 42 s without, 30 s for ASan alone, 40 s for g++ -O1
  # plain): vptr and function (dynamic type of polymorphic objects and of function pointers;
  # the code has few virtuals and no casts of function pointers) and object-size (ASan's
  # bounds checks cover it). Null, alignment (Eigen's fixed-size vectorised types), bounds,
  # shifts, signed overflow, float-to-int casts and the rest stay on.
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    add_compile_options(-fno-sanitize=vptr,function,object-size)
  else()
    add_compile_options(-fno-sanitize=vptr,object-size)
  endif()
  add_link_options(-fsanitize=address,undefined)
elseif(COWELD_SANITIZE STREQUAL "thread")
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
elseif(NOT COWELD_SANITIZE STREQUAL "")
  message(FATAL_ERROR "COWELD_SANITIZE must be '', 'address' or 'thread', not '${COWELD_SANITIZE}'")
endif()

# Dependencies: all from Debian packages (tools/setup installs them).
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZLIB_PC REQUIRED IMPORTED_TARGET zlib)
pkg_check_modules(SODIUM_PC REQUIRED IMPORTED_TARGET libsodium)
pkg_check_modules(INIH_PC REQUIRED IMPORTED_TARGET inih)  # EDS files (firmware/app/eds_file.hpp)

# coweld_library(NAME [RT] [DIRS dir...] [FILES file...] [EXCLUDE file...] [DEPS target...]):
# a static library of the .cpp files directly in each DIR (not below: every folder belongs
# to exactly one library, named in its CMakeLists.txt) plus FILES, less EXCLUDE and main.cpp.
# RT: the real-time core's rules, enforced by the compiler: no exceptions, no RTTI (the
# library must build for an RTOS board; tools/check-layers checks its includes).
# New files in a folder are picked up on the next build (CONFIGURE_DEPENDS).
function(coweld_library name)
  cmake_parse_arguments(A "RT" "" "DIRS;FILES;EXCLUDE;DEPS" ${ARGN})
  set(srcs "")
  foreach(d IN LISTS A_DIRS)
    file(GLOB s CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/${d}/*.cpp")
    list(APPEND srcs ${s})
  endforeach()
  foreach(f IN LISTS A_FILES)
    list(APPEND srcs "${PROJECT_SOURCE_DIR}/${f}")
  endforeach()
  foreach(f IN LISTS A_EXCLUDE)
    list(REMOVE_ITEM srcs "${PROJECT_SOURCE_DIR}/${f}")
  endforeach()
  list(FILTER srcs EXCLUDE REGEX "/main\\.cpp$")
  if(srcs)
    add_library(${name} STATIC ${srcs})
    target_link_libraries(${name} PUBLIC ${A_DEPS} PRIVATE coweld_warnings)
    target_include_directories(${name} PUBLIC "${PROJECT_SOURCE_DIR}")
    if(A_RT)
      target_compile_options(${name} PRIVATE -fno-exceptions -fno-rtti)
    endif()
  else()
    add_library(${name} INTERFACE)
    target_link_libraries(${name} INTERFACE ${A_DEPS})
    target_include_directories(${name} INTERFACE "${PROJECT_SOURCE_DIR}")
  endif()
endfunction()

# The shipped robot and cell files; the host finds robots by name here.
set(COWELD_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/data")

# libFuzzer targets (tests/fuzz, tools/fuzz): clang only, every library instrumented for
# coverage with ASan + UBSan (fatal); only the fuzz targets and what they link are built.
option(COWELD_FUZZ "libFuzzer targets in tests/fuzz (CC=clang CXX=clang++; see tools/fuzz)" OFF)
if(COWELD_FUZZ)
  include(tests/fuzz/fuzz_flags.cmake)
endif()

add_subdirectory(common)
add_subdirectory(board)
add_subdirectory(firmware)
if(NOT COWELD_FIRMWARE_ONLY)
  add_subdirectory(host)
endif()

if(COWELD_BUILD_TESTS AND NOT COWELD_FIRMWARE_ONLY)
  enable_testing()
  add_subdirectory(tests)
endif()

# --- Installation and Debian packages ---------------------------------------------------------
# `cmake --install` or `cpack -G DEB` (two packages, Debian 12; coweld-fw alone with
# COWELD_FIRMWARE_ONLY, e.g. the arm64 one of `tools/run package-arm64`):
#   coweld-fw   (component fw):   /usr/bin/coweld-fw, the shipped data (robots, cells, controller
#                                 configs) in /usr/share/coweld, the systemd unit, sysusers and
#                                 udev files, tools/preflight (and tools/latency when present).
#   coweld-host (component host): /usr/bin/coweld and tools/flash; depends on coweld-fw of the
#                                 same version for the data files (and its in-process simulation
#                                 uses the same firmware core and configs).
# Installed programs find the data through common/files/data_paths.cpp: <exe>/../share/coweld.
include(GNUInstallDirs)
set(COWELD_SHARE "${CMAKE_INSTALL_DATADIR}/coweld")
if(TARGET coweld)
  install(TARGETS coweld RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}" COMPONENT host)
endif()
if(TARGET coweld-fw)
  install(TARGETS coweld-fw RUNTIME DESTINATION "${CMAKE_INSTALL_BINDIR}" COMPONENT fw)
endif()
install(DIRECTORY data/robots data/cells data/controllers DESTINATION "${COWELD_SHARE}"
  COMPONENT fw FILES_MATCHING PATTERN "*.yaml")
install(FILES data/systemd/coweld-fw.service DESTINATION lib/systemd/system COMPONENT fw)
install(FILES data/systemd/coweld.sysusers DESTINATION lib/sysusers.d RENAME coweld.conf COMPONENT fw)
install(FILES data/systemd/60-coweld.rules DESTINATION lib/udev/rules.d COMPONENT fw)
install(FILES data/systemd/80-coweld-can.network DESTINATION "${COWELD_SHARE}/systemd" COMPONENT fw)
install(PROGRAMS tools/preflight DESTINATION "${COWELD_SHARE}/tools" COMPONENT fw)
install(PROGRAMS tools/launch DESTINATION "${COWELD_SHARE}/tools" COMPONENT fw)
if(EXISTS "${PROJECT_SOURCE_DIR}/tools/latency")
  install(PROGRAMS tools/latency DESTINATION "${COWELD_SHARE}/tools" COMPONENT fw)
endif()
if(NOT COWELD_FIRMWARE_ONLY)
  install(PROGRAMS tools/flash DESTINATION "${COWELD_SHARE}/tools" COMPONENT host)
endif()

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME coweld)
set(CPACK_PACKAGE_VENDOR "coweld")
set(CPACK_PACKAGE_CONTACT "coweld maintainers <coweld@localhost>")
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEB_COMPONENT_INSTALL ON)
if(COWELD_FIRMWARE_ONLY)
  set(CPACK_COMPONENTS_ALL fw)
else()
  set(CPACK_COMPONENTS_ALL fw host)
endif()
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)  # coweld-fw_0.1.0_amd64.deb
# CPack takes the architecture from the build machine's dpkg; a cross build names its target's
# (tools/aarch64-linux-gnu.cmake: coweld-fw_0.1.0_arm64.deb).
if(CMAKE_CROSSCOMPILING)
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
    set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE arm64)
  else()
    message(FATAL_ERROR "No Debian architecture known for CMAKE_SYSTEM_PROCESSOR '${CMAKE_SYSTEM_PROCESSOR}'")
  endif()
endif()
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_PACKAGE_HOMEPAGE "https://example.invalid/coweld")
# Runtime libraries of Debian 12 (checked with dpkg -S on the .so files each program NEEDs).
set(COWELD_DEB_BASE "libc6 (>= 2.36), libstdc++6 (>= 12), libgcc-s1 (>= 3.0), libyaml-cpp0.7 (>= 0.7.0), zlib1g (>= 1:1.2.13)")
set(CPACK_DEBIAN_FW_PACKAGE_NAME coweld-fw)
# A description's first line is the package synopsis.
set(CPACK_DEBIAN_FW_DESCRIPTION "coweld controller firmware for a PREEMPT_RT board
coweld-fw runs the welding cell's real-time cyclic executive (CiA 402 over SocketCAN,
wrist F/T sensors over UDP, signed jobs over LCM) as the systemd service coweld-fw,
with the shipped robot, cell and controller files and tools/preflight.")
set(CPACK_DEBIAN_FW_PACKAGE_DEPENDS "${COWELD_DEB_BASE}, liblcm1 (>= 1.3), libglib2.0-0 (>= 2.74), libsodium23 (>= 1.0.18), libinih1 (>= 55)")
set(CPACK_DEBIAN_FW_PACKAGE_RECOMMENDS "iproute2, can-utils, libsocketcan2")
set(CPACK_DEBIAN_FW_PACKAGE_CONTROL_EXTRA
  "${PROJECT_SOURCE_DIR}/data/systemd/postinst;${PROJECT_SOURCE_DIR}/data/systemd/prerm")
set(CPACK_DEBIAN_FW_PACKAGE_CONTROL_STRICT_PERMISSION ON)
set(CPACK_DEBIAN_HOST_PACKAGE_NAME coweld-host)
set(CPACK_DEBIAN_HOST_DESCRIPTION "coweld host tools: plan, check, upload and monitor welding jobs
The coweld command line: cell planning (GA), OctoMap collision checks, the job compiler
and signer, the uploader and monitor over LCM, the in-process simulation, the 3D view
(three.js from libjs-three; its stills through chromium), tools/flash.")
set(CPACK_DEBIAN_HOST_PACKAGE_DEPENDS "${COWELD_DEB_BASE}, liblcm1 (>= 1.3), libglib2.0-0 (>= 2.74), libsodium23 (>= 1.0.18), libinih1 (>= 55), liboctomap1.9 (>= 1.9.7), libfcl0.7 (>= 0.7.0), libccd2 (>= 2.0), liburdfdom-model3.0 (>= 3.0.1), libassimp5 (>= 5.2.5), libjs-three, coweld-fw (= ${PROJECT_VERSION})")
set(CPACK_DEBIAN_HOST_PACKAGE_RECOMMENDS "openssh-client, chromium")
# tests/cli/test_busload_cli.cpp (DebDepends) checks that these lists name the package of
# every library the built programs NEED (dpkg -S), so a library linked later is not forgotten.
include(CPack)
