# libFuzzer targets, one per decoder of untrusted bytes (tests/fuzz/README.md lists them with
# their invariants). Configured only with -DCOWELD_FUZZ=ON (fuzz_flags.cmake); tools/fuzz
# builds `coweld_fuzz` and runs them over tests/fuzz/corpus/<target> and regressions/<target>.

# The host's decoders live in coweld_host, which links everything the planner needs (OctoMap,
# FCL, assimp, ...); the fuzz build compiles only the host files that hold a decoder and what
# they call. Likewise the two readers of firmware/app (coweld_fw_app links both boards).
add_library(coweld_fuzz_host STATIC
  "${PROJECT_SOURCE_DIR}/host/calib/chain_record.cpp"
  "${PROJECT_SOURCE_DIR}/host/job/job_codec.cpp"
  "${PROJECT_SOURCE_DIR}/host/map/point_cloud.cpp"
  "${PROJECT_SOURCE_DIR}/host/link/answer_freshness.cpp"
  "${PROJECT_SOURCE_DIR}/host/link/job_uploader.cpp"
  "${PROJECT_SOURCE_DIR}/host/link/run_report.cpp"
  "${PROJECT_SOURCE_DIR}/host/link/signed_messages.cpp"
  "${PROJECT_SOURCE_DIR}/host/link/status_listener.cpp"
  "${PROJECT_SOURCE_DIR}/host/report/gnuplot.cpp")
target_link_libraries(coweld_fuzz_host PUBLIC coweld_common nlohmann_json::nlohmann_json
  PRIVATE coweld_warnings)
add_library(coweld_fuzz_fw_app STATIC
  "${PROJECT_SOURCE_DIR}/firmware/app/eds_file.cpp"
  "${PROJECT_SOURCE_DIR}/firmware/app/fw_config.cpp")
target_link_libraries(coweld_fuzz_fw_app PUBLIC coweld_fw_rt coweld_common PkgConfig::INIH_PC
  PRIVATE coweld_warnings)

add_custom_target(coweld_fuzz)

# coweld_fuzz_target(NAME DEPS...): tests/fuzz/NAME.cpp linked with libFuzzer's main.
function(coweld_fuzz_target name)
  add_executable(${name} "${CMAKE_CURRENT_SOURCE_DIR}/${name}.cpp")
  target_link_libraries(${name} PRIVATE ${ARGN} coweld_warnings)
  target_include_directories(${name} PRIVATE "${PROJECT_SOURCE_DIR}")
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(coweld_fuzz ${name})
endfunction()

coweld_fuzz_target(fuzz_job_view coweld_fuzz_host)
coweld_fuzz_target(fuzz_link_messages coweld_fw_link coweld_fuzz_host)
coweld_fuzz_target(fuzz_link_sequence coweld_fw_link coweld_fuzz_host)
coweld_fuzz_target(fuzz_host_answers coweld_fuzz_host)
coweld_fuzz_target(fuzz_etherdaq coweld_fw_rt coweld_board_sim_devices)
coweld_fuzz_target(fuzz_canopen_master coweld_fw_rt coweld_board_sim_devices)
coweld_fuzz_target(fuzz_cia401_io coweld_fw_rt coweld_board_sim_devices)
coweld_fuzz_target(fuzz_point_cloud coweld_fuzz_host)
coweld_fuzz_target(fuzz_yaml_files coweld_fuzz_fw_app coweld_board_sim_devices)
coweld_fuzz_target(fuzz_eds coweld_fuzz_fw_app)
coweld_fuzz_target(fuzz_lcm_log coweld_fuzz_host)

# The seed corpora and issue 18's reproducers (committed; run after a format change).
add_executable(make_corpus "${CMAKE_CURRENT_SOURCE_DIR}/make_corpus.cpp")
target_link_libraries(make_corpus PRIVATE coweld_fuzz_host coweld_warnings)
target_include_directories(make_corpus PRIVATE "${PROJECT_SOURCE_DIR}")
target_compile_definitions(make_corpus PRIVATE COWELD_FUZZ_DATA_DIR="${PROJECT_SOURCE_DIR}/data")
add_dependencies(coweld_fuzz make_corpus)
