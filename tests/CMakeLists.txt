# One GoogleTest executable per tests/unit/test_*.cpp, each linked to every component, and
# its tests registered with ctest by gtest_discover_tests. Benchmarks live in tests/bench.
find_package(GTest REQUIRED)
include(GoogleTest)
# Orocos KDL is an independent reference (FK, IK) for the kinematics tests and benchmarks.
pkg_check_modules(KDL_PC REQUIRED IMPORTED_TARGET orocos-kdl)

# Tests of the firmware core alone (no host code): they link only the core and the boards, so
# the ThreadSanitizer stage of tools/run test, which builds these, need not build the host.
set(COWELD_CORE_ONLY_TESTS test_lockfree test_executive test_can_buses)

file(GLOB test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/unit/test_*.cpp")
foreach(src IN LISTS test_sources)
  get_filename_component(name "${src}" NAME_WE)
  add_executable(${name} "${src}")
  if(name IN_LIST COWELD_CORE_ONLY_TESTS)
    set(under_test coweld_firmware_core)
  else()
    set(under_test coweld_host)
  endif()
  # coweld_board_linux: the Linux port (SocketCAN, ...) is tested natively too.
  target_link_libraries(${name} PRIVATE ${under_test} coweld_board_linux GTest::gtest GTest::gtest_main GTest::gmock PkgConfig::KDL_PC coweld_warnings)
  target_include_directories(${name} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  # The code under test is built as configured (Release: -O3); the test files themselves at
  # -O1 compile about twice as fast, which keeps a clean CI build short on 2 cores.
  if(CMAKE_BUILD_TYPE STREQUAL "Release")
    target_compile_options(${name} PRIVATE -O1)
  endif()
  target_compile_definitions(${name} PRIVATE COWELD_BIN_DIR="$<TARGET_FILE_DIR:coweld>" COWELD_FW="$<TARGET_FILE:coweld-fw>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endforeach()

if(COWELD_BUILD_BENCH)
  add_subdirectory(bench)
endif()
