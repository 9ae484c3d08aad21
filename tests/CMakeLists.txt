# The tests mirror the tree: tests/<layer>/test_*.cpp is one GoogleTest executable that links
# only the layer it tests, registered with ctest by gtest_discover_tests and labelled:
#   common, board, firmware, host   label unit         (the library of that layer)
#   integration                     label integration  (several layers: coweld_host)
#   cli                             label cli          (runs the built programs)
# plus `slow` for the executables named in COWELD_SLOW_TESTS. Shared helpers live in
# tests/support. `ctest -L unit`, `ctest -LE slow`, ... select by label.
find_package(GTest REQUIRED)
include(GoogleTest)
# Orocos KDL is an independent reference (FK, IK) for the kinematics tests and benchmarks.
pkg_check_modules(KDL_PC REQUIRED IMPORTED_TARGET orocos-kdl)

# The paper job, planned once per build (not once per test process): tests that include
# tests/support/paper_job.hpp read it.
set(COWELD_PAPER_JOB "${CMAKE_CURRENT_BINARY_DIR}/paper.job")
add_custom_command(OUTPUT "${COWELD_PAPER_JOB}"
  COMMAND coweld plan paper --no-check --quiet -o "${COWELD_PAPER_JOB}"
  DEPENDS coweld "${COWELD_DATA_DIR}/cells/paper.yaml"
  COMMENT "coweld plan paper --no-check: the tests' paper job" VERBATIM)
# paper-clear planned for the real board's controller configuration (its period, its robots):
# the job the README's board procedure uploads; tests/integration/test_period_source.cpp
# admits it into a controller configured from that file.
set(COWELD_PAPER_CLEAR_LINUX_JOB "${CMAKE_CURRENT_BINARY_DIR}/paper-clear-linux.job")
add_custom_command(OUTPUT "${COWELD_PAPER_CLEAR_LINUX_JOB}"
  COMMAND coweld plan paper-clear --no-check --quiet
    --controller "${COWELD_DATA_DIR}/controllers/paper-linux.yaml" -o "${COWELD_PAPER_CLEAR_LINUX_JOB}"
  DEPENDS coweld "${COWELD_DATA_DIR}/cells/paper-clear.yaml" "${COWELD_DATA_DIR}/controllers/paper-linux.yaml"
  COMMENT "coweld plan paper-clear --controller paper-linux.yaml: the tests' real-board job" VERBATIM)
add_custom_target(coweld_test_paper_job DEPENDS "${COWELD_PAPER_JOB}" "${COWELD_PAPER_CLEAR_LINUX_JOB}")

set(COWELD_SLOW_TESTS test_fw_runtime test_fw_controller_paths test_sim_scenario test_lcm_link test_two_process test_two_cells)

# Common tests link the RT-safe common code; those of the readers, models, link codec or
# bus-load estimate (an include of common/files, model, link or can_bus_load) coweld_common.
set(coweld_layer_libs_common coweld_common_rt)
set(coweld_layer_libs_board coweld_board_linux coweld_board_sim coweld_board_null)
# Firmware tests link the RT core, the simulated devices and the other boards; those of the
# comms thread or the app (a test that includes firmware/link/ or firmware/app/) get
# coweld_fw_app as well, and those of the simulated cell (plant, cell board, F/T sensor)
# coweld_board_sim, so the TSan stage's firmware tests build no LCM, YAML or cell code.
set(coweld_layer_libs_firmware coweld_fw_rt coweld_board_sim_devices coweld_board_linux coweld_board_null)
set(coweld_layer_libs_host coweld_host)
set(coweld_layer_libs_integration coweld_host coweld_board_linux coweld_board_null)
set(coweld_layer_libs_cli coweld_host)
set(coweld_layer_label_common unit)
set(coweld_layer_label_board unit)
set(coweld_layer_label_firmware unit)
set(coweld_layer_label_host unit)
set(coweld_layer_label_integration integration)
set(coweld_layer_label_cli cli)

foreach(layer common board firmware host integration cli)
  file(GLOB test_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/${layer}/test_*.cpp")
  foreach(src IN LISTS test_sources)
    get_filename_component(name "${src}" NAME_WE)
    add_executable(${name} "${src}")
    file(READ "${src}" test_text)
    target_link_libraries(${name} PRIVATE ${coweld_layer_libs_${layer}} GTest::gtest GTest::gtest_main GTest::gmock
      PkgConfig::KDL_PC coweld_warnings)
    if(layer STREQUAL "firmware" AND test_text MATCHES "#include \"firmware/(app|link)/")
      target_link_libraries(${name} PRIVATE coweld_fw_app)
    endif()
    if(layer STREQUAL "common" AND test_text MATCHES "#include \"common/(files|model|link)/|can_bus_load")
      target_link_libraries(${name} PRIVATE coweld_common)
    endif()
    if(test_text MATCHES "#include \"board/sim/(cell_plant|sim_cell_board|sim_ft_server)")
      target_link_libraries(${name} PRIVATE coweld_board_sim)
    endif()
    target_include_directories(${name} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
    # The code under test is built as configured (Release: -O3); the test files themselves at
    # -O1 compile about twice as fast, which keeps a clean CI build short on 2 cores.
    if(CMAKE_BUILD_TYPE STREQUAL "Release")
      target_compile_options(${name} PRIVATE -O1)
    endif()
    set(labels ${coweld_layer_label_${layer}} ${layer})
    if(name IN_LIST COWELD_SLOW_TESTS)
      list(APPEND labels slow)
    endif()
    if(test_text MATCHES "support/(paper_job|running_cell)\\.hpp|COWELD_PAPER_JOB|COWELD_PAPER_CLEAR_LINUX_JOB")
      add_dependencies(${name} coweld_test_paper_job)
      target_compile_definitions(${name} PRIVATE COWELD_PAPER_JOB="${COWELD_PAPER_JOB}"
        COWELD_PAPER_CLEAR_LINUX_JOB="${COWELD_PAPER_CLEAR_LINUX_JOB}")
    endif()
    if(test_text MATCHES "COWELD_DATA_DIR")
      target_compile_definitions(${name} PRIVATE COWELD_DATA_DIR="${COWELD_DATA_DIR}")
    endif()
    if(layer STREQUAL "cli" OR layer STREQUAL "integration" OR layer STREQUAL "firmware")
      target_compile_definitions(${name} PRIVATE COWELD_BIN_DIR="$<TARGET_FILE_DIR:coweld>"
        COWELD_FW="$<TARGET_FILE:coweld-fw>")
    endif()
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
    # Labels are a list, which gtest_discover_tests' PROPERTIES cannot carry through its
    # generated script; a script of our own, read by ctest after the discovered tests, sets
    # them on the list of names discovery leaves in <target>_TESTS.
    string(APPEND coweld_label_script
      "if(DEFINED ${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES LABELS \"${labels}\")\nendif()\n")
  endforeach()
endforeach()

# The bare-metal image's run, natively (firmware/image): its data generated from the shipped
# controller configuration and the paper job, its test built plain and with an injected
# allocation in the cycle (which must fail).
set(COWELD_IMAGE_DATA "${CMAKE_CURRENT_BINARY_DIR}/image_data.cpp")
set(COWELD_IMAGE_SAMPLES 400)
add_executable(make_image_data support/make_image_data.cpp)
target_link_libraries(make_image_data PRIVATE coweld_host coweld_warnings)
add_custom_command(OUTPUT "${COWELD_IMAGE_DATA}"
  COMMAND make_image_data "${COWELD_DATA_DIR}/controllers/paper-sim.yaml" "${COWELD_PAPER_JOB}"
    ${COWELD_IMAGE_SAMPLES} "${COWELD_IMAGE_DATA}"
  DEPENDS make_image_data "${COWELD_PAPER_JOB}" "${COWELD_DATA_DIR}/controllers/paper-sim.yaml"
  COMMENT "make_image_data: the bare-metal image's cell and job" VERBATIM)
add_custom_target(coweld_image_data DEPENDS "${COWELD_IMAGE_DATA}")
target_sources(test_rt_image PRIVATE "${PROJECT_SOURCE_DIR}/firmware/image/image_run.cpp" "${COWELD_IMAGE_DATA}")
add_executable(test_rt_image_inject_alloc firmware/test_rt_image.cpp
  "${PROJECT_SOURCE_DIR}/firmware/image/image_run.cpp" "${COWELD_IMAGE_DATA}")
target_compile_definitions(test_rt_image_inject_alloc PRIVATE COWELD_IMAGE_INJECT_ALLOC)
target_link_libraries(test_rt_image_inject_alloc PRIVATE ${coweld_layer_libs_firmware} GTest::gtest GTest::gtest_main
  coweld_warnings)
target_include_directories(test_rt_image_inject_alloc PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
gtest_discover_tests(test_rt_image_inject_alloc TEST_SUFFIX .InjectedAllocation DISCOVERY_TIMEOUT 60
  PROPERTIES TIMEOUT 600)
string(APPEND coweld_label_script
  "if(DEFINED test_rt_image_inject_alloc_TESTS)\n  set_tests_properties(\${test_rt_image_inject_alloc_TESTS} PROPERTIES LABELS \"unit;firmware\")\nendif()\n")

file(WRITE "${CMAKE_CURRENT_BINARY_DIR}/coweld_test_labels.cmake" "${coweld_label_script}")
set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${CMAKE_CURRENT_BINARY_DIR}/coweld_test_labels.cmake")

# The soak (tools/soak): the firmware on the sim board through the paper job again and again
# with random faults, sampling memory, descriptors, ring fill and cycle times. Not a ctest test
# (it runs for minutes); tools/soak builds and runs it, `tools/run test` for 2 minutes.
add_executable(coweld_soak soak/soak.cpp)
target_link_libraries(coweld_soak PRIVATE ${coweld_layer_libs_integration} coweld_warnings)
target_include_directories(coweld_soak PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
add_dependencies(coweld_soak coweld_test_paper_job)
target_compile_definitions(coweld_soak PRIVATE COWELD_PAPER_JOB="${COWELD_PAPER_JOB}"
  COWELD_PAPER_CLEAR_LINUX_JOB="${COWELD_PAPER_CLEAR_LINUX_JOB}")

if(COWELD_BUILD_BENCH)
  add_subdirectory(bench)
endif()
