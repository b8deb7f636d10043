# ropegrip_studio_link: QIODevice → protocol decoder → typed Qt signals, and
# the command side (handshake, acks, table upload, emergency stop). Qt Core
# only, so that the tests feed it a QBuffer and the benchmark needs no GUI.
find_package(Qt6 6.2 COMPONENTS Core REQUIRED)

ropegrip_component(ropegrip_studio_link
  SOURCES link_reader.cpp link_client.cpp
          ${PROJECT_SOURCE_DIR}/include/ropegrip/studio/link/link_reader.hpp
          ${PROJECT_SOURCE_DIR}/include/ropegrip/studio/link/link_client.hpp
  DEPS ropegrip_protocol ropegrip_sensing Qt6::Core)
set_target_properties(ropegrip_studio_link PROPERTIES AUTOMOC ON)
