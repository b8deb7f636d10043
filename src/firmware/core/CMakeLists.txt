# ropegrip_firmware_core: the firmware's state machine, drive profile and
# supervision (DESIGN.md §4). Freestanding-friendly C++17, host and MCU.
ropegrip_component(ropegrip_firmware_core
  SOURCES motion_profile.cpp gripper_core.cpp core_link.cpp
  DEPS ropegrip_sensing ropegrip_protocol)
