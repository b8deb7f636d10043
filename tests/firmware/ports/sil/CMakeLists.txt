ropegrip_test(firmware_sil_test SOURCES sil_pty_test.cpp
  DEPS ropegrip_firmware_sil ropegrip_experiment)
target_compile_definitions(firmware_sil_test PRIVATE
  ROPEGRIP_SIL_PATH="$<TARGET_FILE:ropegrip-sil>")
add_dependencies(firmware_sil_test ropegrip-sil)

ropegrip_test(firmware_sil_force_control_test SOURCES sil_force_control_test.cpp
  DEPS ropegrip_firmware_sil)
target_compile_definitions(firmware_sil_force_control_test PRIVATE
  ROPEGRIP_SIL_PATH="$<TARGET_FILE:ropegrip-sil>")
add_dependencies(firmware_sil_force_control_test ropegrip-sil)
