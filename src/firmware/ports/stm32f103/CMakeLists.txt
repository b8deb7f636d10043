# The STM32F103 ("Blue Pill") port: register-level drivers, start-up, linker
# script and the firmware image (docs/hardware.md).

# The drivers and the port's Hal: freestanding C++17 on registers passed by
# reference, so the host builds them too and tests them against fake register
# blocks (tests/firmware/ports/stm32f103). Waits go through mmio.hpp's seam:
# spin_wait.cpp on the MCU, the tests' peripheral model on the host.
ropegrip_component(ropegrip_stm32f103_drivers
  SOURCES clock.cpp gpio.cpp usart.cpp step_timer.cpp adc.cpp iwdg.cpp micros.cpp flash.cpp
          table_store.cpp port_hal.cpp
  DEPS ropegrip_firmware_core)

if(NOT (CMAKE_CROSSCOMPILING AND CMAKE_CXX_COMPILER MATCHES "arm-none-eabi"))
  return()
endif()

include(${PROJECT_SOURCE_DIR}/cmake/FirmwareImage.cmake)

# Start-up, the heap guard and the MCU side of the wait seam.
add_library(ropegrip_stm32f103_runtime OBJECT startup.cpp heap_guard.cpp spin_wait.cpp)
target_include_directories(ropegrip_stm32f103_runtime PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(ropegrip_stm32f103_runtime PRIVATE ropegrip_warnings)
# heap_guard.cpp defines malloc & co.: not builtins there.
set_source_files_properties(heap_guard.cpp PROPERTIES COMPILE_OPTIONS "-fno-builtin")

set(stm32f103_linker_script ${CMAKE_CURRENT_SOURCE_DIR}/stm32f103c8.ld)
set(stm32f103_link_options
  -nostartfiles       # startup.cpp is the start-up code
  --specs=nano.specs  # newlib-nano (memcpy, libm); its malloc is never linked
  -Wl,--gc-sections
  -Wl,--no-warn-rwx-segments)

add_executable(ropegrip-stm32f103 main.cpp)
target_link_libraries(ropegrip-stm32f103 PRIVATE ropegrip_stm32f103_runtime
  ropegrip_stm32f103_drivers ropegrip_firmware_core ropegrip_warnings)
# The port's own code keeps its frames small (the stack is 2 KB).
target_compile_options(ropegrip-stm32f103 PRIVATE -Wstack-usage=256)
target_compile_options(ropegrip_stm32f103_drivers PRIVATE -Wstack-usage=256)
target_compile_options(ropegrip_stm32f103_runtime PRIVATE -Wstack-usage=256)
ropegrip_firmware_image(ropegrip-stm32f103
  LINKER_SCRIPT ${stm32f103_linker_script}
  LINK_OPTIONS ${stm32f103_link_options} -Wl,--print-memory-usage
  FLASH_BUDGET 49152  # 48 KB (issue 6)
  RAM_BYTES 20480
  STACK_BYTES 2048    # __stack_size in the linker script
  STACK_ROOTS Reset_Handler USART1_IRQHandler SysTick_Handler)

# malloc/new must not link: a TU calling new, linked like the image, must
# fail on the heap guard's ASSERT.
add_library(ropegrip_stm32f103_heap_probe OBJECT checks/heap_probe.cpp)
ropegrip_expect_link_failure(stm32f103-heap-link-check
  OBJECT_TARGETS ropegrip_stm32f103_heap_probe ropegrip_stm32f103_runtime
  LINK_OPTIONS -T${stm32f103_linker_script} ${stm32f103_link_options}
  EXPECT "the heap is forbidden on the MCU")
