# CMake toolchain file: Debian's gcc-arm-none-eabi with newlib, for an Arm Cortex-M7 with the
# double-precision FPU (FPv5-D16, hard-float ABI; e.g. STM32H7, i.MX RT1170): the class of
# part a servo or robot controller board carries, with the double arithmetic the control laws
# use (Eigen in double precision) in hardware. The image is linked, never run here.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)
set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)
set(COWELD_ARM_FLAGS "-mcpu=cortex-m7 -mfpu=fpv5-d16 -mfloat-abi=hard -mthumb")
set(CMAKE_C_FLAGS_INIT "${COWELD_ARM_FLAGS}")
set(CMAKE_CXX_FLAGS_INIT "${COWELD_ARM_FLAGS}")
set(CMAKE_EXE_LINKER_FLAGS_INIT "${COWELD_ARM_FLAGS} --specs=nano.specs --specs=nosys.specs")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
