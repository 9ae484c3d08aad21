# The bare-metal image of the RT core: a project of its own (the main project's dependencies,
# YAML, LCM, sodium, do not exist for the target, and none of them may be needed).
#   cmake -S firmware/image -B build-cross -DCMAKE_TOOLCHAIN_FILE=firmware/image/arm-none-eabi.cmake \
#         -DCOWELD_IMAGE_DATA=build/tests/image_data.cpp
# tools/run cross does exactly that and prints the size and stack report.
#
# The image: the RT library (firmware/runtime, safety, fieldbus, control) and the RT-safe
# common code it reaches (tools/check-layers --list-rt), the board port, board/null and the
# POSIX-free simulated devices of board/sim (drives, in-process buses), the image's run
# (image_run.cpp) with its generated data, and a bare-metal runtime (bare_metal_runtime.cpp:
# the entry, an allocator that traps once armed, 64-bit atomics for a core without LDREXD).
cmake_minimum_required(VERSION 3.25)
project(coweld_image LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE MinSizeRel CACHE STRING "Build type" FORCE)
endif()
if(NOT COWELD_IMAGE_DATA)
  message(FATAL_ERROR "COWELD_IMAGE_DATA: the generated image_data.cpp (the main build's tests/image_data.cpp)")
endif()
get_filename_component(root "${CMAKE_CURRENT_SOURCE_DIR}/../.." ABSOLUTE)

set(dirs firmware/runtime firmware/safety firmware/fieldbus firmware/control
  common/math common/control common/job common/fieldbus common/rt board board/null)
set(srcs "")
foreach(d IN LISTS dirs)
  file(GLOB s "${root}/${d}/*.cpp")
  list(APPEND srcs ${s})
endforeach()
list(REMOVE_ITEM srcs "${root}/common/fieldbus/can_bus_load.cpp")  # host and config side
list(APPEND srcs
  "${root}/board/sim/inproc_can_bus.cpp" "${root}/board/sim/inproc_datagram.cpp"
  "${root}/board/sim/sim_cia402_drive.cpp"
  "${root}/board/sim/sim_object_dictionary.cpp"
  "${CMAKE_CURRENT_SOURCE_DIR}/bare_metal_runtime.cpp" "${COWELD_IMAGE_DATA}")

# Everything but the run, compiled once; two images link it: coweld-rt-image.elf, and
# coweld-rt-image-inject.elf whose cycle allocates on purpose (COWELD_IMAGE_INJECT_ALLOC), so
# tools/image-report's allocation check is seen to fail where it must.
add_library(coweld_image_core OBJECT ${srcs})
set(image_flags -fno-exceptions -fno-rtti -ffunction-sections -fdata-sections -fstack-usage
  -fcallgraph-info=su -Wall -Wextra -Wno-psabi -Werror)
# -fstack-usage and -fcallgraph-info=su: per-function frames and the call graph, which
# tools/image-report sums along the worst path from the cycle.
target_compile_options(coweld_image_core PRIVATE ${image_flags})
target_compile_definitions(coweld_image_core PRIVATE COWELD_NO_ZLIB EIGEN_NO_IO)
target_include_directories(coweld_image_core PRIVATE "${root}")
target_include_directories(coweld_image_core SYSTEM PRIVATE /usr/include/eigen3)
foreach(image coweld-rt-image coweld-rt-image-inject)
  add_executable(${image}.elf "${CMAKE_CURRENT_SOURCE_DIR}/image_run.cpp" $<TARGET_OBJECTS:coweld_image_core>)
  target_compile_options(${image}.elf PRIVATE ${image_flags})
  target_compile_definitions(${image}.elf PRIVATE COWELD_NO_ZLIB EIGEN_NO_IO)
  target_include_directories(${image}.elf PRIVATE "${root}")
  target_include_directories(${image}.elf SYSTEM PRIVATE /usr/include/eigen3)
  target_link_options(${image}.elf PRIVATE -Wl,--gc-sections -Wl,-Map=${image}.map)
endforeach()
target_compile_definitions(coweld-rt-image-inject.elf PRIVATE COWELD_IMAGE_INJECT_ALLOC)
