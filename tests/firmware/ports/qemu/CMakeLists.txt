# The QEMU port on the host: its USART driver against a fake register
# block, the SysTick histogram, the image's application (lock-step, the
# sensing probe) and the harness's HIL path against the SIL, without QEMU.
ropegrip_test(firmware_qemu_port_test
  SOURCES usart_test.cpp count_histogram_test.cpp hil_firmware_test.cpp harness_test.cpp
  DEPS ropegrip_qemu_harness)

# The emulated run itself, when the image's path is given (it is built in
# the ARM tree): cmake -DROPEGRIP_QEMU_ELF=build/firmware-arm-cortex-m3/
# src/firmware/ports/qemu/ropegrip-qemu.elf. CI runs the harness directly
# (scripts/run-tests.sh).
set(ROPEGRIP_QEMU_ELF "" CACHE FILEPATH "ropegrip-qemu.elf for the firmware_qemu_run test (empty: none)")
if(ROPEGRIP_QEMU_ELF)
  find_program(QEMU_SYSTEM_ARM qemu-system-arm)
  if(NOT QEMU_SYSTEM_ARM)
    message(FATAL_ERROR "ROPEGRIP_QEMU_ELF is set but qemu-system-arm is not installed "
                        "(Debian package qemu-system-arm)")
  endif()
  add_test(NAME firmware_qemu_run
    COMMAND ropegrip-qemu-run --elf ${ROPEGRIP_QEMU_ELF} --qemu ${QEMU_SYSTEM_ARM} --timeout-s 500)
  set_tests_properties(firmware_qemu_run PROPERTIES TIMEOUT 600)
endif()
