ropegrip_test(firmware_default_tables_test SOURCES default_tables_test.cpp
  DEPS ropegrip_sensing ropegrip_sensing_offline)
add_subdirectory(core)
add_subdirectory(ports/sil)
add_subdirectory(ports/qemu)
add_subdirectory(ports/stm32f103)
