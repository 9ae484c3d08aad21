# Included by the top-level CMakeLists.txt under -DCOWELD_FUZZ=ON, before any library is
# defined: every object of the build gets libFuzzer's coverage instrumentation
# (-fsanitize=fuzzer-no-link) and ASan + UBSan with every report fatal (the checks left out
# as in COWELD_SANITIZE=address, for the same compile-time reasons). -O1 -g: the fuzzer's
# usual trade of speed and readable reports; asserts stay on (CMAKE_BUILD_TYPE=Debug from
# tools/fuzz), since JobView and others check their preconditions with assert. The fuzz
# targets themselves (tests/fuzz/CMakeLists.txt, added here; the libraries they name are defined later) link
# with -fsanitize=fuzzer. Build only them: `cmake --build build-fuzz --target coweld_fuzz`.
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "COWELD_FUZZ needs clang (CC=clang CXX=clang++), not ${CMAKE_CXX_COMPILER_ID}")
endif()
if(NOT COWELD_SANITIZE STREQUAL "")
  message(FATAL_ERROR "COWELD_FUZZ brings its own sanitizers: leave COWELD_SANITIZE empty")
endif()
add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=all
  -fno-sanitize=vptr,function,object-size -fno-omit-frame-pointer -O1 -g)
add_link_options(-fsanitize=address,undefined)
add_subdirectory("${PROJECT_SOURCE_DIR}/tests/fuzz" "${PROJECT_BINARY_DIR}/fuzz")
