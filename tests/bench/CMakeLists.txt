# Benchmarks (not part of ctest): speed targets are measured here, never in unit tests.
find_package(benchmark REQUIRED)

file(GLOB bench_sources CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp")
foreach(src IN LISTS bench_sources)
  get_filename_component(stem "${src}" NAME_WE)
  string(REGEX REPLACE "^bench_" "" what "${stem}")
  set(name coweld_bench_${what})
  add_executable(${name} "${src}")
  target_link_libraries(${name} PRIVATE coweld_host benchmark::benchmark coweld_warnings)
  target_link_libraries(${name} PRIVATE PkgConfig::KDL_PC)
endforeach()
# The latency probe can run a CANopen master with simulated drives around its work (--canopen).
target_link_libraries(coweld_bench_latency PRIVATE coweld_fw_rt coweld_board_sim_devices)
