# ropegrip-qemu-run: the emulated run's harness (docs/qemu.md §3). The plant
# is the SIL's TwinHal; the library is shared with the harness's tests.
ropegrip_component(ropegrip_qemu_harness
  SOURCES harness.cpp qemu_process.cpp
  DEPS ropegrip_firmware_qemu_hil ropegrip_firmware_sil)

add_executable(ropegrip-qemu-run main.cpp)
target_link_libraries(ropegrip-qemu-run PRIVATE
  ropegrip_qemu_harness CLI11::CLI11 ropegrip_warnings ropegrip_sanitizers)
