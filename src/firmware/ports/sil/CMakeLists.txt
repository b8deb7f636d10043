# The SIL port (DESIGN.md §4 "sil"): the firmware core against the digital
# twin in one host process, serving the protocol on a pty or stdio.
ropegrip_component(ropegrip_firmware_sil
  SOURCES twin_hal.cpp fd_serial.cpp
  DEPS ropegrip_firmware_core ropegrip_twin_gripper)

add_executable(ropegrip-sil main.cpp)
target_link_libraries(ropegrip-sil PRIVATE
  ropegrip_firmware_sil ropegrip_sensing_offline CLI11::CLI11 ropegrip_warnings
  ropegrip_sanitizers)
