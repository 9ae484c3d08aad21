cmake_minimum_required(VERSION 3.25)
project(coweld VERSION 0.1.0 LANGUAGES C CXX)

# coweld: cooperative multi-robot pipe welding (host planner + RT controller firmware).
# Layers: common <- board <- firmware <- host. Each folder's CMakeLists.txt defines one
# target per component; tests/ builds one GoogleTest executable per test file.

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
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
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

# coweld_component(NAME DIR [DEPS...]): a static library from every .cpp below DIR except
# the files named main.cpp (those are programs). New files are picked up on the next build
# (CONFIGURE_DEPENDS), so adding a concept means adding its .hpp/.cpp pair, nothing more.
function(coweld_component name dir)
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/${dir}/*.cpp")
  list(FILTER srcs EXCLUDE REGEX "/main\\.cpp$")
  if(srcs)
    add_library(${name} STATIC ${srcs})
    target_link_libraries(${name} PUBLIC ${ARGN} PRIVATE coweld_warnings)
    target_include_directories(${name} PUBLIC "${PROJECT_SOURCE_DIR}")
  else()
    add_library(${name} INTERFACE)
    target_link_libraries(${name} INTERFACE ${ARGN})
    target_include_directories(${name} INTERFACE "${PROJECT_SOURCE_DIR}")
  endif()
endfunction()

# The shipped robot and cell files; the host finds robots by name here.
set(COWELD_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/data")

add_subdirectory(common)
add_subdirectory(board)
add_subdirectory(firmware)
add_subdirectory(host)

if(COWELD_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
