# The studio against the virtual gripper (ropegrip-sil on a pty), when the
# SIL is part of this build.
if(NOT TARGET ropegrip-sil)
  return()
endif()
find_package(Qt6 6.2 COMPONENTS Core Gui Widgets Test REQUIRED)

ropegrip_studio_test(studio_sil_live_test SOURCES sil_live_test.cpp
  DEPS ropegrip_studio_ui Qt6::Test)
target_compile_definitions(studio_sil_live_test PRIVATE
  ROPEGRIP_SIL_PROGRAM="$<TARGET_FILE:ropegrip-sil>"
  ROPEGRIP_TEST_ARTIFACT_DIR="${CMAKE_BINARY_DIR}/artifacts/studio")
add_dependencies(studio_sil_live_test ropegrip-sil)
if(ROPEGRIP_SANITIZE)
  target_compile_definitions(studio_sil_live_test PRIVATE ROPEGRIP_SIL_FAST=1)
endif()
