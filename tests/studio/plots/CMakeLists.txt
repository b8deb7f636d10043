find_package(Qt6 6.2 COMPONENTS Core Gui Widgets Charts REQUIRED)

ropegrip_studio_test(studio_session_charts_test SOURCES session_charts_test.cpp
  DEPS ropegrip_studio_plots Qt6::Core Qt6::Gui)
