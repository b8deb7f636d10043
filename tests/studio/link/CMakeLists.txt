find_package(Qt6 6.2 COMPONENTS Core Test REQUIRED)

ropegrip_studio_test(studio_link_reader_test SOURCES link_reader_test.cpp
  DEPS ropegrip_studio_link Qt6::Test)
ropegrip_studio_test(studio_link_client_test SOURCES link_client_test.cpp
  DEPS ropegrip_studio_link ropegrip_sensing_offline Qt6::Test)
