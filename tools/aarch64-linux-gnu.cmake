# CMake toolchain file: coweld-fw for a Debian 12 arm64 controller board, cross-compiled on an
# amd64 Debian 12 machine (`tools/run package-arm64`). Debian's cross compiler
# (crossbuild-essential-arm64: aarch64-linux-gnu-g++ 12 with its own glibc and libstdc++) and
# a sysroot of Debian's arm64 -dev packages made by tools/sysroot-arm64:
#   cmake -S . -B build-arm64 -DCMAKE_TOOLCHAIN_FILE=tools/aarch64-linux-gnu.cmake \
#     -DCOWELD_SYSROOT=build-arm64/sysroot -DCOWELD_FIRMWARE_ONLY=ON
# Libraries, headers and CMake packages come from the sysroot only; programs from the host
# (lcm-gen and pkg-config run here, as amd64).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)

if(NOT COWELD_SYSROOT)
  set(COWELD_SYSROOT "$ENV{COWELD_SYSROOT}")
endif()
if(NOT IS_DIRECTORY "${COWELD_SYSROOT}/usr/lib/aarch64-linux-gnu")
  message(FATAL_ERROR "COWELD_SYSROOT ('${COWELD_SYSROOT}') is not an arm64 sysroot: make one with tools/sysroot-arm64 DIR, then -DCOWELD_SYSROOT=DIR/sysroot")
endif()
get_filename_component(COWELD_SYSROOT "${COWELD_SYSROOT}" ABSOLUTE)
# try_compile projects read this file again: hand them the sysroot.
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES COWELD_SYSROOT)

set(CMAKE_SYSROOT "${COWELD_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH "${COWELD_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# The host's pkg-config reads the sysroot's .pc files only (lcm.pc, glib-2.0.pc, ...) and
# prefixes their -I and -L paths with the sysroot.
set(ENV{PKG_CONFIG_SYSROOT_DIR} "${COWELD_SYSROOT}")
set(ENV{PKG_CONFIG_LIBDIR} "${COWELD_SYSROOT}/usr/lib/aarch64-linux-gnu/pkgconfig:${COWELD_SYSROOT}/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_PATH} "")
