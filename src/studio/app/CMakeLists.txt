# ropegrip_studio_ui: the main window and its parts (Widgets, Charts,
# SerialPort); ropegrip-studio: the program. The window is a library so that
# the tests can drive and screenshot it headless.
find_package(Qt6 6.2 COMPONENTS Core Gui Widgets Charts SerialPort REQUIRED)

ropegrip_component(ropegrip_studio_ui
  SOURCES main_window.cpp live_chart_view.cpp virtual_gripper.cpp threaded_serial_port.cpp
          table_source.cpp calibration_dialog.cpp
          ${PROJECT_SOURCE_DIR}/include/ropegrip/studio/app/calibration_dialog.hpp
          ${PROJECT_SOURCE_DIR}/include/ropegrip/studio/app/table_source.hpp
          ${PROJECT_SOURCE_DIR}/include/ropegrip/studio/app/threaded_serial_port.hpp
          ${PROJECT_SOURCE_DIR}/include/ropegrip/studio/app/main_window.hpp
          ${PROJECT_SOURCE_DIR}/include/ropegrip/studio/app/live_chart_view.hpp
          ${PROJECT_SOURCE_DIR}/include/ropegrip/studio/app/virtual_gripper.hpp
  DEPS ropegrip_studio_link ropegrip_studio_model ropegrip_studio_record ropegrip_studio_plots
       ropegrip_studio_charts ropegrip_sensing_offline ropegrip_model_config ropegrip_calibration
       Qt6::Widgets
       Qt6::Charts Qt6::SerialPort)
set_target_properties(ropegrip_studio_ui PROPERTIES AUTOMOC ON)
# The virtual gripper of the same build tree, when it is built here.
if(TARGET ropegrip-sil)
  target_compile_definitions(ropegrip_studio_ui PRIVATE
    ROPEGRIP_SIL_BUILD_PATH="$<TARGET_FILE:ropegrip-sil>")
endif()

add_executable(ropegrip-studio main.cpp)
target_compile_definitions(ropegrip-studio PRIVATE ROPEGRIP_VERSION="${PROJECT_VERSION}")
target_link_libraries(ropegrip-studio PRIVATE ropegrip_studio_ui ropegrip_warnings
                      ropegrip_sanitizers)
