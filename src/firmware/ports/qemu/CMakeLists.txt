# The QEMU port (DESIGN.md §4 "qemu", docs/qemu.md): the firmware core in an
# image for QEMU's stm32vldiscovery with the plant on the host (hardware in
# the loop, lock-step), and the host harness that runs it against the twin.
if(ROPEGRIP_MCU_ONLY)
  # ropegrip-qemu.elf: own startup, linker script, USART driver; no heap.
  set(qemu_ld ${CMAKE_CURRENT_SOURCE_DIR}/mcu/stm32vldiscovery.ld)
  set(qemu_link_options
    -T${qemu_ld} -nostartfiles --specs=nano.specs -Wl,--gc-sections -Wl,--fatal-warnings)
  # Reset, vectors, semihosting and the heap guard.
  add_library(ropegrip_qemu_runtime OBJECT mcu/startup.cpp mcu/semihosting.cpp mcu/no_heap.cpp)
  target_include_directories(ropegrip_qemu_runtime PUBLIC ${PROJECT_SOURCE_DIR}/include)
  target_link_libraries(ropegrip_qemu_runtime PRIVATE ropegrip_warnings)
  # no_heap.cpp defines malloc & co.: not builtins there.
  set_source_files_properties(mcu/no_heap.cpp PROPERTIES COMPILE_OPTIONS "-fno-builtin")
  # The image, and the same with the sensing's paper method on beside the
  # model method (docs/qemu.md §4: what the update costs with both).
  function(ropegrip_qemu_image name paper_method)
    add_executable(${name} mcu/main.cpp hil_firmware.cpp usart.cpp)
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/include mcu)
    target_link_libraries(${name} PRIVATE ropegrip_qemu_runtime ropegrip_firmware_core
                          ropegrip_warnings)
    # The port's own frames stay small (the stack is what .bss leaves of 8 KB).
    target_compile_options(${name} PRIVATE -Wstack-usage=256)
    target_compile_definitions(${name} PRIVATE ROPEGRIP_QEMU_PAPER_METHOD=${paper_method})
    target_link_options(${name} PRIVATE ${qemu_link_options}
                        -Wl,-Map=$<TARGET_FILE:${name}>.map)
    set_target_properties(${name} PROPERTIES LINK_DEPENDS ${qemu_ld})
  endfunction()
  ropegrip_qemu_image(ropegrip-qemu.elf 0)
  ropegrip_qemu_image(ropegrip-qemu-paper-method.elf 1)
  target_compile_options(ropegrip_qemu_runtime PRIVATE -Wstack-usage=256)
  # Sizes against the budgets (flash <= 48 KB, RAM <= 8 KB with the stack),
  # printed in every build log; the linker script's ASSERTs enforce them.
  add_custom_target(ropegrip-qemu-size ALL
    COMMAND ${CMAKE_COMMAND} -DSIZE=${ARM_SIZE} -DELF=$<TARGET_FILE:ropegrip-qemu.elf>
            -P ${CMAKE_CURRENT_SOURCE_DIR}/size_report.cmake
    DEPENDS ropegrip-qemu.elf
    COMMENT "Size of ropegrip-qemu.elf"
    VERBATIM)
  # new/malloc must not link: an application calling new, linked like the
  # image, must fail on no_heap.cpp's undefined symbol.
  include(${PROJECT_SOURCE_DIR}/cmake/FirmwareImage.cmake)
  add_library(ropegrip_qemu_heap_probe OBJECT mcu/checks/heap_probe.cpp)
  target_link_libraries(ropegrip_qemu_heap_probe PRIVATE ropegrip_warnings)
  ropegrip_expect_link_failure(qemu-heap-link-check
    OBJECT_TARGETS ropegrip_qemu_heap_probe ropegrip_qemu_runtime
    LINK_OPTIONS ${qemu_link_options}
    EXPECT "ropegrip_qemu_image_has_no_heap__new_delete_or_malloc_was_used")
  return()
endif()

# Host: the portable part of the image (HIL HAL, lock-step loop, the USART
# driver against a fake register block) for the harness and its tests.
ropegrip_component(ropegrip_firmware_qemu_hil
  SOURCES hil_firmware.cpp usart.cpp
  DEPS ropegrip_firmware_core)
add_subdirectory(host)
