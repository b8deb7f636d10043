find_package(Qt6 6.2 COMPONENTS Core Gui Widgets Test REQUIRED)

ropegrip_studio_test(studio_main_window_test SOURCES main_window_test.cpp
  DEPS ropegrip_studio_ui Qt6::Test)
target_compile_definitions(studio_main_window_test PRIVATE
  ROPEGRIP_TEST_ARTIFACT_DIR="${CMAKE_BINARY_DIR}/artifacts/studio")

ropegrip_studio_test(studio_calibration_dialog_test SOURCES calibration_dialog_test.cpp
  DEPS ropegrip_studio_ui ropegrip_twin_gripper Qt6::Test)

ropegrip_studio_test(studio_threaded_serial_port_test SOURCES threaded_serial_port_test.cpp
  DEPS ropegrip_studio_ui Qt6::Test)
