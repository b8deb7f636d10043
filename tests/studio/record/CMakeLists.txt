find_package(Qt6 6.2 COMPONENTS Core REQUIRED)

ropegrip_studio_test(studio_csv_recording_test SOURCES csv_recording_test.cpp
  DEPS ropegrip_studio_record Qt6::Core)
