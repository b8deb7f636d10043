ropegrip_test(firmware_core_test SOURCES motion_profile_test.cpp gripper_core_test.cpp core_link_test.cpp
  DEPS ropegrip_firmware_core)
