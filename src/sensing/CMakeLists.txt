# ropegrip_sensing: contact detection and force estimation on the MCU and the
# host alike (docs/sensing.md). Freestanding-friendly C++17 only.
ropegrip_component(ropegrip_sensing
  SOURCES sensing_tables.cpp finger_sensing.cpp)

# The offline table generator needs the finger model and the twin: host only.
if(NOT ROPEGRIP_MCU_ONLY)
  add_subdirectory(offline)
endif()
