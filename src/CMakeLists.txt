# MCU-portable components: freestanding-friendly C++ only (<cstdint>, <cmath>,
# <array>, ...; no Eigen, heap, exceptions or I/O). They build on the host and
# are cross-compiled for the STM32F103 by the firmware-arm-cortex-m3 preset.
set(ropegrip_mcu_dirs sensing protocol firmware/core firmware/ports/stm32f103)
foreach(dir IN LISTS ropegrip_mcu_dirs)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()

if(ROPEGRIP_MCU_ONLY)
  # Print text/data/bss of every MCU library in each build log.
  set(mcu_libs "")
  foreach(dir IN LISTS ropegrip_mcu_dirs)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
      get_directory_property(targets DIRECTORY ${dir} BUILDSYSTEM_TARGETS)
      foreach(t IN LISTS targets)
        get_target_property(type ${t} TYPE)
        if(type STREQUAL "STATIC_LIBRARY")
          list(APPEND mcu_libs ${t})
        endif()
      endforeach()
    endif()
  endforeach()
  if(NOT mcu_libs)
    message(FATAL_ERROR "ROPEGRIP_MCU_ONLY: no MCU-portable library found in src/{${ropegrip_mcu_dirs}}")
  endif()
  get_filename_component(compiler_dir ${CMAKE_CXX_COMPILER} DIRECTORY)
  find_program(ARM_SIZE NAMES arm-none-eabi-size HINTS ${compiler_dir} REQUIRED)
  list(TRANSFORM mcu_libs REPLACE "(.+)" "$<TARGET_FILE:\\1>" OUTPUT_VARIABLE mcu_files)
  add_custom_target(firmware-size ALL
    COMMAND ${ARM_SIZE} -t ${mcu_files}
    DEPENDS ${mcu_libs}
    COMMENT "Code/data size of the MCU-portable libraries (${mcu_libs})"
    VERBATIM)
  add_subdirectory(firmware/ports/qemu)  # ropegrip-qemu.elf, the emulated run's image (docs/qemu.md)
  return()
endif()

# Host-only components (Eigen, toml++, CLI11, nlohmann_json, the file system).
add_subdirectory(model)
add_subdirectory(cli)
add_subdirectory(twin)
add_subdirectory(experiment)
add_subdirectory(calibration)
add_subdirectory(firmware/ports/sil)  # the virtual gripper: core + twin on a pty
add_subdirectory(firmware/ports/qemu)  # ropegrip-qemu-run: the QEMU harness (docs/qemu.md)
add_subdirectory(studio/charts)  # Qt 6 Widgets + Charts
add_subdirectory(studio)  # the studio (upper computer): link, model, recording, app
