# Toolchain for the STM32F103 (Cortex-M3, no FPU): bare metal, GNU Arm
# Embedded toolchain from Debian (gcc-arm-none-eabi + newlib + libstdc++).
# Used by the firmware-arm-cortex-m3 preset. Cross-compiling turns on
# ROPEGRIP_MCU_ONLY (top-level CMakeLists.txt): only MCU-portable libraries build.
set(CMAKE_SYSTEM_NAME Generic)
set(CMAKE_SYSTEM_PROCESSOR arm)

set(CMAKE_C_COMPILER arm-none-eabi-gcc)
set(CMAKE_CXX_COMPILER arm-none-eabi-g++)
# Compiler checks must not link: there is no startup code or linker script.
set(CMAKE_TRY_COMPILE_TARGET_TYPE STATIC_LIBRARY)

# -mfloat-abi=soft: the M3 has no FPU, floats go through libgcc.
# -ffunction/data-sections: lets the firmware link drop unused code (--gc-sections).
set(_mcu "-mcpu=cortex-m3 -mthumb -mfloat-abi=soft -ffunction-sections -fdata-sections")
set(CMAKE_C_FLAGS_INIT "${_mcu}")
# No exceptions/RTTI (size, no unwinder); no guard locks around local statics (no RTOS).
set(CMAKE_CXX_FLAGS_INIT "${_mcu} -fno-exceptions -fno-rtti -fno-threadsafe-statics")

# Never pick up host libraries or headers (Eigen, GTest, ...); programs are host
# tools. An empty root path would silently search the host, so name Debian's.
set(CMAKE_FIND_ROOT_PATH /usr/lib/arm-none-eabi)
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
